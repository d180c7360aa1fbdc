"""Benchmark of the calibration fit on the shipped (synthetic) DUTSES captive data set.

    python benchmarks/bench_calibration.py [--data calibration/data/dutses_captive.csv] [--optimizers lbfgs lm]

Prints, on this machine:
  * the compile time and the warm time of ONE loss+gradient evaluation over the whole data set (reverse mode,
    jax.value_and_grad through jaxses.response, vmapped over the rows' conditions), and the warm time of one
    loss evaluation (the forward model) for the ratio gradient/forward;
  * for each gradient optimiser: iterations, loss evaluations, wall time to converge, and the fitted values;
  * the baseline: the same weighted least-squares problem solved by scipy.optimize.least_squares (trust-region
    reflective) with a finite-difference ('2-point') Jacobian of the SAME jit-compiled residual function,
    its number of residual evaluations and wall time, and the ratio baseline time / gradient-fit time.
Compile time is reported separately and excluded from the fit times (both methods reuse compiled code).
Targets (issue 4): the gradient fit converges in <= 100 iterations and >= 5x faster than the baseline.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=os.path.join(os.path.dirname(HERE), "calibration", "data",
                                                   "dutses_captive.csv"))
    ap.add_argument("--vessel", default="DUTSES")
    ap.add_argument("--optimizers", nargs="+", default=["lbfgs", "lm"])
    ap.add_argument("--max-iter", type=int, default=100)
    a = ap.parse_args(argv)

    import jax
    import jax.numpy as jnp
    import scipy.optimize

    import jaxses
    from calibration import FitOptions, fit, load_data, make_problem
    from calibration.problem import frequency_range, loss, loss_and_grad, residuals

    vessel = jaxses.load_vessel(a.vessel)
    data = load_data(a.data, vessel_name=vessel.name, omega_range=frequency_range(vessel))
    md = data.metadata
    params = md.get("fit_parameters")
    settings = jaxses.Settings(**md.get("settings", {}))
    pr = make_problem(data, vessel, params, settings=settings)
    n_cond = sum(int(g.omega.shape[0]) for g in pr.groups)
    print(f"data: {a.data}: {len(data)} rows, {n_cond} simulated conditions, {pr.n_residuals} residual "
          f"components; parameters: {', '.join(params)}; settings {md.get('settings')}")
    print(f"jax {jax.__version__}, devices {jax.devices()}, cpu count {os.cpu_count()}")
    z0 = jnp.asarray(pr.z0)

    t = time.perf_counter()
    jax.block_until_ready(loss_and_grad(z0, pr))
    t_compile = time.perf_counter() - t
    warm = []
    for _ in range(3):
        t = time.perf_counter()
        jax.block_until_ready(loss_and_grad(z0 + 1e-3, pr))
        warm.append(time.perf_counter() - t)
    t_grad = min(warm)
    floss = jax.jit(lambda z, p: loss(z, p))
    fres = jax.jit(lambda z, p: residuals(z, p))
    jax.block_until_ready(floss(z0, pr))
    jax.block_until_ready(fres(z0, pr))
    fw = []
    for _ in range(3):
        t = time.perf_counter()
        jax.block_until_ready(fres(z0 + 1e-3, pr))
        fw.append(time.perf_counter() - t)
    t_fwd = min(fw)
    print(f"\nloss+gradient: compile {t_compile:.2f} s, warm {t_grad * 1e3:.1f} ms; forward (residuals) warm "
          f"{t_fwd * 1e3:.1f} ms; gradient/forward = {t_grad / t_fwd:.2f}")

    results = {}
    for opt in a.optimizers:
        options = FitOptions(optimizer=opt, max_iter=a.max_iter)
        fit(pr, FitOptions(optimizer=opt, max_iter=1))  # compile the step
        res = fit(pr, options)
        results[opt] = res
        print(f"\n{opt}: {res.iterations} iterations, {res.wall_time:.2f} s (warm), loss {res.loss:.6g}, "
              f"converged {res.converged} ({res.best.reason})")
        for n, v in res.values.items():
            tv = md.get("true_parameters", {}).get(n)
            print(f"  {n:<30} {v:.7g}" + (f"   true {tv:.7g}" if tv is not None else ""))

    # baseline: SciPy least_squares with a finite-difference Jacobian of the same compiled residuals
    n_eval = [0]

    def fun(z):
        n_eval[0] += 1
        return np.asarray(fres(jnp.asarray(z), pr))

    t = time.perf_counter()
    ls = scipy.optimize.least_squares(fun, np.asarray(z0), jac="2-point", method="trf", x_scale=1.0)
    t_ls = time.perf_counter() - t
    vals = pr.physical(ls.x)
    print(f"\nbaseline scipy least_squares (trf, 2-point FD Jacobian): {ls.nfev} iterations (Jacobians "
          f"{ls.njev}), {n_eval[0]} residual evaluations, {t_ls:.2f} s, loss {0.5 * np.sum(ls.fun ** 2):.6g}")
    for n, v in vals.items():
        print(f"  {n:<30} {v:.7g}")
    print("\nsummary (wall time to converge, warm):")
    for opt, res in results.items():
        print(f"  {opt:<6} {res.iterations:4d} iterations {res.wall_time:8.2f} s   baseline/this = "
              f"{t_ls / res.wall_time:6.2f}x")
    print(f"  scipy  {ls.nfev:4d} iterations {t_ls:8.2f} s   ({n_eval[0]} forward evaluations)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
