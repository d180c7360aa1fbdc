"""Generate jaxses/vessels/hydroses_cushion_rankine.nc: the hull-cushion coupling of HYDROSES from the
jaxses Rankine panel method (docs/design.md 3.5, `jaxses.hydro.solve` with a cushion patch).

The shipped hull table (`hydroses_hulls_rankine.nc`, `generate_hydroses_rankine.py`) holds the hulls'
radiation and diffraction on a free surface without the cushion's pressure mode. This table solves the same
side hulls, at the same speed (23.15 m/s, deep water, head seas) and encounter frequencies, on the same kind
of free-surface grid, with the cushion patch x_aft < x < x_fwd, |y| < B_c/2 between them (x_aft =
stern_seal.x_front, x_fwd = bow_seal.x_attach, B_c = cushion.beam of `hydroses.toml`: -70 m, 74 m, 26 m),
and keeps what the pressure patch on open water (`jaxses.cushion_water`) leaves out, per encounter frequency
omega_e [rad/s], e^{+i omega t}:

* cushion_volume (omega, cushion_mode = heave, pitch, cushion): the integral of the water's elevation over
  the cushion per unit heave [m^3/m], pitch [m^3/rad] and cushion pressure [m^3/Pa] (the hulls' radiated
  waves inside the cushion, and the cushion's own compliance with the hulls present: -C);
* cushion_volume_diffraction (omega, wave_direction): the same for the wave the hulls scatter [m^3/m];
* cushion_force (omega, influenced_dof): the hull heave force [N/Pa] and pitch moment [N m/Pa] per unit
  cushion pressure;
* cushion_seal_elevation (omega, seal_line = bow, stern, cushion_mode) and
  cushion_seal_elevation_diffraction: the beam-averaged elevation on the patch's fore and aft edges per
  unit mode [m/m, m/rad, m/Pa] and per unit wave amplitude [m/m].

Each frequency's grid is the hull table's (`generate_hydroses_rankine.hull_subdivision`: the hull station
intervals split into 1-4 parts for about 20 free-surface panels per trailing wavelength along the hulls,
within 12 000 panels) with the cushion patch's panels marked. The attribute ``grid_check`` (JSON) holds the
relative change of |C|, |V_3|, |V_5|, |F_3c|, |F_5c| and |V_D| at the frequencies of `CHECKS` when the hull
stations go from 40 to 60, when the free surface has 8 instead of 6 panels per wavelength and when the
station intervals get one part more (tests/hydro/test_hydroses_cushion_table.py: within 1 % at 1 and 3 rad/s
but for 8 panels per wavelength at 3 rad/s, |C| 5.1 %: the y spacing across the cushion). Against the
stations-only grids before (docs/studies/free_surface_x_spacing.py, docs/design.md 3.5) the terms moved by
up to 2.2 % below omega_e = 1.5 rad/s, |V_5| and |F_5c| by up to 14 % and |V_D| by 21 % at 1.5-3 rad/s,
more above. hydroses.toml names it as
cushion.hull_coupling: the simulator and the linear model carry its fitted states (jaxses.hull_cushion,
docs/design.md 3.2.3); docs/studies/hull_cushion_coupling.py measures what the coupling does to the linear
RAOs. About 25 minutes on two cores (20 of them the frequencies above 3.4 rad/s and the checks).

Run:  python -m jaxses.vessels.generate_hydroses_cushion  [--omega W ...] [--no-checks] [--out PATH]
"""

from __future__ import annotations

import argparse
import datetime
import json
import time
import warnings
from pathlib import Path

import numpy as np

from jaxses.vessels.generate_hydroses_rankine import GRID, OMEGA, SPEED, hull_subdivision, hydroses_hulls

OUT = Path(__file__).with_name("hydroses_cushion_rankine.nc")
# (omega_e, what is changed); "hull_subdivision": +1 is one more part, nx the hull stations (the free
# surface's x nodes along the hulls follow them)
CHECKS = ((1.0, dict(nx=60)), (3.0, dict(nx=60)), (1.0, dict(panels_per_wavelength=8.0)),
          (3.0, dict(panels_per_wavelength=8.0)), (1.0, dict(hull_subdivision=+1)), (3.0, dict(hull_subdivision=+1)))
_VARS = ("cushion_volume", "cushion_volume_diffraction", "cushion_force", "cushion_seal_elevation",
         "cushion_seal_elevation_diffraction")


