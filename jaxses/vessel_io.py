"""Vessel definitions as TOML files: schema, validation, loading and saving.

Each physical value in a vessel file is a table `{ value = ..., unit = "...", source = "..." }`: the unit
must be the SI unit the schema names (so a wrong unit is an error, not a silent factor) and the source
says where the number comes from (the paper, or an assumption with its reason). Validation happens in
Python before anything is compiled; every error names the field and the allowed range.

The side hulls are either parametric (`[hulls] type` = wigley, plates or box, with length, beam, draft,
x_center, count) or a hull mesh file (`[hulls] mesh = "file"`, a path relative to the vessel file, with
the optional half, demihull_y, stations, omega_min, omega_max, n_omega, panels_per_wavelength and
free_surface_subdivision; see
`jaxses.vessel_mesh.HullMesh` and docs/design.md 3.5.1): the stations are then cut from the mesh and,
with `vessel.hydro = "mesh"` (the default with a mesh), the hull coefficients are computed from it on
first use and cached beside it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import tomllib
from importlib import resources
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from .air import Fan, Leakage
from .seals.bow_finger import BowFingerSeal
from .seals.stern_bag import SternBagSeal
from .vessel import EXPERIMENTS, Cushion, Environment, Hulls, RigidBody, Vessel

INF = math.inf

@dataclasses.dataclass(frozen=True)
class FieldSpec:
    """What a vessel file may give for one physical field: its SI unit and allowed range, and whether it
    must be given or what it is when absent.

    A value v is allowed when lower < v (lower <= v with lower_inclusive) and v <= upper, and v is finite
    unless upper is inf (then "inf" or "infinity" is also accepted as the value). A field that is not
    required and absent takes `default`; a default of None leaves the value to the code that uses it (the
    leakage smoothings scale with the deck height and fan pressure, a hull mesh's wave range with its
    length, cushion.water_omega_max is the cushion-water model's own, no hulls.demihull_y means the mesh is
    not one demi-hull). A record, not a tuple, so that readers take its parts by name. Every SCHEMA entry is
    checked to be one, with lower <= upper and its default inside the range, in
    tests/test_vessel_io.py::test_schema_entries_are_field_specs.
    """

    unit: str
    lower: float
    upper: float
    lower_inclusive: bool = dataclasses.field(kw_only=True)
    required: bool = dataclasses.field(default=False, kw_only=True)
    default: float | None = dataclasses.field(default=None, kw_only=True)


# (section, key): the FieldSpec of the field `key` in the vessel file's table [section]
SCHEMA: dict[tuple[str, str], FieldSpec] = {
    ("vessel", "speed"): FieldSpec("m/s", 0.0, 100.0, lower_inclusive=True, required=True),
    ("environment", "g"): FieldSpec("m/s^2", 9.7, 9.9, lower_inclusive=True, default=9.81),
    ("environment", "rho_water"): FieldSpec("kg/m^3", 990.0, 1050.0, lower_inclusive=True, default=1025.0),
    ("environment", "rho_air"): FieldSpec("kg/m^3", 0.9, 1.4, lower_inclusive=True, default=1.225),
    ("environment", "p_atm"): FieldSpec("Pa", 8.0e4, 1.1e5, lower_inclusive=True, default=101325.0),
    ("environment", "kappa"): FieldSpec("-", 1.0, 1.67, lower_inclusive=False, default=1.4),
    ("environment", "depth"): FieldSpec("m", 0.0, INF, lower_inclusive=False, default=INF),
    ("body", "mass"): FieldSpec("kg", 0.0, INF, lower_inclusive=False, required=True),
    ("body", "pitch_inertia"): FieldSpec("kg m^2", 0.0, INF, lower_inclusive=False, required=True),
    ("body", "z_cg"): FieldSpec("m", -1e3, 1e3, lower_inclusive=True, required=True),
    ("hulls", "length"): FieldSpec("m", 0.0, 1e3, lower_inclusive=False, required=True),
    ("hulls", "beam"): FieldSpec("m", 0.0, 1e2, lower_inclusive=False, required=True),
    ("hulls", "draft"): FieldSpec("m", 0.0, 1e2, lower_inclusive=True, required=True),
    ("hulls", "x_center"): FieldSpec("m", -1e3, 1e3, lower_inclusive=True, default=0.0),
    ("hulls", "damping_scale"): FieldSpec("-", 0.0, 100.0, lower_inclusive=True, default=1.0),
    ("hulls", "demihull_y"): FieldSpec("m", 0.0, 1e3, lower_inclusive=False),
    ("hulls", "omega_min"): FieldSpec("rad/s", 0.0, 100.0, lower_inclusive=False),
    ("hulls", "omega_max"): FieldSpec("rad/s", 0.0, 100.0, lower_inclusive=False),
    ("hulls", "panels_per_wavelength"): FieldSpec("-", 2.0, 50.0, lower_inclusive=True, default=6.0),
    ("cushion", "beam"): FieldSpec("m", 0.0, 1e2, lower_inclusive=False, required=True),
    ("cushion", "deck_height"): FieldSpec("m", 0.0, 1e2, lower_inclusive=False, required=True),
    ("cushion", "diaphragm_compliance"): FieldSpec("m^3/Pa", 0.0, 1e3, lower_inclusive=True, default=0.0),
    ("cushion", "water_omega_max"): FieldSpec("rad/s", 0.0, 1e4, lower_inclusive=False),
    ("fan_cushion", "flow0"): FieldSpec("m^3/s", 0.0, INF, lower_inclusive=False, required=True),
    ("fan_cushion", "pressure0"): FieldSpec("Pa", 0.0, INF, lower_inclusive=False, required=True),
    ("fan_cushion", "slope"): FieldSpec("m^3/(s Pa)", -INF, 0.0, lower_inclusive=False, required=True),
    ("fan_cushion", "lag"): FieldSpec("s", 0.0, 1e3, lower_inclusive=False, default=1.0),
    ("fan_bag", "flow0"): FieldSpec("m^3/s", 0.0, INF, lower_inclusive=False, required=True),
    ("fan_bag", "pressure0"): FieldSpec("Pa", 0.0, INF, lower_inclusive=False, required=True),
    ("fan_bag", "slope"): FieldSpec("m^3/(s Pa)", -INF, 0.0, lower_inclusive=False, required=True),
    ("fan_bag", "lag"): FieldSpec("s", 0.0, 1e3, lower_inclusive=False, default=1.0),
    ("leakage", "bow_coefficient"): FieldSpec("-", 0.0, 2.0, lower_inclusive=False, required=True),
    ("leakage", "stern_coefficient"): FieldSpec("-", 0.0, 2.0, lower_inclusive=False, required=True),
    ("leakage", "bag_orifice_coefficient"): FieldSpec("-", 0.0, 2.0, lower_inclusive=False, required=True),
    ("leakage", "bag_orifice_area"): FieldSpec("m^2", 0.0, INF, lower_inclusive=False, required=True),
    ("leakage", "gap_smoothing"): FieldSpec("m", 0.0, 1.0, lower_inclusive=False),
    ("leakage", "pressure_smoothing"): FieldSpec("Pa", 0.0, 1e4, lower_inclusive=False),
    ("bow_seal", "x_attach"): FieldSpec("m", -1e3, 1e3, lower_inclusive=True, required=True),
    ("bow_seal", "z_attach"): FieldSpec("m", -1e2, 1e2, lower_inclusive=True, required=True),
    ("bow_seal", "length"): FieldSpec("m", 0.0, 1e2, lower_inclusive=False, required=True),
    ("bow_seal", "angle"): FieldSpec("rad", -1.5707963, 1.5707963, lower_inclusive=False, required=True),
    ("stern_seal", "x_front"): FieldSpec("m", -1e3, 1e3, lower_inclusive=True, required=True),
    ("stern_seal", "z_front"): FieldSpec("m", -1e2, 1e2, lower_inclusive=True, required=True),
    ("stern_seal", "x_aft"): FieldSpec("m", -1e3, 1e3, lower_inclusive=True, required=True),
    ("stern_seal", "z_aft"): FieldSpec("m", -1e2, 1e2, lower_inclusive=True, required=True),
    ("stern_seal", "x_web"): FieldSpec("m", -1e3, 1e3, lower_inclusive=True, required=True),
    ("stern_seal", "z_web"): FieldSpec("m", -1e2, 1e2, lower_inclusive=True, required=True),
    ("stern_seal", "length_front"): FieldSpec("m", 0.0, 1e2, lower_inclusive=False, required=True),
    ("stern_seal", "length_aft"): FieldSpec("m", 0.0, 1e2, lower_inclusive=False, required=True),
    ("stern_seal", "length_web"): FieldSpec("m", 0.0, 1e2, lower_inclusive=False, required=True),
}

TOP_KEYS = {"vessel", "environment", "body", "hulls", "cushion", "fan_cushion", "fan_bag", "leakage",
            "bow_seal", "stern_seal"}
META_KEYS = {
    "vessel": {"name", "description", "experiment", "hydro"},
    "hulls": {"type", "count", "stations", "mesh", "half", "n_omega", "free_surface_subdivision"},
    "cushion": {"free_surface", "hull_coupling"},
    "fan_cushion": {"dynamic"},
    "fan_bag": {"dynamic"},
}
HULL_TYPES = ("wigley", "plates", "box")
# [hulls] keys of a parametric hull only, and of a hull mesh only
PARAMETRIC_HULL_KEYS = ("type", "count", "length", "beam", "draft", "x_center")
MESH_HULL_KEYS = ("half", "demihull_y", "omega_min", "omega_max", "n_omega", "panels_per_wavelength",
                  "free_surface_subdivision")
FREE_SURFACES = ("rigid", "static", "dynamic")


class VesselFileError(ValueError):
    """An invalid vessel definition; the message names the field and the allowed range."""


def _resolve_data_file(name: str, base_dir) -> Path:
    """A data file named in a vessel file: relative to the vessel file's folder, else among the shipped
    vessels' files (jaxses/vessels)."""
    path = Path(name)
    if not path.is_absolute():
        path = Path(base_dir or ".") / path
        if not path.exists():
            path = Path(str(resources.files("jaxses") / "vessels" / name))
    return path


