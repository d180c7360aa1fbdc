"""Hull hydrodynamic coefficients: the one interface through which they enter the simulator.

A *hydro Dataset* is an `xarray.Dataset` with Capytaine-like names (docs/design.md sections 2, 3.5):

    dims / coords
        omega           (n_w,)  encounter frequency [rad/s], > 0, strictly increasing
        radiating_dof   ("heave", "pitch")   the moving dof j
        influenced_dof  ("heave", "pitch")   the dof i on which the force acts
        wave_direction  (n_b,)  radians, direction the waves travel to, measured from +x (Capytaine's
                        convention): pi = head seas (towards -x), 0 = following seas. On input the
                        strings "head" and "following" are accepted and converted to pi and 0.
    variables
        added_mass          (omega, influenced_dof, radiating_dof)  [kg | kg m | kg m^2]
        radiation_damping   (omega, influenced_dof, radiating_dof)  [kg/s | kg m/s | kg m^2/s]
        excitation_force    (omega, wave_direction, influenced_dof) complex [N/m | N m/m]
        Froude_Krylov_force, diffraction_force (optional, as excitation_force)
    attrs
        forward_speed [m/s], water_depth [m] (inf allowed), rho [kg/m^3], g [m/s^2]; each variable has a
        'units' attribute.

Conventions (docs/design.md 2): x forward, y port, z up, origin on the calm water above the CG;
heave up positive [m], pitch bow-down positive [rad] (right-handed about +y; a hull point at x moves
vertically by eta3 - x eta5), both about the origin. Complex amplitudes a(t) = Re{a_hat exp(+i w t)}.
Head seas: zeta(x, t) = A cos(w_e t + k x) in the ship frame; the excitation X is per unit amplitude,
F(t) = Re{X A exp(i w_e t)}, phase referenced to the origin. Entry [i, j] of a (2, 2) block is the force on
dof i (influenced) due to motion of dof j (radiating); arrays are always transposed by dimension name.

Capytaine uses a(t) = Re{a_hat exp(-i w t)}; `from_capytaine` converts (complex conjugate of the forces;
A and B are real and unchanged) — the only place where that conversion happens. With Capytaine's incident
wave, exp(i k (x cos b + y sin b) - i w t), the conjugate for b = pi is exactly our head-sea zeta above.
"""

from __future__ import annotations

import math
import os
import warnings

import numpy as np
import xarray as xr

from ._files import atomic_file, merge_complex, split_complex

__all__ = [
    "DOFS",
    "HEAD",
    "FOLLOWING",
    "UNITS",
    "make_hydro_dataset",
    "validate_hydro_dataset",
    "wave_direction_to_radians",
    "select_heading",
    "from_capytaine",
    "save_hydro_dataset",
    "load_hydro_dataset",
]

DOFS = ("heave", "pitch")
HEAD = math.pi
FOLLOWING = 0.0
_DIRECTION_NAMES = {"head": HEAD, "following": FOLLOWING}

UNITS = {
    "added_mass": "kg (heave-heave) | kg m (heave-pitch, pitch-heave) | kg m^2 (pitch-pitch)",
    "radiation_damping": "kg/s (heave-heave) | kg m/s (heave-pitch, pitch-heave) | kg m^2/s (pitch-pitch)",
    "excitation_force": "N/m (heave) | N m/m (pitch); per unit wave amplitude, exp(+i omega t), phase at origin",
    "Froude_Krylov_force": "N/m (heave) | N m/m (pitch); per unit wave amplitude, exp(+i omega t), phase at origin",
    "diffraction_force": "N/m (heave) | N m/m (pitch); per unit wave amplitude, exp(+i omega t), phase at origin",
    "omega": "rad/s (encounter frequency)",
    "wave_direction": "rad (direction of propagation from +x; pi = head seas, 0 = following)",
}
_RADIATION_VARS = ("added_mass", "radiation_damping")
_FORCE_VARS = ("excitation_force", "Froude_Krylov_force", "diffraction_force")
_REQUIRED_ATTRS = ("forward_speed", "water_depth", "rho", "g")


def wave_direction_to_radians(value) -> float:
    """"head" -> pi, "following" -> 0, or a number in radians (pi = head seas) returned as float."""
    if isinstance(value, (str, np.str_)):
        key = str(value).strip().lower()
        if key not in _DIRECTION_NAMES:
            raise ValueError(f"wave_direction {value!r} not understood: use 'head', 'following' or radians")
        return _DIRECTION_NAMES[key]
    beta = float(value)
    if not math.isfinite(beta):
        raise ValueError(f"wave_direction must be finite, got {value!r}")
    return beta


