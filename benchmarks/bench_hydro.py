"""Benchmark of the Rankine panel method (jaxses.hydro), all in one run:

1. assembly and solve time per frequency at about 1000/2000/4000 unknowns (hemisphere and
   its polar free-surface grid, the default panels on the surface, hull lid images) vs the
   NumPy/LAPACK dense LU of the same N (the floor); the assembly both with the near-pair
   lists that `solve` uses (exact panel integrals within `FAR_RATIO` panel diameters, the
   2x2 Gauss rule as point sources beyond; the list build is shown separately) and, for
   comparison, with near=None (exact and Gauss for every pair, then selected);
2. time to reach 1 % against Hulme (1982) for the floating hemisphere in heave, U = 0, deep
   water, K = omega^2 R / g = 1: a refinement sequence for jaxses and for Capytaine, the
   first mesh where both A33 and B33 are within 1 %, and the wall time of one frequency there
   (jaxses after JIT compilation, compile time shown separately; Capytaine on the full mesh
   and with its xOz reflection symmetry, the symmetry jaxses uses).

    nice -n 5 python benchmarks/bench_hydro.py [--sizes 1000 2000 4000] [--K 1.0]
        [--skip-capytaine] [--skip-dense]

Times are wall-clock seconds on this machine (best of ``--repeat`` runs). Not a test: the panel
method's accuracy is checked by tests/hydro (Hulme's hemisphere among them).
Targets: assembly (with the near list) <= solve; solve within 1.5x LAPACK's LU; 1 % against Hulme
no slower than Capytaine. Each run appends one JSON record to benchmarks/results.jsonl
(benchmarks/_record.py); benchmarks/README.md has the latest figures and their history.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import time

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import jaxses.hydro as H  # noqa: E402
from jaxses.hydro._rankine import FAR_RATIO, lu_solve_implicit  # noqa: E402
from jaxses.hydro._solve import influence, influence_near  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _record import append_record, best_time, load_average  # noqa: E402

RHO, G = 1025.0, 9.81
HULME = {0.5: (0.5861, 0.3391), 1.0: (0.4284, 0.2484), 2.0: (0.3884, 0.1031)}
JAXSES_MESHES = [(8, 24), (12, 32), (16, 32), (24, 32), (32, 48)]
CAPY_MESHES = [(8, 24), (12, 32), (16, 32), (24, 32), (24, 48), (32, 48), (32, 64), (48, 64), (48, 96), (64, 128)]


def _load():
    return "load average " + " ".join(f"{x:.2f}" for x in os.getloadavg())


def _problem(n_target):
    """Hemisphere + polar free surface with about n_target unknowns (half domain)."""
    for naz in (32, 64, 96):
        m = H.hemisphere(1.0, 8, naz)
        half = m.half()
        for ppw in np.linspace(4, 40, 150):
            fs = H.free_surface_grid(m, np.sqrt(9.81), panels_per_wavelength=ppw, n_wavelengths=3.0)
            if half.n_panels + fs.n_panels >= n_target:
                return half, fs
    return half, fs


def bench_sizes(sizes, repeat=2, dense=True):
    print(f"1. influence matrices (hull panels with lid images, free-surface panels on z = 0) and the"
          f" complex LU solve (4 right-hand sides); near pairs within {FAR_RATIO:g} panel diameters")
    print(f"{'N':>6} {'near list':>9} {'assembly':>9} {'asm(None)':>10} {'solve':>7} {'LAPACK LU':>10}"
          f" {'solve/LU':>9} {'asm/solve':>10} {'None/solve':>11} {'compile':>8} {'near pairs':>11}  [s]")
    asm = jax.jit(lambda h, f, n: influence(h, f, near=n))
    asm0 = jax.jit(lambda h, f: influence(h, f))
    sol = jax.jit(lambda A, B: lu_solve_implicit(A, B)[0])
    rows = []
    for n in sizes:
        half, fs = _problem(n)
        tn, near = best_time(lambda: influence_near(half.vertices, fs.vertices), repeat)
        npairs = sum(int(x[2].sum()) for x in near)
        nimg = half.n_panels * 4 + fs.n_panels * 2          # source images per collocation point
        t0 = time.perf_counter()
        jax.block_until_ready(asm(half.vertices, fs.vertices, near))
        tc = time.perf_counter() - t0
        ta, (S, Dn, _) = best_time(lambda: jax.block_until_ready(asm(half.vertices, fs.vertices, near)), repeat)
        ta0 = float("nan")
        if dense:
            jax.block_until_ready(asm0(half.vertices, fs.vertices))
            ta0, _ = best_time(lambda: jax.block_until_ready(asm0(half.vertices, fs.vertices)), 1)
        A = (Dn + 1j * 1e-3 * S).astype(complex)
        B = jnp.ones((A.shape[0], 4), complex)
        jax.block_until_ready(sol(A, B))
        ts, _ = best_time(lambda: jax.block_until_ready(sol(A, B)), repeat)
        An, Bn = np.asarray(A), np.asarray(B)
        tl, _ = best_time(lambda: np.linalg.solve(An, Bn), repeat)
        N = A.shape[0]
        tot = tn + ta
        print(f"{N:>6} {tn:>9.3f} {ta:>9.3f} {ta0:>10.3f} {ts:>7.3f} {tl:>10.3f} {ts / tl:>9.2f}"
              f" {tot / ts:>10.2f} {ta0 / ts:>11.2f} {tc:>8.2f} {npairs / (N * nimg):>10.1%}", flush=True)
        rows.append({"N": int(N), "near_list_s": round(tn, 4), "assembly_s": round(ta, 4),
                     "assembly_none_s": None if np.isnan(ta0) else round(ta0, 4), "solve_s": round(ts, 4),
                     "lapack_s": round(tl, 4), "compile_s": round(tc, 2),
                     "near_pairs": round(npairs / (N * nimg), 4)})
    print("   asm/solve: (near list + assembly) / solve; None/solve: the near=None assembly / solve;"
          " near pairs: exact pairs / all pair-images")
    return rows


def _hulme_err(a_b, K):
    ra, rb = HULME[K]
    return a_b[0] / ra - 1, a_b[1] / rb - 1


def _jaxses_once(m, w):
    ds = H.solve(m, [w], dofs=("heave",), wave_directions=("head",))
    return (float(ds.added_mass[0, 0, 0]) / (RHO * 2 / 3 * np.pi),
            float(ds.radiation_damping[0, 0, 0]) / (RHO * w * 2 / 3 * np.pi))


def _capy_body(m, sym):
    import capytaine as cpt
    src = m.half() if sym else m
    v = np.asarray(src.vertices).reshape(-1, 3)
    mesh = cpt.Mesh(vertices=v, faces=np.arange(len(v)).reshape(-1, 4))
    if sym:
        mesh = cpt.ReflectionSymmetricMesh(half=mesh, plane="xOz")
    return cpt.FloatingBody(mesh=mesh, dofs=cpt.rigid_body_dofs(rotation_center=(0, 0, 0)))


def _capy_once(m, w, sym):
    import capytaine as cpt
    body = _capy_body(m, sym)
    s = cpt.BEMSolver()                  # fresh solver: no cached influence matrices
    t0 = time.perf_counter()
    r = s.solve(cpt.RadiationProblem(body=body, radiating_dof="Heave", omega=w, rho=RHO, g=G))
    t = time.perf_counter() - t0
    return t, (r.added_masses["Heave"] / (RHO * 2 / 3 * np.pi),
               r.radiation_dampings["Heave"] / (RHO * w * 2 / 3 * np.pi))


def bench_hulme(K, skip_capytaine, repeat=2, tol=0.01):
    w = np.sqrt(K * G)
    ra, rb = HULME[K]
    print(f"\n2. hemisphere heave, U = 0, deep water, K = {K:g} (Hulme A = {ra}, B = {rb}): time of one"
          f" frequency until both errors are within {100 * tol:g} %")
    print("   jaxses: H.solve(hemisphere(1, n_polar, n_azimuth), [omega], dofs=heave, one heading), default"
          " free surface (10 panels per wavelength, 3 wavelengths); incl. grid and near-list build")
    first = {}
    for npol, naz in JAXSES_MESHES:
        m = H.hemisphere(1.0, npol, naz)
        t0 = time.perf_counter()
        _jaxses_once(m, w)
        t1 = time.perf_counter() - t0
        t, ab = best_time(lambda: _jaxses_once(m, w), repeat)
        ea, eb = _hulme_err(ab, K)
        ok = abs(ea) < tol and abs(eb) < tol
        N = m.half().n_panels + H.free_surface_grid(m, w).n_panels
        print(f"   jaxses          {npol:>3}x{naz:<3} N = {N:>5}  {t:8.2f} s (compile {t1 - t:6.2f} s)"
              f"  errA {100 * ea:+7.3f} %  errB {100 * eb:+7.3f} %{'  <- first within' if ok and 'jaxses' not in first else ''}",
              flush=True)
        if ok and "jaxses" not in first:
            first["jaxses"] = (npol, naz, t)
            break
    if not skip_capytaine:
        import capytaine as cpt
        logging.getLogger("capytaine").setLevel(logging.ERROR)
        print(f"   Capytaine {cpt.__version__}: BEMSolver() defaults (Delhommeau Green function), radiation"
              " problem only, fresh solver per mesh; the same hemisphere panels")
        for sym in (False, True):
            name = "capytaine xOz" if sym else "capytaine full"
            for npol, naz in CAPY_MESHES:
                m = H.hemisphere(1.0, npol, naz)
                _capy_once(H.hemisphere(1.0, 4, 8), w, sym)       # warm-up (tabulation, imports)
                ts = [_capy_once(m, w, sym) for _ in range(repeat)]
                t, ab = min(x[0] for x in ts), ts[-1][1]
                ea, eb = _hulme_err(ab, K)
                ok = abs(ea) < tol and abs(eb) < tol
                print(f"   {name:<15} {npol:>3}x{naz:<3} N = {m.n_panels:>5}  {t:8.2f} s"
                      f"                   errA {100 * ea:+7.3f} %  errB {100 * eb:+7.3f} %"
                      f"{'  <- first within' if ok else ''}", flush=True)
                if ok:
                    first[name] = (npol, naz, t)
                    break
    print("   first mesh within %g %%: " % (100 * tol)
          + "; ".join(f"{k} {v[0]}x{v[1]} {v[2]:.2f} s" for k, v in first.items()))
    return first


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 4000])
    p.add_argument("--K", type=float, nargs="+", default=[1.0], help=f"K values among {sorted(HULME)}")
    p.add_argument("--repeat", type=int, default=2)
    p.add_argument("--skip-capytaine", action="store_true")
    p.add_argument("--skip-dense", action="store_true", help="skip the near=None assembly (the comparison)")
    a = p.parse_args(argv)
    load_start = load_average()
    print(f"start: {_load()}; jax {jax.__version__}, {jax.devices()[0].platform}")
    fig = {"sizes": [], "hulme": {}}
    if a.sizes and a.sizes[0] > 0:
        fig["sizes"] = bench_sizes(a.sizes, a.repeat, dense=not a.skip_dense)
    for K in a.K:
        first = bench_hulme(K, a.skip_capytaine, a.repeat)
        fig["hulme"][f"K={K:g}"] = {k: {"mesh": f"{v[0]}x{v[1]}", "s": round(v[2], 3)} for k, v in first.items()}
    print(f"end: {_load()}")
    append_record("hydro", a, fig, load_start)


if __name__ == "__main__":
    main()