_HULL_COUPLINGS: dict = {}


def _hull_coupling(name, where, base_dir, hydro, free_surface, water, v):
    """The time-domain hull-cushion coupling (`jaxses.hull_cushion.HullCushionStates`, docs/design.md
    3.2.3) of `cushion.hull_coupling = "file.nc"`, a panel-method table of the hulls with this cushion
    (`jaxses.hydro.solve(mesh, ..., cushion=box)` saved by `jaxses.hydro.save`), fitted relative to the
    vessel's water model (kept in memory for the process: the fit takes about a second).
    VesselFileError naming the field for a missing file, a table without the coupling's variables, another
    speed, a vessel without hull coefficients or with the static free surface."""
    from . import hydro as hydro_pkg
    from .hull_cushion import hull_cushion_coupling, hull_cushion_states

    field = f"{where}: cushion.hull_coupling = {name!r}"
    if not isinstance(name, str):
        raise VesselFileError(f"{field}: must be a string naming a panel-method table (.nc)")
    if hydro == "none":
        raise VesselFileError(f"{field} needs hull coefficients (vessel.hydro = a table or 'mesh'): the "
                              "coupling's forces act with the hulls' radiation")
    if free_surface == "static":
        raise VesselFileError(f"{field} needs cushion.free_surface = 'rigid' or 'dynamic', got 'static'")
    path = _resolve_data_file(name, base_dir)
    if not path.exists():
        raise VesselFileError(f"{field}: file not found")
    try:
        table = hull_cushion_coupling(hydro_pkg.load(path))
    except (ValueError, KeyError, OSError) as e:
        raise VesselFileError(f"{field}: {e}") from None
    if abs(table.speed - v["vessel.speed"]) > 1e-3 * max(v["vessel.speed"], 1e-9):
        raise VesselFileError(f"{field} was solved at {table.speed:g} m/s but vessel.speed = "
                              f"{v['vessel.speed']:g} m/s; they must agree (within 0.1%)")
    if table.seal_elevation is None:
        raise VesselFileError(f"{field}: the table has no seal-line elevations (cushion_seal_elevation)")
    water_digest = None if water is None else hashlib.sha1(
        np.asarray(water.compliance_table).tobytes() + np.asarray(water.edge_table).tobytes()
        + np.asarray(water.omega_table).tobytes()).hexdigest()
    key = (str(path.resolve()), path.stat().st_mtime_ns, water_digest)
    if key not in _HULL_COUPLINGS:
        _HULL_COUPLINGS[key] = hull_cushion_states(table, water)
    return _HULL_COUPLINGS[key]