def _same_direction(a: float, b: float, tol: float = 1e-6) -> bool:
    d = (a - b + math.pi) % (2 * math.pi) - math.pi
    return abs(d) < tol


def select_heading(da: xr.DataArray, wave_direction) -> xr.DataArray:
    """Select one wave_direction ("head", "following" or radians, modulo 2 pi) from a DataArray."""
    beta = wave_direction_to_radians(wave_direction)
    values = [float(v) for v in da["wave_direction"].values]
    for k, v in enumerate(values):
        if _same_direction(v, beta):
            return da.isel(wave_direction=k)
    raise ValueError(f"wave_direction {wave_direction!r} ({beta:.6g} rad) not in the dataset; available: {values}")


def make_hydro_dataset(
    omega,
    added_mass,
    radiation_damping,
    excitation_force,
    wave_direction=("head",),
    *,
    forward_speed: float = 0.0,
    water_depth: float = math.inf,
    rho: float = 1025.0,
    g: float = 9.81,
    Froude_Krylov_force=None,
    diffraction_force=None,
    attrs=None,
) -> xr.Dataset:
    """Build a validated hydro Dataset from arrays.

    Args:
        omega: (n_w,) [rad/s]. added_mass, radiation_damping: (n_w, 2, 2) indexed [omega, influenced,
        radiating] [kg ..., kg/s ...]. excitation_force (and FK, diffraction): (n_w, n_b, 2) complex
        [N/m, N m/m]. wave_direction: (n_b,) names or radians. Scalars as in the module docstring.
    """
    betas = [wave_direction_to_radians(b) for b in wave_direction]
    coords = {"omega": np.asarray(omega, float), "influenced_dof": list(DOFS),
              "radiating_dof": list(DOFS), "wave_direction": np.asarray(betas, float)}
    data = {
        "added_mass": (("omega", "influenced_dof", "radiating_dof"), np.asarray(added_mass, float)),
        "radiation_damping": (("omega", "influenced_dof", "radiating_dof"), np.asarray(radiation_damping, float)),
        "excitation_force": (("omega", "wave_direction", "influenced_dof"), np.asarray(excitation_force, complex)),
    }
    if Froude_Krylov_force is not None:
        data["Froude_Krylov_force"] = (("omega", "wave_direction", "influenced_dof"),
                                       np.asarray(Froude_Krylov_force, complex))
    if diffraction_force is not None:
        data["diffraction_force"] = (("omega", "wave_direction", "influenced_dof"),
                                     np.asarray(diffraction_force, complex))
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(dict(attrs or {}))
    ds.attrs.update(forward_speed=float(forward_speed), water_depth=float(water_depth), rho=float(rho), g=float(g))
    return validate_hydro_dataset(ds)


def _check_dofs(ds, name):
    if name not in ds.coords:
        raise ValueError(f"hydro dataset: missing coordinate {name!r} (expected values {list(DOFS)})")
    vals = [str(v) for v in ds[name].values]
    missing = [d for d in DOFS if d not in vals]
    if missing:
        raise ValueError(f"hydro dataset: coordinate {name!r} lacks {missing} (has {vals}); "
                         "dof names are lower-case 'heave', 'pitch' (use from_capytaine for Capytaine data)")


