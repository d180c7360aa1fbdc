"""Cost of taking the waterline and the free-surface grid from a hull mesh (docs/design.md 3.5.1)
against one frequency's panel solve, in the same run.

    python benchmarks/bench_mesh_waterline.py [--nx 20] [--nz 25] [--omega 4.0] [--speed 0.0]
        [--panels-per-wavelength 6] [--repeat 3]

The hull is a Wigley catamaran (L = 2 m, B = 0.2 m, T = 0.125 m, hull centres 1 m apart) given as a
bare panel array (`Mesh.from_panels`, no waterplane description): 4 nx nz panels (2000 by default).
Timed, each as the best of ``--repeat``: (a) the waterline (`waterline_loops` and
`waterplane_from_waterline`), (b) the whole grid build (`free_surface_grid` from the mesh, which
includes (a)), (c) one frequency's `solve` with that grid given (head and following seas, the cushion
patch between the hulls), cold (first call, with the JIT compile) and warm. Prints the ratio
(b) / (c warm) (the target: at most 10 %) and appends one JSON record to benchmarks/results.jsonl
(benchmarks/_record.py: date, machine, load, args and the figures below).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _record import append_record, best_time, load_average  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--nx", type=int, default=20)
    ap.add_argument("--nz", type=int, default=25)
    ap.add_argument("--omega", type=float, default=4.0)
    ap.add_argument("--speed", type=float, default=0.0)
    ap.add_argument("--panels-per-wavelength", type=float, default=6.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    import jaxses.hydro as H

    load_start = load_average()
    cat = H.catamaran(1.0, "wigley", length=2.0, beam=0.2, draft=0.125, nx=args.nx, nz=args.nz)
    hull = H.Mesh.from_panels(np.asarray(cat.vertices))
    v = np.asarray(hull.vertices)
    kw = dict(panels_per_wavelength=args.panels_per_wavelength, n_wavelengths=1.5, beach_wavelengths=1.0,
              speed=args.speed, cushion="between")
    t_wl, _ = best_time(lambda: H.waterplane_from_waterline(H.waterline_loops(v), polar=args.speed == 0),
                        args.repeat)
    t_grid, fs = best_time(lambda: H.free_surface_grid(hull, args.omega, **kw), args.repeat)

    def one_solve():
        return H.solve(hull, [args.omega], speed=args.speed, free_surface=fs)

    t0 = time.perf_counter()
    one_solve()
    t_cold = time.perf_counter() - t0
    t_warm, _ = best_time(one_solve, max(1, args.repeat - 1))
    ratio = t_grid / t_warm
    fig = {"hull_panels": int(hull.n_panels), "hull_panels_half": int(hull.half().n_panels),
           "free_surface_panels": int(fs.n_panels), "t_waterline_s": round(t_wl, 4),
           "t_grid_s": round(t_grid, 4), "t_solve_cold_s": round(t_cold, 3), "t_solve_warm_s": round(t_warm, 3),
           "ratio_grid_to_solve": round(ratio, 4)}
    rec = append_record("mesh_waterline", args, fig, load_start)
    print(f"hull {rec['hull_panels']} panels ({rec['hull_panels_half']} solved, y > 0), free surface"
          f" {rec['free_surface_panels']} panels", flush=True)
    print(f"waterline {t_wl * 1e3:.1f} ms; grid build (waterline included) {t_grid:.3f} s; one frequency's"
          f" solve {t_cold:.2f} s cold, {t_warm:.2f} s warm", flush=True)
    print(f"grid build / warm solve: {100 * ratio:.2f} % (target <= 10 %); load {load_start} -> "
          f"{rec['load_end']}", flush=True)
    return rec


if __name__ == "__main__":
    main()