def shipped_vessels() -> list[str]:
    """Names of the vessel files shipped in jaxses/vessels/."""
    folder = resources.files("jaxses") / "vessels"
    return sorted(p.name[:-5].upper() for p in folder.iterdir() if p.name.endswith(".toml"))


def _vessel_path(name_or_path) -> Path:
    p = Path(name_or_path)
    if p.suffix == ".toml" or p.exists():
        if not p.exists():
            raise FileNotFoundError(f"vessel file {p} does not exist")
        return p
    folder = resources.files("jaxses") / "vessels"
    candidate = folder / f"{str(name_or_path).lower()}.toml"
    if not candidate.is_file():
        raise VesselFileError(
            f"unknown vessel {name_or_path!r}: give a TOML path or one of {', '.join(shipped_vessels())}"
        )
    return Path(str(candidate))


def _value(section, key, entry, where):
    spec = SCHEMA[(section, key)]
    unit, lo, hi, lo_incl = spec.unit, spec.lower, spec.upper, spec.lower_inclusive
    field = f"{section}.{key}"
    if isinstance(entry, dict):
        extra = set(entry) - {"value", "unit", "source"}
        if extra:
            raise VesselFileError(f"{where}: {field} has unknown keys {sorted(extra)} (allowed: value, unit, source)")
        if "value" not in entry:
            raise VesselFileError(f"{where}: {field} has no 'value'")
        given_unit = entry.get("unit", unit)
        if given_unit != unit:
            raise VesselFileError(f"{where}: {field} must be given in {unit!r}, got unit {given_unit!r}")
        raw = entry["value"]
    else:
        raw = entry
    if isinstance(raw, str) and raw.strip().lower() in ("inf", "infinity") and hi == INF:
        raw = INF
    if isinstance(raw, bool) or not isinstance(raw, (int, float)):
        raise VesselFileError(f"{where}: {field} must be a number in {unit}, got {raw!r}")
    v = float(raw)
    lo_ok = v >= lo if lo_incl else v > lo
    if math.isnan(v) or not lo_ok or v > hi or (math.isinf(v) and hi != INF):
        lo_s = "[" if lo_incl else "("
        raise VesselFileError(f"{where}: {field} = {v} is outside the allowed range {lo_s}{lo}, {hi}] {unit}")
    return v