def validate_hydro_dataset(ds: xr.Dataset, symmetry_rtol: float = 1e-2) -> xr.Dataset:
    """Check a hydro Dataset and return it normalised (dims in canonical order, dofs selected in the order
    ("heave", "pitch"), wave_direction in radians, complex forces, 'units' attributes set).

    Raises ValueError naming the offending variable / coordinate / attribute. Warns (UserWarning) when at
    zero forward speed A or B is not symmetric within `symmetry_rtol` (relative to max|entry|), or when a
    diagonal damping is negative.
    """
    if not isinstance(ds, xr.Dataset):
        raise ValueError(f"hydro dataset must be an xarray.Dataset, got {type(ds).__name__}")
    for var in ("added_mass", "radiation_damping", "excitation_force"):
        if var not in ds.data_vars:
            raise ValueError(f"hydro dataset: missing variable {var!r}")
    # omega
    if "omega" not in ds.dims:
        raise ValueError("hydro dataset: 'omega' must be a dimension (encounter frequency [rad/s])")
    omega = np.asarray(ds["omega"].values, float)
    if omega.ndim != 1 or omega.size < 1:
        raise ValueError("hydro dataset: 'omega' must be 1-D with at least 1 frequency")
    if not np.all(np.isfinite(omega)) or np.any(omega <= 0):
        raise ValueError(f"hydro dataset: 'omega' must be finite and > 0 (min {np.min(omega)!r})")
    if np.any(np.diff(omega) <= 0):
        raise ValueError("hydro dataset: 'omega' must be strictly increasing")
    _check_dofs(ds, "radiating_dof")
    _check_dofs(ds, "influenced_dof")
    if "wave_direction" not in ds.dims:
        raise ValueError("hydro dataset: 'wave_direction' must be a dimension of excitation_force")
    ds = ds.assign_coords(
        wave_direction=np.array([wave_direction_to_radians(b) for b in ds["wave_direction"].values], float),
        radiating_dof=[str(v) for v in ds["radiating_dof"].values],
        influenced_dof=[str(v) for v in ds["influenced_dof"].values],
    )
    ds = ds.sel(radiating_dof=list(DOFS), influenced_dof=list(DOFS))
    out = {}
    for var in _RADIATION_VARS:
        da = ds[var]
        want = ("omega", "influenced_dof", "radiating_dof")
        if set(da.dims) != set(want):
            raise ValueError(f"hydro dataset: variable {var!r} has dims {da.dims}, expected {want}")
        if np.iscomplexobj(da.values):
            raise ValueError(f"hydro dataset: variable {var!r} must be real")
        da = da.transpose(*want).astype(float)
        if not np.all(np.isfinite(da.values)):
            raise ValueError(f"hydro dataset: variable {var!r} has non-finite values")
        out[var] = da
    for var in _FORCE_VARS:
        if var not in ds.data_vars:
            continue
        da = ds[var]
        want = ("omega", "wave_direction", "influenced_dof")
        if set(da.dims) != set(want):
            raise ValueError(f"hydro dataset: variable {var!r} has dims {da.dims}, expected {want}")
        da = da.transpose(*want).astype(complex)
        if not np.all(np.isfinite(da.values)):
            raise ValueError(f"hydro dataset: variable {var!r} has non-finite values")
        out[var] = da
    attrs = dict(ds.attrs)
    for key in _REQUIRED_ATTRS:
        if key not in attrs:
            raise ValueError(f"hydro dataset: missing attribute {key!r} (forward_speed [m/s], water_depth [m], "
                             "rho [kg/m^3], g [m/s^2])")
        try:
            attrs[key] = float(np.asarray(attrs[key]).item())
        except (TypeError, ValueError):
            raise ValueError(f"hydro dataset: attribute {key!r} must be a number, got {attrs[key]!r}") from None
    if not math.isfinite(attrs["forward_speed"]):
        raise ValueError("hydro dataset: attribute 'forward_speed' must be finite")
    for key in ("rho", "g"):
        if not (math.isfinite(attrs[key]) and attrs[key] > 0):
            raise ValueError(f"hydro dataset: attribute {key!r} must be finite and > 0, got {attrs[key]}")
    if not attrs["water_depth"] > 0:
        raise ValueError(f"hydro dataset: attribute 'water_depth' must be > 0 (inf for deep water), got {attrs['water_depth']}")
    new = xr.Dataset(out, coords={"omega": omega, "influenced_dof": list(DOFS), "radiating_dof": list(DOFS),
                                  "wave_direction": ds["wave_direction"].values})
    new.attrs.update(attrs)
    for var in list(new.data_vars) + ["omega", "wave_direction"]:
        new[var].attrs["units"] = UNITS[var]
    if attrs["forward_speed"] == 0.0:
        for var in _RADIATION_VARS:
            M = new[var].values
            scale = np.max(np.abs(M)) or 1.0
            asym = np.max(np.abs(M - np.swapaxes(M, 1, 2))) / scale
            if asym > symmetry_rtol:
                warnings.warn(f"hydro dataset: variable {var!r} is not symmetric at zero forward speed "
                              f"(max |M_ij - M_ji| / max|M| = {asym:.3g})", UserWarning, stacklevel=2)
        Bd = new["radiation_damping"].values[:, [0, 1], [0, 1]]
        if np.any(Bd < -1e-6 * np.max(np.abs(Bd))):
            warnings.warn("hydro dataset: variable 'radiation_damping' has negative diagonal values at zero "
                          "forward speed", UserWarning, stacklevel=2)
    return new


