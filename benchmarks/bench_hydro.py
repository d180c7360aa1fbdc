"""Benchmark of the Rankine panel method (issue 3): assembly and solve time per frequency
at about 1000/2000/4000 panels vs the NumPy/LAPACK dense LU floor of the same N, and the
hemisphere heave accuracy-vs-time of jaxses and Capytaine against Hulme (K = 1).

    python benchmarks/bench_hydro.py [--sizes 1000 2000 4000] [--skip-capytaine]

Times are wall-clock seconds on this machine, after JIT compilation (compile time shown
separately). Not a test.
"""

from __future__ import annotations

import argparse
import time

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import jaxses.hydro as H  # noqa: E402
from jaxses.hydro._rankine import lu_solve_implicit  # noqa: E402
from jaxses.hydro._solve import influence  # noqa: E402

HULME_K1 = (0.4284, 0.2484)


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


def bench_sizes(sizes, desingularise=0.0):
    print(f"influence matrices: hull panels with lid images, free-surface sources "
          f"{'raised %g sqrt(A)' % desingularise if desingularise > 0 else 'as panels on z = 0'}")
    print(f"{'N':>6} {'assembly[s]':>12} {'solve[s]':>10} {'LAPACK LU[s]':>13} {'solve/LU':>9} {'asm/solve':>10} {'compile[s]':>11}")
    for n in sizes:
        half, fs = _problem(n)
        asm = jax.jit(lambda h, f: influence(h, f, desingularise=desingularise))
        t0 = time.perf_counter()
        jax.block_until_ready(asm(half.vertices, fs.vertices))
        tc = time.perf_counter() - t0
        t0 = time.perf_counter()
        S, Dn, _ = jax.block_until_ready(asm(half.vertices, fs.vertices))
        ta = time.perf_counter() - t0
        A = (Dn + 1j * 1e-3 * S).astype(complex)
        B = jnp.ones((A.shape[0], 4), complex)
        sol = jax.jit(lambda A, B: lu_solve_implicit(A, B)[0])
        jax.block_until_ready(sol(A, B))
        t0 = time.perf_counter()
        jax.block_until_ready(sol(A, B))
        ts = time.perf_counter() - t0
        An, Bn = np.asarray(A), np.asarray(B)
        t0 = time.perf_counter()
        np.linalg.solve(An, Bn)
        tl = time.perf_counter() - t0
        N = A.shape[0]
        print(f"{N:>6} {ta:>12.3f} {ts:>10.3f} {tl:>13.3f} {ts / tl:>9.2f} {ta / ts:>10.2f} {tc:>11.2f}")


def bench_hemisphere(skip_capytaine):
    K = 1.0
    w = np.sqrt(K * 9.81)
    print("\nhemisphere heave, K = 1 (Hulme A = 0.4284, B = 0.2484); time per frequency incl. grid build")
    for npol, naz in [(8, 24), (12, 32), (24, 32)]:
        m = H.hemisphere(1.0, npol, naz)
        H.solve(m, [w], dofs=("heave",), wave_directions=("head",))   # compile
        t0 = time.perf_counter()
        ds = H.solve(m, [w], dofs=("heave",), wave_directions=("head",))
        t = time.perf_counter() - t0
        a = float(ds.added_mass[0, 0, 0]) / (1025 * 2 / 3 * np.pi)
        b = float(ds.radiation_damping[0, 0, 0]) / (1025 * w * 2 / 3 * np.pi)
        print(f"  jaxses     {npol:>3}x{naz:<3} {t:7.2f} s  errA {100 * (a / HULME_K1[0] - 1):+6.2f}%  errB {100 * (b / HULME_K1[1] - 1):+6.2f}%")
    if skip_capytaine:
        return
    import logging

    import capytaine as cpt
    logging.getLogger("capytaine").setLevel(logging.ERROR)
    for npol, naz in [(8, 24), (12, 32), (24, 48), (32, 64)]:
        m = H.hemisphere(1.0, npol, naz)
        v = np.asarray(m.vertices).reshape(-1, 3)
        body = cpt.FloatingBody(mesh=cpt.Mesh(vertices=v, faces=np.arange(len(v)).reshape(-1, 4)),
                                dofs=cpt.rigid_body_dofs(rotation_center=(0, 0, 0)))
        s = cpt.BEMSolver()
        t0 = time.perf_counter()
        r = s.solve(cpt.RadiationProblem(body=body, radiating_dof="Heave", omega=w, rho=1025.0, g=9.81))
        t = time.perf_counter() - t0
        a = r.added_masses["Heave"] / (1025 * 2 / 3 * np.pi)
        b = r.radiation_dampings["Heave"] / (1025 * w * 2 / 3 * np.pi)
        print(f"  capytaine  {npol:>3}x{naz:<3} {t:7.2f} s  errA {100 * (a / HULME_K1[0] - 1):+6.2f}%  errB {100 * (b / HULME_K1[1] - 1):+6.2f}%")


if __name__ == "__main__":
    p = argparse.ArgumentParser()
    p.add_argument("--sizes", type=int, nargs="+", default=[1000, 2000, 4000])
    p.add_argument("--skip-capytaine", action="store_true")
    p.add_argument("--desingularise", type=float, default=0.0)
    a = p.parse_args()
    bench_sizes(a.sizes, a.desingularise)
    bench_hemisphere(a.skip_capytaine)