def _hull_stations(kind, count, length, beam, draft, x_center, n=41):
    """Stations of `count` identical hulls: waterline beam and section area summed over hulls.

    wigley: y = (b/2)(1 - xi^2)(1 - (z/T)^2), xi = 2(x - x_c)/L  ->  b(x) = b (1 - xi^2), S = (2/3) b(x) T,
            vertical centre of buoyancy -3T/8 (per section, exact for the parabolic section);
    plates/box: rectangular sections b x T (z_B = -T/2).
    """
    xi = np.linspace(-1.0, 1.0, n)
    x = x_center + 0.5 * length * xi
    w = np.full(n, length / (n - 1))
    w[0] = w[-1] = 0.5 * length / (n - 1)
    if kind == "wigley":
        b = count * beam * (1 - xi**2)
        s = (2.0 / 3.0) * b * draft
        zb = -3.0 * draft / 8.0
    else:
        b = np.full(n, count * beam)
        s = b * draft
        zb = -0.5 * draft
    d = np.full(n, draft)
    return x, w, b, s, d, zb


def _mesh_hulls(hull_meta: dict, v: dict, n_stations: int, where: str, base_dir):
    """The `jaxses.vessel_mesh.HullMesh` of a [hulls] table naming a mesh and its stations
    (`jaxses.vessel_mesh.mesh_stations`); VesselFileError naming the field (and the file) otherwise.
    Tested in tests/test_vessel_mesh.py (the error tests)."""
    from .vessel_mesh import HullMesh, default_wave_range, mesh_stations

    name = hull_meta["mesh"]
    if not isinstance(name, str) or not name.strip():
        raise VesselFileError(f"{where}: hulls.mesh must be a file name (a path relative to the vessel file),"
                              f" got {name!r}")
    path = Path(name).expanduser()
    if not path.is_absolute():
        path = Path(base_dir or ".") / path
    half = hull_meta.get("half")
    if half is not None and not isinstance(half, bool):
        raise VesselFileError(f"{where}: hulls.half must be true or false (the file holds the y >= 0 half of"
                              f" the vessel), got {half!r}")
    if half is not None and v["hulls.demihull_y"] is not None:
        raise VesselFileError(f"{where}: hulls.half and hulls.demihull_y cannot both be given: demihull_y says"
                              " the file holds one demi-hull (moved and mirrored), half that it holds the"
                              " y >= 0 half of the vessel")
    n_omega = hull_meta.get("n_omega", 24)
    if isinstance(n_omega, bool) or not isinstance(n_omega, int) or not 5 <= n_omega <= 1000:
        raise VesselFileError(f"{where}: hulls.n_omega must be an integer in [5, 1000] (frequencies of the"
                              f" hull table; the retardation kernel needs at least 5), got {n_omega!r}")
    sub = hull_meta.get("free_surface_subdivision", 1)
    if isinstance(sub, bool) or not isinstance(sub, int) or not 1 <= sub <= 16:
        raise VesselFileError(f"{where}: hulls.free_surface_subdivision must be an integer in [1, 16] (free-surface"
                              f" intervals per station interval along the hulls), got {sub!r}")
    spec = HullMesh(path=str(path), half=half, demihull_y=v["hulls.demihull_y"], stations=n_stations,
                    n_omega=n_omega, panels_per_wavelength=v["hulls.panels_per_wavelength"],
                    free_surface_subdivision=sub)
    fields = f"hulls.mesh = {name!r} ({path})"
    if half is not None:
        fields += f", hulls.half = {str(half).lower()}"
    if spec.demihull_y is not None:
        fields += f", hulls.demihull_y = {spec.demihull_y:g} m"
    try:
        mesh = spec.read()
        stations = mesh_stations(spec, mesh)
    except ValueError as e:
        raise VesselFileError(f"{where}: {fields}: {e}") from None
    lo, hi = default_wave_range(stations["length"], v["environment.g"])
    lo = lo if v["hulls.omega_min"] is None else v["hulls.omega_min"]
    hi = hi if v["hulls.omega_max"] is None else v["hulls.omega_max"]
    if not lo < hi:
        raise VesselFileError(f"{where}: hulls.omega_min ({lo:g} rad/s) must be below hulls.omega_max"
                              f" ({hi:g} rad/s): the wave frequencies the hull table covers")
    return dataclasses.replace(spec, omega_min=lo, omega_max=hi), stations


