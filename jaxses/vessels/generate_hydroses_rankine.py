"""Generate jaxses/vessels/hydroses_hulls_rankine.nc: forward-speed hull coefficients of the HYDROSES
side hulls from the jaxses 3-D Rankine panel method (docs/design.md 3.5, `jaxses.hydro.solve`).

The vessel file `hydroses.toml` reads this table. It replaces the zero-speed Capytaine stand-in
(`hydroses_hulls.nc`, still shipped and made by `generate_hydroses_hydro.py`) which has no
forward-speed effects; at 45 knots (Froude number 0.60) those effects are large (B33 at omega_e = 1
rad/s is 58 times the zero-speed value, B55 9 times).

Geometry (docs/design.md 2 axes, origin on calm water above the CG; the same hulls as the
stand-in): two Wigley side hulls of length L = 153 m centred on x = 0, waterline beam b = 4.5 m,
draft T = 1.2 m, centre planes y = +-15.25 m,

    y - y_c = +-(b/2) (1 - (2x/L)^2) (1 - (z/T)^2).

`jaxses.hydro.catamaran(..., demihull="wigley")` panels each hull with ``nx`` cosine-spaced stations
and ``nz`` panels over the draft; the solver uses the port/starboard symmetry.

Problem: speed U = 23.15 m/s (paper 4.1: 45 knots), deep water, head seas; heave and pitch radiation
about the origin and diffraction, per encounter frequency omega_e. The free surface between and
around the hulls is the Kelvin-Neumann linearisation about the uniform stream (no steady wave, no
cushion-pressure patch: the simulator's cushion acts on a rigid water plane, `cushion.free_surface =
"rigid"`). tau = U omega_e / g > 1/4 over the whole table (omega_e > 0.106 rad/s), so the upwind
(Dawson) free-surface differences are used and no following-sea wave has these encounter
frequencies: the table holds head seas only.

Grid per frequency (`GRID`): `free_surface_grid(..., speed=U)` (anisotropic: x spacing from the
shortest wave trailing the hull, y spacing from the lateral wave 2 pi g / omega_e^2), 6 panels per
wavelength, 1.5 wavelengths and 1 beach wavelength, at least 0.5 L ahead and astern and 0.1 L beside
the hulls, spacing growing by 1.3 from the hull's end stations. Measured before the choice (hull at
nx = 30, nz = 3): omega_e = 1 rad/s, 2856 panels vs an isotropic 10126-panel grid: A33, B33, A55,
B55 within 0.2, 0.25, 0.4, 0.7 %; omega_e = 3 rad/s, 6 -> 8 panels per wavelength: A33 0.25 %,
B33 1.0 %, A55 0.5 %, B55 0.9 %, |X| 0.03 %; hull nx 30 -> 40: B33 0.25 %, A55 0.3 %, |X3| 0.6 %,
|X5| 1.3 %; omega_e = 5 rad/s, 6 -> 8 per wavelength: A 0.2 %, B33 1.8 %, B55 2.0 %, |X| 0.1 %;
omega_e = 0.3 rad/s, growth 1.15 -> 1.3: 0.2-0.33 %, but 0.5 instead of 1.5 wavelengths moves A33,
A55 by 4-5 %.

Beside the hulls the free surface's x nodes are the hull's stations (cosine-spaced, 6.0 m apart
amidships), which `panels_per_wavelength` does not refine; each frequency's grid splits every station
interval into `hull_subdivision(omega_e)` parts: the fewest giving PANELS_PER_TRAILING_WAVE (20) panels per
trailing wavelength lambda_x amidships, within MAX_PANELS (12 000) free-surface panels
(docs/studies/free_surface_x_spacing.py: with the stations alone |X3| and |X5| at omega_e = 3 rad/s were
9.5 % and 8.3 % off the 4-part grid, A and B 0.3 %). That gives 1 part below omega_e = 0.5 rad/s, 2 to
1.4, 3 to 2.3 and 4 to 4.0 rad/s; above 3.4 rad/s the panel budget caps it (fewer than 20 per lambda_x:
the attribute ``panels_per_trailing_wave``; 3 per lambda_x at 5.6-6.2 rad/s, as before). The table's own
checks (`CHECKS`, one more part at 1 and 3 rad/s among them) are stored in the file's ``grid_check``
attribute.

Run:  python -m jaxses.vessels.generate_hydroses_rankine  [--nx 40 --nz 3 --ppw 6 --out PATH]
(27 minutes on two cores, 11 GB; 20 of them the frequencies above 3.4 rad/s and the checks)
"""

