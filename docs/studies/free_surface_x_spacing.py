"""Study: the free surface's x spacing along the HYDROSES hulls, and what the shipped tables' grid checks miss.

On a strip (H-) grid the free-surface panels beside a hull take their x nodes from the hull's waterline
stations (`jaxses.hydro.free_surface_grid`); `panels_per_wavelength` sets the spacing only across, and
ahead of and behind the hulls. The shipped tables (`jaxses/vessels/generate_hydroses_rankine.py`,
`generate_hydroses_cushion.py`) use the 40-station hull mesh at every encounter frequency, so along the
hulls (and in the cushion between them) the trailing wave lambda_x = 2 pi / k_2 of the forward-speed
problem (k_2 = g (1 + 2 tau + sqrt(1 + 4 tau)) / (2 U^2), tau = U omega_e / g) gets the stations' spacing
(cosine-spaced: 6.0 m amidships, 0.24 m at the ends) whatever omega_e. The tables' stored checks refine
`panels_per_wavelength`, which does not change that spacing; the cushion table's check from 40 to 60 hull
stations does, and fails at 3 rad/s (tests/hydro/test_hydroses_cushion_table.py).

This script separates the two: at each encounter frequency it solves the hull problem (A33, A55, B33,
B55, |X3|, |X5|) and the hull-cushion problem (|C|, |V3|, |V5|, |F3c|, |F5c|, |V_D|) on the shipped
40-station hull with the free surface's station intervals split into `hull_subdivision` = 1, 2, 3, 4
parts, and, for comparison, on a 120-station hull with no split (about the free-surface spacing of 3
parts of the 40-station one: if the two agree, the hull's geometry is resolved and the free surface's
spacing is what converges). It prints each coefficient's relative change from the previous line.

Run:  python docs/studies/free_surface_x_spacing.py [--omega 1 3] [--subdivisions 1 2 3 4] [--no-stations]
(about 7 minutes on two cores for the defaults, 10 GB; the grids grow with omega_e: `--omega 4.4
--subdivisions 1 2 3 --no-stations` took 4 minutes; at 6.2 rad/s the unsplit grid has 11 960 panels).
The figures are in docs/design.md 3.5.
"""

from __future__ import annotations

import argparse
import json
import math
import time
import warnings

import numpy as np

from jaxses.vessels.generate_hydroses_cushion import _magnitudes, cushion_box, solve_one as solve_cushion
from jaxses.vessels.generate_hydroses_rankine import GRID, SPEED, hydroses_hulls, solve_one as solve_hulls


def trailing_wavelength(omega_e: float, speed: float = SPEED, g: float = 9.81) -> float:
    """lambda_x = 2 pi / k_2 [m], the shorter wave trailing the hulls at encounter frequency omega_e."""
    tau = speed * omega_e / g
    return 2 * math.pi * 2 * speed**2 / (g * (1 + 2 * tau + math.sqrt(1 + 4 * tau)))


def hull_magnitudes(ds) -> dict:
    out = {}
    for var, key in (("added_mass", "A"), ("radiation_damping", "B")):
        for i, d in enumerate(("33", "55")):
            out[key + d] = float(ds[var].values[0, i, i])
    for i, d in enumerate(("3", "5")):
        out["X" + d] = abs(complex(ds.excitation_force.values[0, 0, i]))
    return out


def one(omega_e: float, nx: int, sub: int, box) -> dict:
    grid = {**GRID, "hull_subdivision": sub}
    t0 = time.time()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        hull, n_h = solve_hulls(hydroses_hulls(nx, 3), omega_e, grid)
        cush, n_c = solve_cushion(omega_e, box, nx, grid)
    cond = [str(w.message).split("(")[1].split(")")[0] for w in caught if "near-singular" in str(w.message)]
    x = np.unique(np.round(np.asarray(hydroses_hulls(nx, 3).vertices)[:, :, 0], 9))
    dx = float(np.max(np.diff(x))) / sub          # the largest free-surface x spacing along the hulls
    return {"omega_e": omega_e, "nx": nx, "sub": sub, "dx_m": round(dx, 3),
            "panels_per_lambda_x": round(trailing_wavelength(omega_e) / dx, 1),
            "fs_panels": [n_h, n_c], "s": round(time.time() - t0, 1), "near_singular": cond,
            **hull_magnitudes(hull), **_magnitudes(cush)}


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--omega", type=float, nargs="+", default=[1.0, 3.0], help="encounter frequencies [rad/s]")
    p.add_argument("--subdivisions", type=int, nargs="+", default=[1, 2, 3, 4])
    p.add_argument("--no-stations", action="store_true", help="skip the 120-station hull")
    a = p.parse_args(argv)
    box = cushion_box()
    for w in a.omega:
        rows = [one(w, 40, s, box) for s in a.subdivisions] + ([] if a.no_stations else [one(w, 120, 1, box)])
        keys = [k for k in rows[0] if k[0] in "ABXCVF"]
        for i, r in enumerate(rows):
            if r["nx"] == 40:     # against the previous split
                ref, label = (rows[i - 1], "change_from_previous") if i else (None, "")
            else:                 # the 120-station hull against the 40-station one at the same free surface
                ref = next((q for q in rows if q["nx"] == 40 and q["sub"] * 40 == r["nx"]), None)
                label = "change_from_40_stations_same_spacing"
            change = {} if ref is None else {label: {k: round(abs(r[k] / ref[k] - 1.0), 4) for k in keys}}
            print(json.dumps({**{k: (round(v, 6) if isinstance(v, float) else v) for k, v in r.items()}, **change}),
                  flush=True)
        print(flush=True)


if __name__ == "__main__":
    main()