def load_vessel(name_or_path, *, hydro_options: dict | None = None) -> Vessel:
    """Load and validate a vessel (a shipped name such as "HYDROSES"/"DUTSES", or a TOML path)."""
    path = _vessel_path(name_or_path)
    with open(path, "rb") as f:
        try:
            data = tomllib.load(f)
        except tomllib.TOMLDecodeError as e:
            raise VesselFileError(f"{path}: not valid TOML: {e}") from None
    return vessel_from_dict(data, where=str(path), base_dir=path.parent, hydro_options=hydro_options)


def vessel_from_dict(data: dict, *, where="<dict>", base_dir=None, hydro_options=None) -> Vessel:
    """Validate a parsed vessel definition and build the Vessel pytree."""
    unknown = set(data) - TOP_KEYS
    if unknown:
        raise VesselFileError(f"{where}: unknown section(s) {sorted(unknown)}; allowed: {sorted(TOP_KEYS)}")
    vals: dict[tuple[str, str], float] = {}
    for sec in TOP_KEYS:
        table = data.get(sec, {})
        if not isinstance(table, dict):
            raise VesselFileError(f"{where}: [{sec}] must be a table")
        allowed = {k for (s, k) in SCHEMA if s == sec} | META_KEYS.get(sec, set())
        bad = set(table) - allowed
        if bad:
            raise VesselFileError(f"{where}: unknown key(s) {sorted(f'{sec}.{b}' for b in bad)}; allowed in [{sec}]: {sorted(allowed)}")
    hull_meta = data.get("hulls", {})
    uses_mesh = "mesh" in hull_meta
    wrong = [k for k in (PARAMETRIC_HULL_KEYS if uses_mesh else MESH_HULL_KEYS) if k in hull_meta]
    if wrong:
        raise VesselFileError(
            f"{where}: hulls.{wrong[0]} " + ("cannot be given with hulls.mesh (the mesh gives the hulls' shape"
                                             " and place); remove it" if uses_mesh else
                                             "is a setting of a hull mesh: it needs hulls.mesh = \"file\""))
    for (sec, key), spec in SCHEMA.items():
        table = data.get(sec, {})
        if key in table:
            vals[(sec, key)] = _value(sec, key, table[key], where)
        elif spec.required and not (uses_mesh and sec == "hulls" and key in PARAMETRIC_HULL_KEYS):
            raise VesselFileError(f"{where}: missing required field {sec}.{key} (unit {spec.unit})")
        else:
            vals[(sec, key)] = spec.default

    meta = data.get("vessel", {})
    name = str(meta.get("name", "vessel"))
    experiment = meta.get("experiment", "free")
    if experiment not in EXPERIMENTS:
        raise VesselFileError(f"{where}: vessel.experiment = {experiment!r}; allowed: {EXPERIMENTS}")
    kind = hull_meta.get("type", "wigley")
    if kind not in HULL_TYPES:
        raise VesselFileError(f"{where}: hulls.type = {kind!r}; allowed: {HULL_TYPES}")
    count = hull_meta.get("count", 2)
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise VesselFileError(f"{where}: hulls.count must be an integer >= 1, got {count!r}")
    n_stations = hull_meta.get("stations", 41)
    if isinstance(n_stations, bool) or not isinstance(n_stations, int) or not 3 <= n_stations <= 10000:
        raise VesselFileError(f"{where}: hulls.stations must be an integer in [3, 10000], got {n_stations!r}")
    free_surface = data.get("cushion", {}).get("free_surface", "rigid")
    if free_surface not in FREE_SURFACES:
        raise VesselFileError(f"{where}: cushion.free_surface = {free_surface!r}; allowed: "
                              + ", ".join(repr(f) for f in FREE_SURFACES))

    v = {f"{s}.{k}": x for (s, k), x in vals.items()}
    hydro = meta.get("hydro", "mesh" if uses_mesh else "none")
    if not isinstance(hydro, str):
        raise VesselFileError(f"{where}: vessel.hydro must be a string: 'none', 'mesh' or a hull-table file")
    if hydro == "mesh" and not uses_mesh:
        raise VesselFileError(f"{where}: vessel.hydro = 'mesh' needs a hull mesh (hulls.mesh = \"file\")")
    mesh_spec = stations = None
    if uses_mesh:
        mesh_spec, stations = _mesh_hulls(hull_meta, v, n_stations, where, base_dir)
        v["hulls.length"], v["hulls.draft"] = stations["length"], stations["mesh_draft"]
    # Cross-field checks (geometry that cannot close, inconsistent signs).
    if v["stern_seal.x_front"] >= v["bow_seal.x_attach"]:
        raise VesselFileError(
            f"{where}: stern_seal.x_front ({v['stern_seal.x_front']}) must lie aft of bow_seal.x_attach "
            f"({v['bow_seal.x_attach']}): the cushion length must be > 0"
        )
    if v["fan_bag.pressure0"] <= 0 or v["fan_cushion.pressure0"] <= 0:
        raise VesselFileError(f"{where}: fan pressures must be > 0 Pa")
    if not math.isinf(v["environment.depth"]) and v["environment.depth"] <= v["hulls.draft"]:
        raise VesselFileError(
            f"{where}: environment.depth = {v['environment.depth']} m must exceed hulls.draft = {v['hulls.draft']} m"
        )
    for f in ("gap_smoothing", "pressure_smoothing"):
        if v[f"leakage.{f}"] is None:
            # defaults scale with the vessel: 0.125 % of the wet-deck height (the converged DUTSES width,
            # docs/design.md 3.3.1), 0.5 % of the fan pressure
            v[f"leakage.{f}"] = (1.25e-3 * v["cushion.deck_height"] if f == "gap_smoothing"
                                 else 0.005 * v["fan_cushion.pressure0"])

    a = lambda name: jnp.asarray(v[name], dtype=float)  # noqa: E731
    env = Environment(g=a("environment.g"), rho_water=a("environment.rho_water"), rho_air=a("environment.rho_air"),
                      p_atm=a("environment.p_atm"), kappa=a("environment.kappa"), depth=v["environment.depth"])
    body = RigidBody(mass=a("body.mass"), pitch_inertia=a("body.pitch_inertia"), z_cg=a("body.z_cg"))
    if stations is None:
        x, w, b, s, d, zb = _hull_stations(kind, count, v["hulls.length"], v["hulls.beam"], v["hulls.draft"],
                                           v["hulls.x_center"], n=n_stations)
    else:
        x, w, b, s, d, zb = (stations[k] for k in ("x", "weights", "waterline_beam", "section_area", "draft",
                                                    "z_buoyancy"))

    radiation = None
    if hydro == "mesh":
        from .vessel_mesh import mesh_hull_coefficients

        try:
            ds, _, _ = mesh_hull_coefficients(mesh_spec, v["vessel.speed"], v["environment.depth"],
                                              v["environment.rho_water"], v["environment.g"])
        except ValueError as e:
            raise VesselFileError(f"{where}: hulls.mesh = {hull_meta['mesh']!r}: the panel method refused it:"
                                  f" {e}") from None
    elif hydro != "none":
        from .hydro_data import load_hydro_dataset

        hpath = _resolve_data_file(hydro, base_dir)
        if not hpath.exists():
            raise VesselFileError(f"{where}: vessel.hydro = {hydro!r}: file not found (or use 'none'"
                                  + (" or 'mesh')" if uses_mesh else ")"))
        ds = load_hydro_dataset(hpath)
    if hydro != "none":
        u_table = float(ds.attrs["forward_speed"])
        if u_table != 0.0 and abs(u_table - v["vessel.speed"]) > 1e-3 * max(abs(v["vessel.speed"]), 1e-9):
            # a zero-speed table is accepted at any speed (the zero-speed approximation); a forward-speed
            # table only at its own speed: its coefficients and encounter-frequency axis depend on U
            raise VesselFileError(f"{where}: vessel.hydro = {hydro!r} was computed at forward_speed = {u_table:g} m/s "
                                  f"but vessel.speed = {v['vessel.speed']:g} m/s; they must agree (within 0.1%)")
        # Kernel defaults scale with the hull, dt = 0.0127 sqrt(L/g), t_max = 200 sqrt(L/g) (0.05 s and
        # 790 s for HYDROSES: the zero-speed gap resonances between the hulls make the kernel ring for
        # minutes), 40 exponentials per kernel entry (B reproduced to 0.15%, see tests/test_radiation.py).
        tau = math.sqrt(v["hulls.length"] / v["environment.g"])
        opts = {"dt": 0.0127 * tau, "t_max": 200.0 * tau, "order": 40, **(hydro_options or {})}
        from .radiation import cached_radiation_model

        radiation = cached_radiation_model(ds, opts)

    hulls = Hulls(x=jnp.asarray(x), weights=jnp.asarray(w), waterline_beam=jnp.asarray(b),
                  section_area=jnp.asarray(s), draft=jnp.asarray(d), z_buoyancy=jnp.asarray(zb),
                  damping_scale=a("hulls.damping_scale"), radiation=radiation)
    water = None
    if free_surface == "dynamic":
        from .cushion_water import cached_cushion_water

        # the water's response to p_c over the cushion L_c x B_c at the vessel's speed and depth
        # (docs/design.md 3.2.1); computed once per machine and cached (jaxses.cushion_water.cache_dir)
        water = cached_cushion_water(v["bow_seal.x_attach"] - v["stern_seal.x_front"], v["cushion.beam"],
                                     v["vessel.speed"], v["environment.depth"], v["environment.rho_water"],
                                     v["environment.g"], omega_max=v["cushion.water_omega_max"])
    coupling = None
    coupling_file = data.get("cushion", {}).get("hull_coupling")
    if coupling_file is not None:
        coupling = _hull_coupling(coupling_file, where, base_dir, hydro, free_surface, water, v)
    cushion = Cushion(beam=a("cushion.beam"), deck_height=a("cushion.deck_height"),
                      diaphragm_compliance=a("cushion.diaphragm_compliance"), water=water,
                      hull_coupling=coupling, free_surface=free_surface)

    def fan(sec):
        dyn = data.get(sec, {}).get("dynamic", False)
        if not isinstance(dyn, bool):
            raise VesselFileError(f"{where}: {sec}.dynamic must be true or false")
        return Fan(flow0=a(f"{sec}.flow0"), pressure0=a(f"{sec}.pressure0"), slope=a(f"{sec}.slope"),
                   lag=a(f"{sec}.lag"), dynamic=dyn)

    leakage = Leakage(**{k: a(f"leakage.{k}") for k in ("bow_coefficient", "stern_coefficient",
                                                          "bag_orifice_coefficient", "bag_orifice_area",
                                                          "gap_smoothing", "pressure_smoothing")})
    try:
        bow = BowFingerSeal(**{k: a(f"bow_seal.{k}") for k in ("x_attach", "z_attach", "length", "angle")})
        stern = SternBagSeal(**{k: a(f"stern_seal.{k}") for k in ("x_front", "z_front", "x_aft", "z_aft",
                                                                    "x_web", "z_web", "length_front",
                                                                    "length_aft", "length_web")})
    except ValueError as e:
        raise VesselFileError(f"{where}: {e}") from None
    return Vessel(speed=a("vessel.speed"), environment=env, body=body, hulls=hulls, cushion=cushion,
                  fan_cushion=fan("fan_cushion"), fan_bag=fan("fan_bag"), leakage=leakage, bow_seal=bow,
                  stern_seal=stern, name=name, experiment=experiment)