from __future__ import annotations

import argparse
import datetime
import json
import math
import time
import warnings
from pathlib import Path

import numpy as np

from jaxses.vessels.generate_hydroses_hydro import (  # the same hulls as the stand-in
    BEAM,
    DRAFT,
    GEOMETRY,
    HULL_Y,
    LENGTH,
)

SPEED = 23.15  # [m/s], 45 knots
OUT = Path(__file__).with_name("hydroses_hulls_rankine.nc")
# Encounter frequencies [rad/s]: the HYDROSES wave range 0.2..1.4 rad/s in head seas at 45 kn maps to
# omega_e = 0.29..6.03 rad/s; finer where A and B vary fastest.
OMEGA = np.round(np.concatenate([np.arange(0.2, 1.0, 0.05), np.arange(1.0, 3.0, 0.1), np.arange(3.0, 4.0, 0.2),
                                 np.arange(4.0, 6.01, 0.4), [6.2]]), 6)
# Free-surface grid (jaxses.hydro.free_surface_grid keywords, speed = U added): 1.5 wavelengths and one
# beach wavelength; at least 0.5 L ahead and astern and 0.1 L (15 m) beside the hulls; spacing growing
# by 1.3 from the hull's end stations.
GRID = dict(panels_per_wavelength=6.0, n_wavelengths=1.5, beach_wavelengths=1.0, min_extent=0.5,
            lateral_extent=0.1, growth=1.3)
# Along the hulls the free surface's x nodes are the stations split into `hull_subdivision(omega_e)`
# parts: about PANELS_PER_TRAILING_WAVE panels per trailing wavelength lambda_x where the stations are
# farthest apart, as long as the grid keeps to MAX_PANELS (docs/studies/free_surface_x_spacing.py: at
# omega_e = 3 rad/s 20 per lambda_x change the next split by <= 1.2 %; 12 000 panels is about 90 s and 11 GB
# for one solve on two cores).
PANELS_PER_TRAILING_WAVE = 20.0
MAX_PANELS = 12_000
# Grid checks stored in the file: (omega_e, what is changed); "hull_subdivision": +1 is one more part;
# "base_subdivision": both grids of the check split that way instead of `hull_subdivision(omega_e)` (at
# 5.2 rad/s the wider grid with the table's split would have 17 856 panels, more than this machine holds)
CHECKS = ((1.0, dict(panels_per_wavelength=8.0)), (3.0, dict(panels_per_wavelength=8.0)),
          (3.0, dict(lateral_extent=0.2)), (0.3, dict(growth=1.15)),
          (5.2, dict(lateral_extent=0.2, base_subdivision=1)),
          (1.0, dict(hull_subdivision=+1)), (3.0, dict(hull_subdivision=+1)))
_VARS = ("added_mass", "radiation_damping", "excitation_force", "Froude_Krylov_force", "diffraction_force")


def hydroses_hulls(nx: int = 40, nz: int = 3):
    """The two Wigley side hulls as a `jaxses.hydro.Mesh` (separation 2 * HULL_Y)."""
    import jaxses.hydro as H

    return H.catamaran(2 * HULL_Y, "wigley", length=LENGTH, beam=BEAM, draft=DRAFT, nx=nx, nz=nz)


def trailing_wavelength(omega_e: float, speed: float = SPEED, g: float = 9.81) -> float:
    """lambda_x = 2 pi / k_2 [m], k_2 = g (1 + 2 tau + sqrt(1 + 4 tau)) / (2 U^2), tau = U omega_e / g: the
    shorter wave trailing the hulls at encounter frequency omega_e [rad/s] (deep water; docs/design.md 3.5)."""
    tau = speed * omega_e / g
    return 2 * math.pi * 2 * speed**2 / (g * (1 + 2 * tau + math.sqrt(1 + 4 * tau)))


def hull_subdivision(mesh, omega_e: float, grid: dict = GRID, speed: float = SPEED,
                     per_wave: float = PANELS_PER_TRAILING_WAVE, max_panels: int = MAX_PANELS) -> int:
    """The free-surface grid's `hull_subdivision` at omega_e [rad/s]: the smallest n with at least
    ``per_wave`` panels per trailing wavelength (`trailing_wavelength`) along the hulls where their stations
    are farthest apart, lowered while the grid has more than ``max_panels`` panels (then the table's attribute
    ``panels_per_trailing_wave`` says what it got; the cushion table's grids, the same with the patch's
    panels marked, have the same count). Checked by tests/hydro/test_hydroses_table.py against the tables'
    stored subdivisions."""
    import jaxses.hydro as H

    n = max(1, math.ceil(per_wave * largest_station_gap(mesh) / trailing_wavelength(omega_e, speed)))
    while n > 1 and H.free_surface_grid(mesh, float(omega_e), speed=speed, hull_subdivision=n,
                                        **grid).n_panels > max_panels:
        n -= 1
    return n