# ------------------------------------------------------------------------------------------------------
# Capytaine boundary
# ------------------------------------------------------------------------------------------------------


def _merge_capytaine_complex(ds: xr.Dataset) -> xr.Dataset:
    """Undo capytaine.io.xarray.separate_complex_values (a 'complex' dim with coords 're', 'im')."""
    if "complex" not in ds.dims:
        return ds
    ds = ds.copy()
    for var in list(ds.data_vars):
        if "complex" in ds[var].dims:
            da = ds[var]
            ds[var] = da.sel(complex="re", drop=True) + 1j * da.sel(complex="im", drop=True)
    return ds.drop_vars("complex", errors="ignore")


def _scalar_coord(ds, name, default):
    if name in ds.coords or name in ds.data_vars:
        v = np.asarray(ds[name].values)
        if v.size != 1:
            raise ValueError(f"from_capytaine: {name!r} has {v.size} values; select one first "
                             f"(e.g. ds.sel({name}=...))")
        return float(v.reshape(()))
    return float(ds.attrs.get(name, default))


def from_capytaine(ds_or_path, rotation_center_tol: float = 1e-9) -> xr.Dataset:
    """Convert a Capytaine (3.x) result Dataset, or its netCDF file, into a hydro Dataset.

    Accepts the output of `capytaine.assemble_dataset` (complex variables) or a netCDF file written by
    `capytaine.export_dataset` / `separate_complex_values` (a 'complex' dim with 're', 'im').
    Steps: complex-conjugate the forces (Capytaine's exp(-i w t) -> our exp(+i w t); added mass and
    damping are real and unchanged); rename dofs "Heave"/"Pitch" (also "body__Heave") to "heave"/"pitch";
    select them; if the rotation centre c = (xc, yc, zc) is not the origin, transfer the pitch dof to the
    origin: pitch_O = pitch_c + zc surge - xc heave, i.e. forces F' = T F and matrices M' = T M T^T
    (needs the "Surge" dof when zc != 0); copy forward_speed, water_depth, rho, g into attributes.

    Only forward_speed = 0 is supported (at U > 0 Capytaine's omega is the wave frequency, not the
    encounter frequency). Returns a validated hydro Dataset.
    """
    if isinstance(ds_or_path, (str, os.PathLike)):
        with xr.open_dataset(ds_or_path) as f:
            ds = f.load()
    elif isinstance(ds_or_path, xr.Dataset):
        ds = ds_or_path
    else:
        raise ValueError(f"from_capytaine: expected an xarray.Dataset or a path, got {type(ds_or_path).__name__}")
    ds = _merge_capytaine_complex(ds)
    if "omega" not in ds.dims:
        if "omega" in ds.coords and ds["omega"].ndim == 1:
            ds = ds.swap_dims({ds["omega"].dims[0]: "omega"})
        else:
            raise ValueError("from_capytaine: dataset has no 'omega' dimension or coordinate")
    U = _scalar_coord(ds, "forward_speed", 0.0)
    if U != 0.0:
        raise ValueError(f"from_capytaine: forward_speed = {U} m/s; only zero-speed Capytaine data are supported "
                         "(its omega is then the encounter frequency)")
    depth = _scalar_coord(ds, "water_depth", math.inf)
    rho = _scalar_coord(ds, "rho", 1000.0)
    g = _scalar_coord(ds, "g", 9.81)
    ds = ds.sortby("omega")
    if np.any(~np.isfinite(ds["omega"].values)) or np.any(ds["omega"].values <= 0):
        ds = ds.sel(omega=ds["omega"].values[np.isfinite(ds["omega"].values) & (ds["omega"].values > 0)])

    # dof names
    def rename(values, dim):
        out = []
        for v in values:
            base = str(v).split("__")[-1].lower()
            out.append(base)
        if len(set(out)) != len(out):
            raise ValueError(f"from_capytaine: {dim} names {list(map(str, values))} are ambiguous after "
                             "stripping body prefixes; convert one rigid body (or a merged body) at a time")
        return out

    ds = ds.assign_coords(radiating_dof=rename(ds["radiating_dof"].values, "radiating_dof"),
                          influenced_dof=rename(ds["influenced_dof"].values, "influenced_dof"))
    # rotation centre
    c = np.zeros(3)
    if "rotation_center" in ds.coords or "rotation_center" in ds.data_vars:
        rc = np.asarray(ds["rotation_center"].values, float)
        if rc.size != 3:
            raise ValueError(f"from_capytaine: rotation_center has shape {rc.shape}; one rigid body expected")
        c = rc.reshape(3)
    xc, _, zc = c
    dofs = [str(d) for d in ds["radiating_dof"].values]
    if abs(zc) > rotation_center_tol and "surge" not in dofs:
        raise ValueError(f"from_capytaine: rotation centre z = {zc} m != 0 and no 'Surge' dof to transfer pitch "
                         "to the origin; recompute with rotation_center=(0, 0, 0) or include Surge")
    # transfer matrix T (ours <- capytaine) on the basis `basis`
    basis = ["surge", "heave", "pitch"] if "surge" in dofs else ["heave", "pitch"]
    T = np.zeros((2, len(basis)))
    T[0, basis.index("heave")] = 1.0
    T[1, basis.index("pitch")] = 1.0
    T[1, basis.index("heave")] = -xc
    if "surge" in basis:
        T[1, basis.index("surge")] = zc
    Tda = xr.DataArray(T, dims=("new", "old"), coords={"new": list(DOFS), "old": basis})
    out = {}
    for var in _RADIATION_VARS:
        if var not in ds:
            raise ValueError(f"from_capytaine: missing variable {var!r} (solve the radiation problems)")
        M = ds[var].sel(influenced_dof=basis, radiating_dof=basis)
        M = M.rename(influenced_dof="old").dot(Tda.rename(new="influenced_dof"), dim="old")
        M = M.rename(radiating_dof="old").dot(Tda.rename(new="radiating_dof"), dim="old")
        out[var] = M.transpose("omega", "influenced_dof", "radiating_dof")
    if "excitation_force" not in ds and "Froude_Krylov_force" in ds and "diffraction_force" in ds:
        ds["excitation_force"] = ds["Froude_Krylov_force"] + ds["diffraction_force"]
    for var in _FORCE_VARS:
        if var not in ds:
            if var == "excitation_force":
                raise ValueError("from_capytaine: missing variable 'excitation_force' (solve the diffraction problems)")
            continue
        F = np.conj(ds[var].sel(influenced_dof=basis))
        F = F.rename(influenced_dof="old").dot(Tda.rename(new="influenced_dof"), dim="old")
        out[var] = F.transpose("omega", "wave_direction", "influenced_dof")
    new = xr.Dataset(out)
    new = new.drop_vars([k for k in new.coords if k not in ("omega", "influenced_dof", "radiating_dof",
                                                             "wave_direction")])
    new.attrs.update(forward_speed=U, water_depth=depth, rho=rho, g=g,
                     source=f"capytaine {ds.attrs.get('capytaine_version', '?')}",
                     phase_convention="exp(+i omega t) (converted from Capytaine's exp(-i omega t))",
                     rotation_center_original=f"{c.tolist()}")
    return validate_hydro_dataset(new)


# ------------------------------------------------------------------------------------------------------
# netCDF I/O
# ------------------------------------------------------------------------------------------------------


def save_hydro_dataset(ds: xr.Dataset, path) -> None:
    """Write a hydro Dataset to netCDF, each complex variable as `<name>_real`, `<name>_imag`
    (jaxses._files.split_complex), atomically (jaxses._files.atomic_file: an interrupted write never
    leaves a half-written file at `path`). Checked by tests/test_hydro_data.py."""
    ds = validate_hydro_dataset(ds)
    out = split_complex(ds)
    for k, v in list(out.attrs.items()):
        if isinstance(v, bool):
            out.attrs[k] = int(v)
    encoding = {v: {"zlib": True, "complevel": 4} for v in out.data_vars}
    with atomic_file(path) as tmp:
        out.to_netcdf(tmp, engine="netcdf4", encoding=encoding)


def load_hydro_dataset(path) -> xr.Dataset:
    """Read a file written by `save_hydro_dataset` (jaxses._files.merge_complex joins the `_real`/`_imag`
    pairs) and validate it."""
    with xr.open_dataset(path, engine="netcdf4") as f:
        raw = f.load()
    return validate_hydro_dataset(merge_complex(raw))
