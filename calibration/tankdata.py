"""Tank data: the file format for measured SES responses, and validating loaders (CSV, JSON sidecar, netCDF).

One row per measurement. Columns (names are case-insensitive; order is free):

    vessel       text, required     vessel name (e.g. DUTSES); must match the vessel being fitted
    experiment   text, required     "free" (heave and pitch free, towed at U), "captive" (wave force: motions
                                    held at zero), "forced_heave" / "forced_pitch" (forced oscillation)
    speed        number, required   forward speed U [m/s] (unit header: m/s or kn)
    omega        number, required   wave frequency omega [rad/s] in the earth frame (unit header: rad/s or Hz)
    amplitude    number             wave amplitude A [m] (m, cm, mm)   } at least one of the two per row;
    steepness    number             wave steepness kA [-]              } A = kA / k(omega) when only kA
    quantity     text, required     one of QUANTITIES (heave, pitch, cushion_pressure, bag_pressure,
                                    heave_force, pitch_moment, added_resistance, ..., or a normalised
                                    heave_rao, pitch_rao, cushion_pressure_rao, added_resistance_rao)
    value        number, required   the measured amplitude |a| (>= 0) of a first-harmonic quantity, or the
                                    signed mean of a mean quantity (added_resistance, sinkage, trim)
    phase        number, optional   phase of the first harmonic [rad] (or deg), empty if not measured
    uncertainty  number, required   one standard deviation of value (> 0), same unit as value
    unit         text, optional     unit of value and uncertainty for this row (default: the quantity's SI
                                    unit, or the per-quantity unit from the header)
    run, note, comment, x_*         free text, kept but not used

Conventions (docs/design.md 2): a first-harmonic quantity is a(t) = Re{|a| exp(i(omega_e t + phase))},
with the phase referenced to the incident wave crest at x = 0 (the centre of gravity). When a phase is
given the measurement is the complex amplitude value*exp(i*phase); its uncertainty is the standard deviation
of each Cartesian component (a circular Gaussian error). Without a phase the amplitude alone is fitted.

Units are stated in a commented header line of the CSV, ``# units: speed=m/s, omega=rad/s, amplitude=mm,
phase=deg, heave=mm, pitch=deg``, and/or in a JSON sidecar ``<file>.json`` with ``{"units": {...},
"metadata": {...}}`` (the sidecar wins). Other ``# key: value`` header lines become metadata; a
``true_parameters`` metadata entry (a JSON object) documents the true values of a synthetic data set.

All values are converted to SI on loading. Every row is validated and the first bad value raises a
`TankDataError` naming the file, the line (CSV) or row (netCDF), and the column.
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os

import numpy as np

from jaxses._files import atomic_file
from jaxses.vessel import EXPERIMENTS
from jaxses.waves import breaking_steepness, wavenumber

__all__ = [
    "QUANTITIES",
    "EXPERIMENTS",
    "Quantity",
    "TankData",
    "TankDataError",
    "load",
    "load_csv",
    "load_netcdf",
    "save_csv",
    "save_netcdf",
    "UNIT_FACTORS",
    "unit_factor",
]

# EXPERIMENTS (the experiment names a row may give) is jaxses.vessel.EXPERIMENTS, the vessel's own list
_EXPERIMENT_ALIASES = {"captive_wave_force": "captive", "wave_force": "captive", "free_sailing": "free"}


@dataclasses.dataclass(frozen=True)
class Quantity:
    """A measurable quantity and how it is read from a `jaxses.Response`.

    attribute: the Response field; kind: "harmonic" (complex first-harmonic amplitude) or "mean" (a real
    mean value); unit: SI unit of the data value; normalisation: "none", "A" (divide by the wave amplitude),
    "kA" (by the steepness) or "rho_g_A" (by rho_w g A) or "A2" (by A^2) -- the RAO definitions of docs/design.md 2.
    """

    name: str
    attribute: str
    kind: str
    unit: str
    normalisation: str = "none"
    description: str = ""


_Q = Quantity
QUANTITIES = {
    q.name: q
    for q in (
        _Q("heave", "heave", "harmonic", "m", description="heave amplitude eta3 (up positive)"),
        _Q("pitch", "pitch", "harmonic", "rad", description="pitch amplitude eta5 (bow down positive)"),
        _Q("cushion_pressure", "cushion_pressure", "harmonic", "Pa", description="cushion excess pressure"),
        _Q("bag_pressure", "bag_pressure", "harmonic", "Pa", description="stern bag excess pressure"),
        _Q("heave_force", "heave_force", "harmonic", "N", description="captive vertical force (up positive)"),
        _Q("pitch_moment", "pitch_moment", "harmonic", "N m", description="captive pitch moment (bow down +)"),
        _Q("added_resistance", "added_resistance", "mean", "N", description="mean added resistance (cushion)"),
        _Q("added_resistance_seal_forces", "added_resistance_seal_forces", "mean", "N",
           description="added resistance from the seal connection forces (paper eq. 6)"),
        _Q("sinkage", "sinkage", "mean", "m", description="mean heave in waves"),
        _Q("trim", "trim", "mean", "rad", description="mean pitch in waves"),
        _Q("heave_rao", "heave", "harmonic", "m/m", "A", "|eta3| / A"),
        _Q("pitch_rao", "pitch", "harmonic", "rad/rad", "kA", "|eta5| / (k A)"),
        _Q("cushion_pressure_rao", "cushion_pressure", "harmonic", "-", "rho_g_A", "|p_c| / (rho_w g A)"),
        _Q("added_resistance_rao", "added_resistance", "mean", "N/m^2", "A2", "R_add / A^2"),
    )
}

# unit -> factor to SI, per SI unit
UNIT_FACTORS = {
    "m": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "rad": {"rad": 1.0, "deg": math.pi / 180.0},
    "Pa": {"Pa": 1.0, "kPa": 1e3, "hPa": 1e2, "mbar": 1e2},
    "N": {"N": 1.0, "kN": 1e3},
    "N m": {"N m": 1.0, "Nm": 1.0, "N*m": 1.0, "kN m": 1e3, "kNm": 1e3, "kN*m": 1e3},
    "m/m": {"m/m": 1.0, "-": 1.0},
    "rad/rad": {"rad/rad": 1.0, "-": 1.0, "deg/deg": 1.0},
    "-": {"-": 1.0, "1": 1.0},
    "N/m^2": {"N/m^2": 1.0, "N/m2": 1.0, "kN/m^2": 1e3, "kN/m2": 1e3},
    "m/s": {"m/s": 1.0, "kn": 0.514444, "knots": 0.514444},
    "rad/s": {"rad/s": 1.0},  # Hz handled separately (factor 2 pi)
}
_COLUMN_UNITS = {"speed": "m/s", "omega": "rad/s", "amplitude": "m", "phase": "rad"}

REQUIRED = ("vessel", "experiment", "speed", "omega", "quantity", "value", "uncertainty")
OPTIONAL = ("amplitude", "steepness", "phase", "unit", "run", "note", "comment")

# the largest steepness kA of any row: Miche's breaking limit in deep water (jaxses.waves.breaking_steepness;
# there it does not depend on k). Rows in finite depth h are held to the limit at their k h in `_Table.finish`.
MAX_STEEPNESS = float(breaking_steepness(math.inf))


def unit_factor(quantity: str, unit: str) -> float:
    """The SI value of one `unit` of `quantity` (a QUANTITIES name), e.g. unit_factor("heave", "mm") = 1e-3;
    ValueError naming the quantity if the unit is not one of UNIT_FACTORS for its SI unit.
    Checked by tests/test_calibration_data.py."""
    factors = UNIT_FACTORS[QUANTITIES[quantity].unit]
    if unit not in factors:
        raise ValueError(f"unit {unit!r} is not allowed for {quantity}; allowed: {', '.join(factors)}")
    return factors[unit]


class TankDataError(ValueError):
    """A bad value in a tank-data file. Attributes: source, row (1-based data row), line (CSV line), column."""

    def __init__(self, message, *, source=None, row=None, line=None, column=None):
        where = []
        if source is not None:
            where.append(str(source))
        if line is not None:
            where.append(f"line {line}")
        if row is not None:
            where.append(f"row {row}")
        if column is not None:
            where.append(f"column {column!r}")
        super().__init__(f"{', '.join(where)}: {message}" if where else message)
        self.source, self.row, self.line, self.column = source, row, line, column


@dataclasses.dataclass(frozen=True, eq=False)
class TankData:
    """Validated tank data in SI units, one entry per measurement (all arrays have length n).

    vessel, experiment, quantity, unit, run: str arrays; speed [m/s], omega [rad/s]; amplitude [m] and
    steepness [-] (NaN where not given; at least one is finite per row); value and uncertainty in the
    quantity's SI unit (QUANTITIES[q].unit); phase [rad] (NaN if not measured). unit holds the unit the row
    was given in (for reports). metadata: dict (true_parameters, description, noise, ...). source: where
    it came from.
    """

    vessel: np.ndarray
    experiment: np.ndarray
    speed: np.ndarray
    omega: np.ndarray
    amplitude: np.ndarray
    steepness: np.ndarray
    quantity: np.ndarray
    value: np.ndarray
    phase: np.ndarray
    uncertainty: np.ndarray
    unit: np.ndarray
    run: np.ndarray
    metadata: dict = dataclasses.field(default_factory=dict)
    source: str = "<memory>"

    def __len__(self):
        return len(self.value)

    @property
    def has_phase(self):
        return np.isfinite(self.phase)

    @property
    def true_parameters(self) -> dict:
        return dict(self.metadata.get("true_parameters", {}))

    def rows_at(self, field: str, values) -> np.ndarray:
        """Boolean mask of the rows whose `field` ("amplitude" [m] or "steepness") equals one of `values` to
        numpy.isclose's tolerances (a row without that field, NaN, matches none). Checked by
        tests/test_calibration_data.py::test_rows_at_selects_levels."""
        column = np.asarray(getattr(self, field), dtype=float)
        return np.any(np.isclose(column[:, None], np.asarray(values, dtype=float)[None, :]), axis=1)

    def select(self, mask) -> TankData:
        """The rows where mask is true (a boolean array or an index array)."""
        fields = {f.name: getattr(self, f.name)[mask] for f in dataclasses.fields(self)
                  if f.name not in ("metadata", "source")}
        return TankData(**fields, metadata=dict(self.metadata), source=self.source)

    @classmethod
    def from_rows(cls, rows, metadata=None, source="<memory>", omega_range=None, vessel_name=None,
                  depth=math.inf, g=9.81):
        """Build from dicts with the column names (values in SI units unless a row has `unit`)."""
        table = _Table(source)
        for i, r in enumerate(rows):
            table.add(i + 1, None, {k.lower(): r[k] for k in r})
        return table.finish(dict(metadata or {}), {}, omega_range, vessel_name, depth, g)


# ----------------------------------------------------------------------------------------------------
# validation shared by the loaders


def _is_missing(x):
    if x is None:
        return True
    if isinstance(x, str):
        return x.strip() == "" or x.strip().lower() in ("nan", "na", "n/a")
    try:
        return math.isnan(float(x))
    except (TypeError, ValueError):
        return False


class _Table:
    def __init__(self, source):
        self.source = source
        self.cols = {k: [] for k in ("vessel", "experiment", "speed", "omega", "amplitude", "steepness",
                                     "quantity", "value", "phase", "uncertainty", "unit", "run")}
        self.where = []

    def error(self, msg, row, line, column):
        return TankDataError(msg, source=self.source, row=row, line=line, column=column)

    def number(self, raw, row, line, column, required=True):
        if _is_missing(raw):
            if required:
                raise self.error("missing value (a number is required)", row, line, column)
            return math.nan
        try:
            x = float(raw.strip() if isinstance(raw, str) else raw)
        except (TypeError, ValueError):
            raise self.error(f"could not read {raw!r} as a number", row, line, column) from None
        if not math.isfinite(x):
            raise self.error(f"{raw!r} is not a finite number", row, line, column)
        return x

    def text(self, raw, row, line, column, required=True):
        if _is_missing(raw):
            if required:
                raise self.error("missing value (text is required)", row, line, column)
            return ""
        return str(raw).strip()

    def add(self, row, line, rec, units=None):
        units = units or {}
        c = self.cols
        vessel = self.text(rec.get("vessel"), row, line, "vessel")
        exp = self.text(rec.get("experiment"), row, line, "experiment").lower()
        exp = _EXPERIMENT_ALIASES.get(exp, exp)
        if exp not in EXPERIMENTS:
            raise self.error(f"unknown experiment {exp!r}; allowed: {', '.join(EXPERIMENTS)}", row, line,
                             "experiment")
        speed = self.number(rec.get("speed"), row, line, "speed") * _column_factor("speed", units)
        if speed < 0:
            raise self.error(f"speed must be >= 0 m/s, got {speed}", row, line, "speed")
        omega = self.number(rec.get("omega"), row, line, "omega") * _column_factor("omega", units)
        if omega <= 0:
            raise self.error(f"omega must be > 0 rad/s, got {omega}", row, line, "omega")
        amp = self.number(rec.get("amplitude"), row, line, "amplitude", required=False)
        amp = amp * _column_factor("amplitude", units)
        steep = self.number(rec.get("steepness"), row, line, "steepness", required=False)
        if math.isnan(amp) and math.isnan(steep):
            raise self.error("neither amplitude nor steepness given (one is required)", row, line, "amplitude")
        if not math.isnan(amp) and amp <= 0:
            raise self.error(f"amplitude must be > 0 m, got {amp}", row, line, "amplitude")
        if not math.isnan(steep) and not (0 < steep <= MAX_STEEPNESS):
            raise self.error(f"steepness kA must be in (0, {MAX_STEEPNESS:.3f}] (breaking limit), got {steep}",
                             row, line, "steepness")
        qname = self.text(rec.get("quantity"), row, line, "quantity").lower()
        if qname not in QUANTITIES:
            raise self.error(f"unknown quantity {qname!r}; allowed: {', '.join(QUANTITIES)}", row, line,
                             "quantity")
        q = QUANTITIES[qname]
        unit = self.text(rec.get("unit"), row, line, "unit", required=False) or units.get(qname, q.unit)
        factors = UNIT_FACTORS[q.unit]
        if unit not in factors:
            raise self.error(f"unit {unit!r} is not allowed for {qname}; allowed: {', '.join(factors)}", row,
                             line, "unit")
        f = factors[unit]
        value = self.number(rec.get("value"), row, line, "value") * f
        if q.kind == "harmonic" and value < 0:
            raise self.error(f"value of {qname} is an amplitude and must be >= 0, got {value / f}", row, line,
                             "value")
        phase = self.number(rec.get("phase"), row, line, "phase", required=False) * _column_factor("phase",
                                                                                                    units)
        if q.kind == "mean" and not math.isnan(phase):
            raise self.error(f"{qname} is a mean value and has no phase; leave the phase empty", row, line,
                             "phase")
        unc = self.number(rec.get("uncertainty"), row, line, "uncertainty")
        if unc <= 0:
            raise self.error(f"uncertainty must be > 0 (one standard deviation), got {unc}", row, line,
                             "uncertainty")
        run = self.text(rec.get("run"), row, line, "run", required=False)
        for k, v in (("vessel", vessel), ("experiment", exp), ("speed", speed), ("omega", omega),
                     ("amplitude", amp), ("steepness", steep), ("quantity", qname), ("value", value),
                     ("phase", phase), ("uncertainty", unc * f), ("unit", unit), ("run", run)):
            c[k].append(v)
        self.where.append((row, line))

    def finish(self, metadata, units, omega_range, vessel_name, depth, g):
        if not self.where:
            raise TankDataError("no data rows", source=self.source)
        c = self.cols
        # k of every row from omega^2 = g k tanh(k h) (jaxses.waves.wavenumber) and its breaking limit
        k_rows = np.asarray(wavenumber(np.asarray(c["omega"], dtype=float), depth, g), dtype=float)
        limit_rows = np.broadcast_to(np.asarray(breaking_steepness(k_rows, depth), dtype=float), k_rows.shape)
        for i, (row, line) in enumerate(self.where):
            if vessel_name is not None and c["vessel"][i].lower() != vessel_name.lower():
                raise self.error(f"vessel {c['vessel'][i]!r} does not match the vessel being fitted "
                                 f"({vessel_name!r})", row, line, "vessel")
            if omega_range is not None:
                lo, hi = omega_range
                if not (lo <= c["omega"][i] <= hi):
                    raise self.error(f"omega = {c['omega'][i]:.4g} rad/s is outside the vessel's range "
                                     f"[{lo:.4g}, {hi:.4g}] rad/s", row, line, "omega")
            amp, steep = c["amplitude"][i], c["steepness"][i]
            k, limit = float(k_rows[i]), float(limit_rows[i])
            if not math.isnan(amp) and not math.isnan(steep) and abs(k * amp - steep) > 1e-3 * steep + 1e-9:
                raise self.error(f"amplitude {amp} m and steepness {steep} disagree (k A = {k * amp:.4g})",
                                 row, line, "steepness")
            if not math.isnan(amp) and k * amp > limit:
                raise self.error(f"amplitude {amp} m gives kA = {k * amp:.3g} above the breaking limit "
                                 f"0.142 pi tanh(kh) = {limit:.3g}", row, line, "amplitude")
            if math.isnan(amp) and steep > limit:
                raise self.error(f"steepness kA = {steep:.3g} is above the breaking limit 0.142 pi tanh(kh) = "
                                 f"{limit:.3g} at depth {depth:g} m", row, line, "steepness")
        arrays = {k: np.asarray(v, dtype=object if k in ("vessel", "experiment", "quantity", "unit", "run")
                                else float) for k, v in c.items()}
        for k in ("vessel", "experiment", "quantity", "unit", "run"):
            arrays[k] = arrays[k].astype(str)
        md = dict(metadata)
        md.setdefault("units", {}).update(units)
        return TankData(**arrays, metadata=md, source=str(self.source))


def _column_factor(column, units):
    unit = units.get(column, _COLUMN_UNITS[column])
    if column == "omega" and unit == "Hz":
        return 2 * math.pi
    table = UNIT_FACTORS[_COLUMN_UNITS[column]]
    if unit not in table:
        raise TankDataError(f"unit {unit!r} not allowed for column {column!r}; allowed: {', '.join(table)}",
                            column=column)
    return table[unit]


def _parse_units(text, source):
    """'speed=m/s, omega=rad/s, heave=mm' -> dict."""
    out = {}
    for item in text.replace(";", ",").split(","):
        if not item.strip():
            continue
        if "=" not in item:
            raise TankDataError(f"bad units header item {item.strip()!r} (expected column=unit)", source=source)
        k, v = item.split("=", 1)
        out[k.strip().lower()] = v.strip()
    return out


def _check_units(units, source):
    for k, u in units.items():
        if k in _COLUMN_UNITS:
            try:
                _column_factor(k, units)
            except TankDataError as e:
                raise TankDataError(str(e), source=source, column=k) from None
        elif k in QUANTITIES:
            if u not in UNIT_FACTORS[QUANTITIES[k].unit]:
                raise TankDataError(f"unit {u!r} not allowed for {k}; allowed: "
                                    f"{', '.join(UNIT_FACTORS[QUANTITIES[k].unit])}", source=source, column=k)
        else:
            raise TankDataError(f"units header names unknown column or quantity {k!r}", source=source)


def _check_columns(columns, source, line):
    lower = [c.strip().lower() for c in columns]
    for c in REQUIRED:
        if c not in lower:
            raise TankDataError(f"missing column {c!r} (required: {', '.join(REQUIRED)})", source=source,
                                line=line, column=c)
    if "amplitude" not in lower and "steepness" not in lower:
        raise TankDataError("missing column 'amplitude' (or 'steepness'); one of them is required",
                            source=source, line=line, column="amplitude")
    for c in lower:
        if c not in REQUIRED + OPTIONAL and not c.startswith("x_"):
            raise TankDataError(f"unknown column {c!r} (allowed: {', '.join(REQUIRED + OPTIONAL)}, or x_* for "
                                "free extra columns)", source=source, line=line, column=c)
    if len(set(lower)) != len(lower):
        dup = [c for c in lower if lower.count(c) > 1][0]
        raise TankDataError(f"column {dup!r} appears twice", source=source, line=line, column=dup)
    return lower


# ----------------------------------------------------------------------------------------------------
# loaders


def _sidecar(path):
    for cand in (str(path) + ".json", os.path.splitext(str(path))[0] + ".json"):
        if os.path.exists(cand) and cand != str(path):
            with open(cand) as f:
                try:
                    return json.load(f)
                except json.JSONDecodeError as e:
                    raise TankDataError(f"sidecar is not valid JSON: {e}", source=cand) from None
    return {}


def load_csv(path, *, vessel_name=None, omega_range=None, depth=math.inf, g=9.81) -> TankData:
    """Load and validate a tank-data CSV (format: module docstring), with its optional JSON sidecar.

    vessel_name: if given, every row's vessel must match it (case-insensitive). omega_range (lo, hi)
    [rad/s]: every row's omega must lie inside it (see `calibration.model.frequency_range`). depth [m]
    and g [m/s^2] are used for the amplitude/steepness consistency check. Raises TankDataError.
    """
    path = os.fspath(path)
    metadata, units = {}, {}
    with open(path, newline="") as f:
        lines = f.read().splitlines()
    data_lines = []
    for no, text in enumerate(lines, start=1):
        s = text.strip()
        if s.startswith("#"):
            body = s.lstrip("#").strip()
            if ":" in body:
                key, val = body.split(":", 1)
                key = key.strip().lower()
                if key == "units":
                    units.update(_parse_units(val, path))
                else:
                    val = val.strip()
                    try:
                        metadata[key] = json.loads(val)
                    except json.JSONDecodeError:
                        metadata[key] = val
        elif s:
            data_lines.append((no, text))
    side = _sidecar(path)
    units.update({k.lower(): v for k, v in side.get("units", {}).items()})
    metadata.update(side.get("metadata", {}))
    _check_units(units, path)
    if not data_lines:
        raise TankDataError("no header line and no data", source=path)
    reader = csv.reader([t for _, t in data_lines])
    header = next(reader)
    header_line = data_lines[0][0]
    columns = _check_columns(header, path, header_line)
    table = _Table(path)
    for row_no, ((line_no, _), fields) in enumerate(zip(data_lines[1:], reader), start=1):
        if len(fields) != len(columns):
            raise TankDataError(f"has {len(fields)} fields, the header has {len(columns)}", source=path,
                                row=row_no, line=line_no,
                                column=columns[min(len(fields), len(columns) - 1)])
        table.add(row_no, line_no, dict(zip(columns, fields)), units)
    return table.finish(metadata, units, omega_range, vessel_name, depth, g)


def load_netcdf(path, *, vessel_name=None, omega_range=None, depth=math.inf, g=9.81) -> TankData:
    """Load and validate a tank-data netCDF: dimension "row", one variable per column (as in the CSV);
    units in each variable's "units" attribute (value/uncertainty: per-row "unit" variable or a
    "units_<quantity>" global attribute); metadata as a JSON string in the global attribute "metadata".
    Errors name the 1-based row along "row" and the variable."""
    import xarray as xr

    path = os.fspath(path)
    try:
        ds = xr.open_dataset(path, decode_cf=False)
    except Exception as e:  # noqa: BLE001 - any reader failure is a bad file
        raise TankDataError(f"cannot read as netCDF: {e}", source=path) from None
    with ds:
        if "row" not in ds.dims:
            raise TankDataError("no dimension 'row'", source=path)
        columns = _check_columns(list(ds.data_vars), path, None)
        units = {}
        for c in _COLUMN_UNITS:
            if c in ds and "units" in ds[c].attrs:
                units[c] = str(ds[c].attrs["units"])
        for k, v in ds.attrs.items():
            if k.startswith("units_"):
                units[k[6:].lower()] = str(v)
        _check_units(units, path)
        metadata = json.loads(ds.attrs["metadata"]) if "metadata" in ds.attrs else {}
        cols = {c: ds[name].values for c, name in zip(columns, ds.data_vars)}
    cols = {c: np.array([x.decode() if isinstance(x, bytes) else x for x in v], dtype=object)
            for c, v in cols.items()}
    table = _Table(path)
    n = len(next(iter(cols.values())))
    for i in range(n):
        table.add(i + 1, None, {c: v[i] for c, v in cols.items()}, units)
    return table.finish(metadata, units, omega_range, vessel_name, depth, g)


def load(path, **kwargs) -> TankData:
    """Load a .csv or .nc tank-data file (see load_csv / load_netcdf for the keyword arguments)."""
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext in (".nc", ".nc4", ".cdf"):
        return load_netcdf(path, **kwargs)
    if ext in (".csv", ".txt"):
        return load_csv(path, **kwargs)
    raise TankDataError(f"unknown tank-data file type {ext!r} (use .csv or .nc)", source=os.fspath(path))


# ----------------------------------------------------------------------------------------------------
# writers (atomic: jaxses._files.atomic_file)


def save_csv(data: TankData, path, *, digits=10):
    """Write TankData as CSV (SI units, except value/uncertainty in each row's unit) with a units header
    and the metadata as '# key: json' lines, atomically (jaxses._files.atomic_file)."""
    fmt = f"{{:.{digits}g}}"

    def num(x):
        return "" if not np.isfinite(x) else fmt.format(x)

    with atomic_file(path) as tmp, open(tmp, "w", newline="") as f:
        f.write("# jaxses tank data (format: calibration/tankdata.py)\n")
        f.write("# units: speed=m/s, omega=rad/s, amplitude=m, phase=rad\n")
        for k, v in data.metadata.items():
            if k == "units":
                continue
            f.write(f"# {k}: {json.dumps(v)}\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["vessel", "experiment", "speed", "omega", "amplitude", "steepness", "quantity", "value",
                    "phase", "uncertainty", "unit", "run"])
        for i in range(len(data)):
            fac = unit_factor(data.quantity[i], data.unit[i])
            w.writerow([data.vessel[i], data.experiment[i], num(data.speed[i]), num(data.omega[i]),
                        num(data.amplitude[i]), num(data.steepness[i]), data.quantity[i],
                        num(data.value[i] / fac), num(data.phase[i]), num(data.uncertainty[i] / fac),
                        data.unit[i], data.run[i]])


def save_netcdf(data: TankData, path):
    """Write TankData as netCDF (the layout load_netcdf reads), atomically (jaxses._files.atomic_file)."""
    import xarray as xr

    fac = np.array([unit_factor(data.quantity[i], data.unit[i]) for i in range(len(data))])
    ds = xr.Dataset(
        {
            "vessel": ("row", data.vessel.astype(str)),
            "experiment": ("row", data.experiment.astype(str)),
            "speed": ("row", data.speed, {"units": "m/s"}),
            "omega": ("row", data.omega, {"units": "rad/s"}),
            "amplitude": ("row", data.amplitude, {"units": "m"}),
            "steepness": ("row", data.steepness, {"units": "-"}),
            "quantity": ("row", data.quantity.astype(str)),
            "value": ("row", data.value / fac, {"units": "see variable unit"}),
            "phase": ("row", data.phase, {"units": "rad"}),
            "uncertainty": ("row", data.uncertainty / fac, {"units": "see variable unit"}),
            "unit": ("row", data.unit.astype(str)),
            "run": ("row", data.run.astype(str)),
        },
        attrs={"metadata": json.dumps({k: v for k, v in data.metadata.items() if k != "units"}),
               "format": "jaxses tank data (calibration/tankdata.py)"},
    )
    with atomic_file(path) as tmp:
        ds.to_netcdf(tmp)


def dataset_summary(data: TankData) -> str:
    """A one-paragraph description: rows per experiment and quantity, frequency and amplitude ranges."""
    parts = []
    for exp in np.unique(data.experiment):
        m = data.experiment == exp
        qs = ", ".join(f"{q} x{int(np.sum(m & (data.quantity == q)))}" for q in np.unique(data.quantity[m]))
        parts.append(f"{exp}: {int(m.sum())} rows ({qs}); omega {data.omega[m].min():.3g}-"
                     f"{data.omega[m].max():.3g} rad/s; U = {', '.join(f'{u:.3g}' for u in np.unique(data.speed[m]))} m/s")
    return f"{data.source}: {len(data)} rows. " + "; ".join(parts)