def largest_station_gap(mesh) -> float:
    """The largest x distance between neighbouring hull stations [m] (amidships on cosine spacing)."""
    x = np.unique(np.round(np.asarray(mesh.vertices)[:, :, 0], 9))
    return float(np.max(np.diff(x)))


def solve_one(mesh, omega_e: float, grid: dict, speed: float = SPEED, rho: float = 1025.0, g: float = 9.81):
    """Rankine solution at one encounter frequency (head seas) and the number of free-surface panels;
    ``grid`` holds free_surface_grid keywords (its hull_subdivision included)."""
    import jaxses.hydro as H

    fs = H.free_surface_grid(mesh, float(omega_e), speed=speed, g=g, **grid)
    ds = H.solve(mesh, [float(omega_e)], speed=speed, free_surface=fs, wave_directions=("head",), rho=rho, g=g)
    return ds, int(fs.n_panels)


def _diag_change(a, b):
    """Largest relative change of the diagonal A, B and of |X| between two one-frequency Datasets."""
    out = {}
    for var, key in (("added_mass", "A"), ("radiation_damping", "B")):
        for i, d in enumerate(("33", "55")):
            va, vb = float(a[var].values[0, i, i]), float(b[var].values[0, i, i])
            out[key + d] = abs(vb / va - 1.0)
    for i, d in enumerate(("3", "5")):
        xa, xb = abs(complex(a.excitation_force.values[0, 0, i])), abs(complex(b.excitation_force.values[0, 0, i]))
        out["X" + d] = abs(xb / xa - 1.0)
    return out


def generate(nx: int = 40, nz: int = 3, grid: dict = GRID, omega=OMEGA, out: Path = OUT,
             checks=CHECKS, verbose: bool = True):
    """Solve every frequency (one at a time: memory stays at one panel system), save to `out`.

    Each of `checks` (omega_e, grid changes) is also solved with the changed grid; the relative changes
    of A33, A55, B33, B55, |X3|, |X5| are stored in the attribute ``grid_check`` (JSON).
    """
    import xarray as xr

    import jaxses
    from jaxses import hydro_data

    mesh = hydroses_hulls(nx, nz)
    t0 = time.time()
    parts, n_fs = [], []
    sub_at = {}
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # a near-singular system must stop the generation
        for w in np.asarray(omega, float):
            t1 = time.time()
            sub_at[float(w)] = hull_subdivision(mesh, w, grid)
            ds, n = solve_one(mesh, w, {**grid, "hull_subdivision": sub_at[float(w)]})
            parts.append(ds[list(_VARS)])
            n_fs.append(n)
            if verbose:
                print(f"omega_e = {w:5.2f} rad/s: hull_subdivision {sub_at[float(w)]}, {n:6d} free-surface panels, "
                      f"{time.time() - t1:6.1f} s", flush=True)
        subs = [sub_at[float(w)] for w in np.asarray(omega, float)]
        done = []
        for w, change in checks:
            table_sub = sub_at.get(float(w)) or hull_subdivision(mesh, w, grid)
            sub = change.get("base_subdivision", table_sub)
            base = {**grid, "hull_subdivision": sub}
            a = parts[int(np.argmin(np.abs(np.asarray(omega) - w)))]
            if abs(float(a.omega[0]) - w) > 1e-9 or sub != table_sub:
                a, _ = solve_one(mesh, w, base)
            changed = {k: v for k, v in change.items() if k != "base_subdivision"}
            b, _ = solve_one(mesh, w, {**base, **changed, "hull_subdivision": sub + change.get("hull_subdivision", 0)})
            done.append({"omega_e": w, "hull_subdivision": sub, "change": change,
                         "relative_change": {k: round(v, 5) for k, v in _diag_change(a, b).items()}})
            if verbose:
                print(f"grid check omega_e = {w}, {change}: {done[-1]['relative_change']}", flush=True)
    elapsed = time.time() - t0
    ds = xr.concat(parts, dim="omega")
    ds.attrs.update(parts[0].attrs)
    ds.attrs.update(
        title="HYDROSES side hulls: forward-speed hull coefficients (jaxses Rankine panel method)",
        source=f"jaxses {jaxses.__version__} jaxses.hydro.solve, U = {SPEED} m/s, deep water, head seas",
        geometry=GEOMETRY,
        mesh=(f"{int(mesh.n_panels)} hull panels ({nx} cosine-spaced stations x {nz} over the draft x 2 sides "
              "x 2 hulls); free surface per frequency: jaxses.hydro.free_surface_grid(speed = U, "
              f"{', '.join(f'{k} = {v:g}' for k, v in grid.items())}, hull_subdivision per frequency: "
              f"free_surface_subdivision), {min(n_fs)}..{max(n_fs)} panels on the y >= 0 half"),
        panel_count=int(mesh.n_panels),
        free_surface_panels=np.asarray(n_fs, np.int64),
        free_surface_subdivision=np.asarray(subs, np.int64),
        panels_per_trailing_wave=np.round(np.asarray([trailing_wavelength(w) * s / largest_station_gap(mesh)
                                                      for w, s in zip(np.asarray(omega, float), subs)]), 2),
        grid_check=json.dumps(done),
        rotation_center="(0, 0, 0): pitch about the origin on the calm water",
        wave_directions="head seas only (tau = U omega_e / g > 1/4: no following-sea wave has these frequencies)",
        froude_krylov="direct integral of the incident-wave pressure",
        generated_by="python -m jaxses.vessels.generate_hydroses_rankine",
        date=datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        solve_time_s=round(elapsed, 1),
    )
    hydro_data.save_hydro_dataset(ds, out)
    return ds, elapsed