def vessel_hull_coefficients(name_or_path):
    """The hull coefficients of a vessel file whose hulls are a mesh (``[hulls] mesh``), computed by the
    panel method or read from their cache exactly as `load_vessel` does (`jaxses.vessel_mesh.
    mesh_hull_coefficients`): the whole file is validated first (without the hull table or the cushion
    water). Returns (Dataset, cache file, whether it was read from the cache). `jaxses hydro VESSEL.toml`
    uses it to precompute them. Tested in tests/test_vessel_mesh.py::test_cli_precomputes_a_vessel_table.
    """
    import copy

    from .vessel_mesh import mesh_hull_coefficients

    path = _vessel_path(name_or_path)
    data = read_vessel_dict(path)
    hull_meta = data.get("hulls", {})
    if "mesh" not in hull_meta:
        raise VesselFileError(f"{path}: its hulls are parametric (hulls.type); only a vessel naming a hull mesh"
                              " (hulls.mesh) has hull coefficients to compute")
    check = copy.deepcopy(data)
    check.setdefault("vessel", {})["hydro"] = "none"
    check.setdefault("cushion", {})["free_surface"] = "rigid"
    vessel = vessel_from_dict(check, where=str(path), base_dir=path.parent)
    v = {f"hulls.{k}": (_value("hulls", k, hull_meta[k], str(path)) if k in hull_meta
                        else SCHEMA[("hulls", k)].default)
         for k in ("demihull_y", "omega_min", "omega_max", "panels_per_wavelength")}
    v["environment.g"] = float(vessel.environment.g)
    spec, _ = _mesh_hulls(hull_meta, v, hull_meta.get("stations", 41), str(path), path.parent)
    env = vessel.environment
    try:
        return mesh_hull_coefficients(spec, float(vessel.speed), env.depth, float(env.rho_water), float(env.g))
    except ValueError as e:
        raise VesselFileError(f"{path}: hulls.mesh = {hull_meta['mesh']!r}: the panel method refused it: {e}"
                              ) from None


