"""Benchmark of the calibration fit on the shipped (synthetic) DUTSES captive data set.

    python benchmarks/bench_calibration.py [--data calibration/data/dutses_captive.csv] [--optimizers lm lbfgs]
                                           [--skip-reverse]

Prints, on this machine (uses the model named in the data file's metadata, the vessel's start values):
  * compile time and warm time of ONE loss+gradient evaluation over the whole data set, in forward mode
    (`calibration.problem.evaluate`: residuals and their Jacobian by jax.jacfwd, gradient J^T r) and in
    reverse mode (`loss_and_grad`, jax.value_and_grad), both vmapped over the rows' conditions; and of the
    forward model alone (residuals), for the ratios gradient/forward;
  * for each gradient optimiser: compile time, iterations, wall time to converge (warm), fitted values;
  * the baseline: the same weighted least-squares problem solved by scipy.optimize.least_squares (trust-region
    reflective) with a finite-difference ('2-point') Jacobian of the SAME jit-compiled residual function:
    iterations, residual evaluations, wall time, and the ratio baseline time / gradient-fit time.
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


def eqx_jit(f):
    import equinox as eqx

    return eqx.filter_jit(f)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=os.path.join(os.path.dirname(HERE), "calibration", "data",
                                                   "dutses_captive.csv"))
    ap.add_argument("--vessel", default="DUTSES")
    ap.add_argument("--optimizers", nargs="+", default=["lm"],
                    help="gradient optimisers to time (lbfgs and adam compile the reverse-mode gradient)")
    ap.add_argument("--max-iter", type=int, default=100)
    ap.add_argument("--skip-reverse", action="store_true",
                    help="skip the reverse-mode loss+gradient timing (its compile takes long on the nonlinear model)")
    a = ap.parse_args(argv)

    import jax
    import jax.numpy as jnp
    import scipy.optimize

    from calibration import FitOptions, fit, load_data, load_vessel, make_problem
    from calibration.models import get_model
    from calibration.problem import evaluate, frequency_range, loss_and_grad

    vessel = load_vessel(a.vessel)
    data = load_data(a.data, vessel_name=vessel.name, omega_range=frequency_range(vessel))
    md = data.metadata
    params = md.get("fit_parameters")
    model_name = md.get("model", "nonlinear")
    model, prepare = get_model(model_name)
    settings = None
    if model_name == "nonlinear":
        from calibration import _sim

        settings = _sim.settings(**md.get("settings", {}))
    pr = make_problem(data, vessel, params, settings=settings, model=model, prepare=prepare,
                      initial=md.get("start_parameters"))
    n_cond = sum(int(g.omega.shape[0]) for g in pr.groups)
    print(f"data: {a.data}: {len(data)} rows, {n_cond} model conditions, {pr.n_residuals} residual "
          f"components; model {model_name}; parameters: {', '.join(params)}")
    print(f"jax {jax.__version__}, devices {jax.devices()}, cpu count {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    z0 = jnp.asarray(pr.z0)

    def timed(fn, *args, repeat=3):
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        first = time.perf_counter() - t
        warm = []
        for i in range(repeat):
            t = time.perf_counter()
            jax.block_until_ready(fn(*(x + 1e-4 * (i + 1) if x is z0 else x for x in args)))
            warm.append(time.perf_counter() - t)
        return first, min(warm)

    c_ev, t_ev = timed(evaluate, z0, pr)
    print(f"\nloss + gradient, forward mode (evaluate: residuals, Jacobian, J^T r): compile {c_ev:.1f} s, "
          f"warm {t_ev * 1e3:.1f} ms")
    from calibration.problem import residuals

    fres = eqx_jit(residuals)
    c_fw, t_fw = timed(fres, z0, pr)
    print(f"forward model only (residuals): compile {c_fw:.1f} s, warm {t_fw * 1e3:.1f} ms; "
          f"forward-mode gradient / forward = {t_ev / t_fw:.2f}")
    if not a.skip_reverse:
        c_lg, t_lg = timed(loss_and_grad, z0, pr)
        print(f"loss + gradient, reverse mode (jax.value_and_grad): compile {c_lg:.1f} s, warm {t_lg * 1e3:.1f} "
              f"ms; reverse gradient / forward = {t_lg / t_fw:.2f}")

    results = {}
    for opt in a.optimizers:
        options = FitOptions(optimizer=opt, max_iter=a.max_iter)
        t = time.perf_counter()
        fit(pr, FitOptions(optimizer=opt, max_iter=1))  # compile the step
        print(f"\n{opt}: compile (first iteration) {time.perf_counter() - t:.1f} s")
        res = fit(pr, options)
        results[opt] = res
        print(f"{opt}: {res.iterations} iterations, {res.wall_time:.2f} s (warm), loss {res.loss:.6g}, "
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