def cushion_box(name: str = "HYDROSES") -> tuple[float, float, float]:
    """(x_aft, x_fwd, half_beam) [m] of the vessel file's cushion: stern_seal.x_front, bow_seal.x_attach,
    cushion.beam / 2."""
    from jaxses.vessel_io import read_vessel_dict

    d = read_vessel_dict(name)
    value = lambda sec, key: float(d[sec][key]["value"])  # noqa: E731
    return value("stern_seal", "x_front"), value("bow_seal", "x_attach"), 0.5 * value("cushion", "beam")


def solve_one(omega_e: float, box, nx: int = 40, grid: dict = GRID):
    """The cushion variables at one encounter frequency and the number of free-surface panels; ``grid``
    holds free_surface_grid keywords (its hull_subdivision included)."""
    import jaxses.hydro as H

    mesh = hydroses_hulls(nx, 3)
    fs = H.free_surface_grid(mesh, float(omega_e), speed=SPEED, cushion=box, **grid)
    ds = H.solve(mesh, [float(omega_e)], speed=SPEED, free_surface=fs, wave_directions=("head",))
    return ds[list(_VARS)], int(fs.n_panels)


def _magnitudes(ds) -> dict:
    v, f = ds.cushion_volume.values[0], ds.cushion_force.values[0]
    return {"C": abs(v[2]), "V3": abs(v[0]), "V5": abs(v[1]), "F3c": abs(f[0]), "F5c": abs(f[1]),
            "VD": abs(ds.cushion_volume_diffraction.values[0, 0])}


def generate(omega=OMEGA, out: Path = OUT, checks=CHECKS, verbose: bool = True):
    import xarray as xr

    import jaxses
    from jaxses.hydro import save

    box = cushion_box()
    mesh = hydroses_hulls(40, 3)
    t0 = time.time()
    parts, n_fs, subs = [], [], []
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # a near-singular system must stop the generation
        for w in np.asarray(omega, float):
            t1 = time.time()
            subs.append(hull_subdivision(mesh, w, GRID))   # the hull table's grids, with the cushion patch
            ds, n = solve_one(w, box, 40, {**GRID, "hull_subdivision": subs[-1]})
            parts.append(ds)
            n_fs.append(n)
            if verbose:
                print(f"omega_e = {w:5.2f} rad/s: hull_subdivision {subs[-1]}, {n:6d} free-surface panels, "
                      f"{time.time() - t1:6.1f} s", flush=True)
        done = []
        for w, change in checks:
            sub = hull_subdivision(mesh, w, GRID)
            base, _ = solve_one(w, box, 40, {**GRID, "hull_subdivision": sub})
            nx = change.get("nx", 40)
            other, _ = solve_one(w, box, nx, {**GRID, **{k: v for k, v in change.items() if k != "nx"},
                                              "hull_subdivision": sub + change.get("hull_subdivision", 0)})
            a, b = _magnitudes(base), _magnitudes(other)
            done.append({"omega_e": w, "hull_subdivision": sub, "change": change,
                         "relative_change": {k: round(abs(b[k] / a[k] - 1.0), 5) for k in a}})
            if verbose:
                print(f"grid check omega_e = {w}, {change}: {done[-1]['relative_change']}", flush=True)
    ds = xr.concat(parts, dim="omega")
    ds.attrs.update(parts[0].attrs)
    ds.attrs.update(
        title="HYDROSES: hull-cushion coupling (jaxses Rankine panel method)",
        source=f"jaxses {jaxses.__version__} jaxses.hydro.solve with the cushion patch, U = {SPEED} m/s, deep "
               "water, head seas",
        cushion_box=f"x_aft = {box[0]:g} m, x_fwd = {box[1]:g} m, half_beam = {box[2]:g} m (hydroses.toml)",
        hull_mesh="hydroses_hulls(40, 3): the shipped hull table's mesh",
        free_surface_panels=np.asarray(n_fs, np.int64),
        free_surface_subdivision=np.asarray(subs, np.int64),
        grid_check=json.dumps(done),
        generated_by="python -m jaxses.vessels.generate_hydroses_cushion",
        date=datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        solve_time_s=round(time.time() - t0, 1),
    )
    save(ds, str(out))
    return ds


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--omega", type=float, nargs="+", help="encounter frequencies [rad/s] (default: the hull table's)")
    p.add_argument("--no-checks", action="store_true", help="skip the grid checks")
    p.add_argument("--out", type=Path, default=OUT)
    a = p.parse_args(argv)
    import jax

    jax.config.update("jax_enable_x64", True)
    generate(OMEGA if a.omega is None else np.asarray(a.omega), a.out, () if a.no_checks else CHECKS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