def read_vessel_dict(name_or_path) -> dict:
    """The raw parsed TOML of a vessel (for editing and re-saving)."""
    with open(_vessel_path(name_or_path), "rb") as f:
        return tomllib.load(f)


def _toml_scalar(x):
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, (int, float)):
        if isinstance(x, float) and math.isinf(x):
            return '"inf"'
        return repr(float(x)) if isinstance(x, float) else str(x)
    if isinstance(x, str):
        return '"' + x.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(x, list):
        return "[" + ", ".join(_toml_scalar(e) for e in x) + "]"
    if isinstance(x, dict):
        return "{ " + ", ".join(f"{k} = {_toml_scalar(e)}" for k, e in x.items()) + " }"
    raise TypeError(f"cannot write {type(x).__name__} to TOML")


def dumps_vessel_dict(data: dict) -> str:
    lines = []
    for sec, table in data.items():
        lines.append(f"[{sec}]")
        for k, e in table.items():
            lines.append(f"{k} = {_toml_scalar(e)}")
        lines.append("")
    return "\n".join(lines)


def save_vessel_dict(data: dict, path) -> None:
    """Write a vessel TOML atomically (jaxses._files.write_text: temporary file, fsync, os.replace; nothing
    half-written on disk)."""
    from ._files import write_text

    text = dumps_vessel_dict(data)
    tomllib.loads(text)  # round-trip check before anything touches the target
    write_text(Path(path), text)


def updated_vessel_dict(data: dict, values: dict, source: str) -> dict:
    """A copy of a vessel dict with dotted-name values replaced (e.g. fitted parameters), keeping units."""
    import copy

    out = copy.deepcopy(data)
    for name, value in values.items():
        sec, key = name.split(".", 1)
        if (sec, key) not in SCHEMA:
            raise KeyError(f"{name!r} is not a vessel-file field")
        unit = SCHEMA[(sec, key)].unit
        out.setdefault(sec, {})[key] = {"value": float(value), "unit": unit, "source": source}
    return out