def refresh_froude_krylov(path: Path = OUT, nx: int = 40, nz: int = 3) -> None:
    """Recompute the Froude-Krylov force of an existing table by the direct incident-pressure integral
    (`jaxses.hydro._solve.froude_krylov`, what `solve` returns since the FK fix) and set X = FK + the stored
    diffraction force; the diffraction and radiation results do not depend on how FK is integrated, so
    the file then equals a regenerated one. Used once on the first table (its FK had been integrated with
    Tuck's theorem, which does not hold for the incident wave)."""
    from jaxses import hydro_data
    from jaxses.hydro._solve import froude_krylov

    ds = hydro_data.load_hydro_dataset(path)
    mesh = hydroses_hulls(nx, nz)
    U, rho, g = ds.attrs["forward_speed"], ds.attrs["rho"], ds.attrs["g"]
    fk = np.stack([np.asarray(froude_krylov(mesh, float(w), U, rho=rho, g=g)) for w in ds.omega.values])
    ds["Froude_Krylov_force"] = (("omega", "wave_direction", "influenced_dof"), fk.astype(np.complex128))
    ds["excitation_force"] = ds["Froude_Krylov_force"] + ds["diffraction_force"]
    ds.attrs["froude_krylov"] = ("direct integral of the incident-wave pressure (refresh_froude_krylov, "
                                 + datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds") + ")")
    hydro_data.save_hydro_dataset(ds, path)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--nx", type=int, default=40, help="cosine-spaced stations per hull (default 40)")
    p.add_argument("--nz", type=int, default=3, help="panels over the draft per side (default 3)")
    p.add_argument("--ppw", type=float, default=GRID["panels_per_wavelength"],
                   help="free-surface panels per wavelength (default 6)")
    p.add_argument("--omega", type=float, nargs="+", help="encounter frequencies [rad/s] (default: the shipped grid)")
    p.add_argument("--no-checks", action="store_true", help="skip the grid checks")
    p.add_argument("--out", type=Path, default=OUT)
    p.add_argument("--refresh-froude-krylov", action="store_true",
                   help="only recompute the Froude-Krylov force of the existing --out file (see refresh_froude_krylov)")
    a = p.parse_args(argv)
    import jax

    jax.config.update("jax_enable_x64", True)
    if a.refresh_froude_krylov:
        refresh_froude_krylov(a.out, a.nx, a.nz)
        print(f"refreshed the Froude-Krylov force of {a.out}")
        return
    omega = OMEGA if a.omega is None else np.asarray(a.omega, float)
    grid = {**GRID, "panels_per_wavelength": a.ppw}
    ds, elapsed = generate(a.nx, a.nz, grid, omega, a.out, checks=() if a.no_checks else CHECKS)
    print(f"wrote {a.out}: {ds.sizes['omega']} frequencies {omega[0]}..{omega[-1]} rad/s, "
          f"{ds.attrs['panel_count']} hull panels, {elapsed:.0f} s")


if __name__ == "__main__":
    main()
