"""Benchmark of the calibration fit on the shipped (synthetic) DUTSES captive data set.

    python benchmarks/bench_calibration.py [--data calibration/data/dutses_captive.csv] [--optimizers lm lbfgs]
                                           [--params realistic|determined|sidecar|NAME ...] [--skip-reverse]

Parameters (--params): "realistic" (default) fits the parameter set a naval architect would calibrate, as far
as the model depends on it -- for DUTSES: the leakage coefficients under the bow and stern seals and of the
bag-to-cushion feed holes, both fan slopes, the bow finger length, the stern bag's aft membrane length and
the web position: 8 parameters. The fan lag and the hull damping scale are not in this data set's model
(DUTSES has static fans, `fan_*.dynamic = false`, and no hull hydrodynamics, `hydro = "none"`): their
sensitivity is exactly zero, so fitting them would only make the problem singular. For HYDROSES (hull
tables) the realistic set adds `hulls.damping_scale` (9). The parameters listed in the sidecar's
start_parameters start there; the others start at the vessel file's (design) values -- in these twin data
sets that is their true value, so say so when quoting the figures. --offset-start moves those others to the
offsets of REALISTIC_START (a few per cent). "sidecar" fits only the sidecar's fit_parameters. "determined"
starts from the realistic set and keeps the parameters the data determine (`determined`): from the residual
Jacobian at the start, the parameter with the largest Gauss-Newton relative standard error (with the others
still kept) is dropped, held at its start value, until every kept one has a relative standard error
<= --max-relative-error (default 10 %) and the condition number of the column-equilibrated Jacobian is
<= --max-condition (default 1e3); the benchmark then fits the kept ones (a second compile).

Measures, with the model named in the data file's metadata:
  * compile time and warm time of ONE loss+gradient evaluation over the whole data set, in forward mode
    (`calibration.problem.evaluate`: residuals and their Jacobian by jax.jacfwd, gradient J^T r) and in
    reverse mode (`loss_and_grad`, jax.value_and_grad), both vmapped over the rows' conditions; and of the
    forward model alone (residuals), for the ratio gradient / forward ("forwards per evaluation"); and the
    split of both into the per-group `prepare` (equilibrium, and for the linear model its state matrix) and
    the rest. Best of 3 x --repeat rounds in which every function runs once (interleaved, so that all see
    the same load);
  * for each gradient optimiser: compile time, iterations, wall time to converge (warm, best and median of
    --repeat rounds; every round runs each fit once and then the baseline, so the ratios compare runs made
    under the same load; the median of the rounds' ratios is printed beside best/best), fitted values; for
    LM three runs: "lm" with the package's default tolerances (gtol 1e-6, ftol 1e-12, xtol 1e-10), "lm-tol8"
    with SciPy least_squares' defaults ftol = xtol = gtol = 1e-8 (same meaning: calibration.fit module
    docstring) and "lm-tau3", that with the larger start damping lm_tau 1e-3, for comparison;
  * the baseline: the same weighted least-squares problem solved by scipy.optimize.least_squares (its default
    method trf and default tolerances, from the same start) with a finite-difference ('2-point') Jacobian of
    the SAME jit-compiled residual function: iterations, residual evaluations, wall time (best and median of
    --repeat), and the ratio baseline time / gradient-fit time.
Compile time is reported separately and excluded from the fit times on BOTH sides (both methods reuse
compiled code: LM the residual-and-Jacobian function `evaluate`, SciPy the residual function).
Targets: the gradient fit converges in <= 100 iterations and >= 5x faster than the baseline.
Each run appends one JSON record to benchmarks/results.jsonl (benchmarks/_record.py); benchmarks/README.md
has the latest figures and their history. tests/test_calibration_bench.py checks `determined`, the prepare
split and the record.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from _record import append_record, load_average  # noqa: E402

# realistic parameter sets per vessel (see module docstring) and start offsets for the parameters that the
# sidecar does not give a start value: factor (x -> factor * x) or ("+", dx) (x -> x + dx)
REALISTIC = {
    "DUTSES": ["leakage.bow_coefficient", "leakage.stern_coefficient", "leakage.bag_orifice_coefficient",
               "fan_cushion.slope", "fan_bag.slope", "bow_seal.length", "stern_seal.length_aft",
               "stern_seal.x_web"],
    "HYDROSES": ["leakage.bow_coefficient", "leakage.stern_coefficient", "leakage.bag_orifice_coefficient",
                 "fan_cushion.slope", "fan_bag.slope", "bow_seal.length", "stern_seal.length_aft",
                 "stern_seal.x_web", "hulls.damping_scale"],
}
REALISTIC_START = {"leakage.bow_coefficient": 0.9, "leakage.stern_coefficient": 1.1,
                   "leakage.bag_orifice_coefficient": 0.9, "fan_cushion.slope": 1.1, "fan_bag.slope": 0.9,
                   "bow_seal.length": 1.02, "stern_seal.length_aft": 0.99, "stern_seal.x_web": ("+", 0.005),
                   "hulls.damping_scale": 1.2}


def realistic_start(vessel, params, sidecar_start, offset=False):
    """Start values: the sidecar's where it gives them, else the vessel file's (offset: with REALISTIC_START
    applied)."""
    from calibration.parameters import get_parameter

    out = {}
    for n in params:
        if n in sidecar_start:
            out[n] = float(sidecar_start[n])
            continue
        x, f = float(get_parameter(vessel, n)), REALISTIC_START.get(n, 1.0) if offset else 1.0
        out[n] = x + f[1] if isinstance(f, tuple) else f * x
    return out


def determined(pr, max_condition, max_relative_error):
    """The parameters of pr the data determine (module docstring, "determined"); prints the analysis. One
    evaluation of the residual Jacobian at the start; the covariance of each kept subset is
    `calibration.uncertainty.physical_covariance` of its columns."""
    import jax.numpy as jnp
    import numpy as np

    from calibration.parameters import physical_jacobian_diag
    from calibration.problem import evaluate
    from calibration.uncertainty import physical_covariance

    t = time.perf_counter()
    z0 = np.asarray(pr.z0)
    jx = np.asarray(evaluate(jnp.asarray(z0), pr)[0]) / physical_jacobian_diag(pr.specs, z0)[None, :]
    x = np.array(list(pr.physical(z0).values()))
    print(f"Gauss-Newton analysis at the start of all {len(pr.names)} parameters (compile + run "
          f"{time.perf_counter() - t:.1f} s): condition number {physical_covariance(jx)[1]:.3g}")
    keep = list(range(len(pr.names)))
    for k in list(keep):
        if not np.linalg.norm(jx[:, k]) > 0:
            print(f"    drop {pr.names[k]} (zero sensitivity: the data do not depend on it)")
            keep.remove(k)
    while keep:
        cov, cond = physical_covariance(jx[:, keep])[:2]
        with np.errstate(divide="ignore", invalid="ignore"):
            rel = np.sqrt(np.diag(cov)) / np.abs(x[keep])
        rel = np.where(np.isfinite(rel), rel, np.inf)
        print(f"  {len(keep)} parameters: condition {cond:.3g}; relative standard errors "
              + ", ".join(f"{pr.names[k]} {r:.2%}" for k, r in zip(keep, rel)))
        if cond <= max_condition and rel.max() <= max_relative_error:
            break
        drop = keep[int(np.argmax(rel))]
        print(f"    drop {pr.names[drop]} (held at its start value)")
        keep.remove(drop)
    names = [pr.names[k] for k in keep]
    print(f"determined by the data (condition <= {max_condition:g}, relative se <= {max_relative_error:.0%}): "
          f"{', '.join(names)}\n")
    return names


def prepare_functions(pr):
    """The per-group linearisation point (`prepare`: the calm-water equilibrium, and for the linear model its
    state matrix) alone, as functions of (z, problem) to time: forward and with the p tangents."""
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    from calibration.problem import group_vessel

    def prepared(z, problem):
        v = problem.vessel_at(z)
        out = [problem.prepare(group_vessel(v, g)) for g in problem.groups]
        leaves = jax.tree_util.tree_leaves(eqx.filter(out, eqx.is_inexact_array))
        return jnp.concatenate([jnp.ravel(x) for x in leaves])

    return {"prepare": eqx_jit(prepared),
            "prepare_tangents": eqx_jit(lambda z, problem: jax.jacfwd(prepared)(z, problem))}


def print_split(best, compiles, n_params):
    """Where the time of one evaluation goes: `prepare` against the rest (the per-condition responses and the
    residuals) = the whole evaluation - prepare, forward and with the tangents (best times, as measured)."""
    t_p, t_pj = best["prepare"], best["prepare_tangents"]
    rest_f, rest_j = best["forward"] - t_p, best["evaluate"] - t_pj
    print(f"  of which prepare (per group: equilibrium [+ state matrix]): forward {t_p * 1e3:.2f} ms, with the "
          f"{n_params} tangents {t_pj * 1e3:.2f} ms ({t_pj / t_p:.2f}x; compiles {compiles['prepare']:.1f} s, "
          f"{compiles['prepare_tangents']:.1f} s); the rest (per-condition responses, residuals): forward "
          f"{rest_f * 1e3:.2f} ms, with tangents {rest_j * 1e3:.2f} ms"
          + (f" ({rest_j / rest_f:.2f}x)" if rest_f > 0 else " (the rest is within the timing noise)"))


def figures_of(best, compiles, results, walls, ls, n_scipy_evals):
    """The figures of a run for its results record: best single-call times [ms] and compile times [s] of the
    timed functions, forwards per evaluation, and per fit (label: calibration.FitResult, walls: label ->
    wall times [s] of the rounds, "scipy" included) iterations, evaluations, best and median wall time [s],
    loss, convergence and the baseline's time over the fit's (best/best and median of the rounds' ratios);
    ls: SciPy's least_squares result, n_scipy_evals its residual evaluations in the last round."""
    base = np.asarray(walls["scipy"])
    fits = {}
    for label, res in results.items():
        w = np.asarray(walls[label])
        fits[label] = {"iterations": int(res.iterations), "evaluations": int(res.iterations) + 1,
                       "best_s": round(float(w.min()), 4), "median_s": round(float(np.median(w)), 4),
                       "loss": float(res.loss), "converged": bool(res.converged),
                       "ratio_best": round(float(base.min() / w.min()), 3),
                       "ratio_median": round(float(np.median(base / w)), 3)}
    return {"best_ms": {k: round(v * 1e3, 3) for k, v in best.items()},
            "compile_s": {k: round(v, 1) for k, v in compiles.items()},
            "forwards_per_evaluation": round(best["evaluate"] / best["forward"], 3),
            "fits": fits,
            "scipy": {"iterations": int(ls.nfev), "residual_evaluations": int(n_scipy_evals),
                      "best_s": round(float(base.min()), 4), "median_s": round(float(np.median(base)), 4),
                      "loss": float(0.5 * np.sum(np.asarray(ls.fun) ** 2))}}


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
    ap.add_argument("--repeat", type=int, default=5,
                    help="rounds of warm fits, each fit once per round (best and median); 3x as many rounds "
                         "of single evaluations")
    ap.add_argument("--params", nargs="+", default=["realistic"],
                    help="'realistic' (default), 'determined' (the realistic ones the data determine), "
                         "'sidecar' (the data file's fit_parameters) or dotted names")
    ap.add_argument("--max-condition", type=float, default=1e3,
                    help="with --params determined: drop parameters until the equilibrated Gauss-Newton "
                         "condition number is <= this (default 1e3)")
    ap.add_argument("--max-relative-error", type=float, default=0.1,
                    help="with --params determined: and until every kept parameter's Gauss-Newton standard "
                         "error is <= this fraction of its value (default 0.1)")
    ap.add_argument("--offset-start", action="store_true",
                    help="start the parameters without a sidecar start value at REALISTIC_START offsets")
    ap.add_argument("--amplitudes", type=float, nargs="+",
                    help="keep the data rows at these wave amplitudes [m] only (default: every row); a part of "
                         "a nonlinear set, whose whole matrix makes the finite-difference baseline hours long")
    ap.add_argument("--package-defaults-only", action="store_true",
                    help="(lm) time the fit with the package's default tolerances only, not also lm-tol8 and "
                         "lm-tau3 (each costs minutes per fit on the nonlinear model)")
    ap.add_argument("--scipy-max-nfev", type=int, default=None,
                    help="cap on the baseline's residual evaluations (least_squares max_nfev; default SciPy's, "
                         "100 per parameter for trf); a capped baseline reports status 0 and its time is a lower "
                         "bound")
    ap.add_argument("--scipy-diff-step", type=float, default=None,
                    help="the baseline's relative finite-difference step (least_squares diff_step; default "
                         "SciPy's, about 1.5e-8, which a loss noisy to 1e-6 relative, the nonlinear model's, turns "
                         "into a Jacobian of noise)")
    ap.add_argument("--skip-reverse", action="store_true",
                    help="skip the reverse-mode loss+gradient timing (its compile takes long on the nonlinear model)")
    a = ap.parse_args(argv)
    load_start = load_average()

    import jax
    import jax.numpy as jnp
    import scipy.optimize

    from calibration import FitOptions, fit, load_data, load_vessel, make_problem
    from calibration.models import get_model
    from calibration.parameters import get_parameter
    from calibration.problem import evaluate, frequency_range, loss_and_grad

    vessel = load_vessel(a.vessel)
    data = load_data(a.data, vessel_name=vessel.name, omega_range=frequency_range(vessel))
    md = data.metadata
    if a.amplitudes:
        keep = data.rows_at("amplitude", a.amplitudes)
        if not keep.any():
            raise SystemExit(f"--amplitudes {a.amplitudes}: no row of {a.data} is at these amplitudes")
        data = data.select(keep)
    if a.params in (["realistic"], ["determined"]):
        params = REALISTIC[vessel.name]
    elif a.params == ["sidecar"]:
        params = md.get("fit_parameters")
    else:
        params = a.params
    start = realistic_start(vessel, params, md.get("start_parameters", {}), offset=a.offset_start)
    model_name = md.get("model", "nonlinear")
    model, prepare = get_model(model_name)
    settings = None
    if model_name == "nonlinear":
        from jaxses import Settings

        settings = Settings(**md.get("settings", {}))
    pr = make_problem(data, vessel, params, settings=settings, model=model, prepare=prepare,
                      initial=start)
    if a.params == ["determined"]:
        params = determined(pr, a.max_condition, a.max_relative_error)
        start = {n: start[n] for n in params}
        pr = make_problem(data, pr.vessel, params, settings=settings, model=model, prepare=prepare,
                          initial=start)
    n_cond = sum(int(g.omega.shape[0]) for g in pr.groups)
    print(f"data: {a.data}: {len(data)} rows, {n_cond} model conditions, {pr.n_residuals} residual "
          f"components; model {model_name}; {len(params)} parameters: {', '.join(params)}")
    print("start values: " + ", ".join(f"{n} {v:.6g}" for n, v in start.items()))
    print(f"jax {jax.__version__}, devices {jax.devices()}, cpu count {os.cpu_count()}, "
          f"load average {os.getloadavg()[0]:.1f}")
    z0 = jnp.asarray(pr.z0)

    def compile_time(fn):
        t = time.perf_counter()
        jax.block_until_ready(fn(z0, pr))
        return time.perf_counter() - t

    def best_interleaved(fns, rounds):
        """Best wall time of each function of (z, problem) over `rounds` rounds in which every one runs once,
        at slightly moved z (these machines are noisy: interleaving exposes all of them to the same load)."""
        walls = {k: [] for k in fns}
        for i in range(rounds):
            zi = z0 + 1e-4 * (i + 1)
            for k, fn in fns.items():
                t = time.perf_counter()
                jax.block_until_ready(fn(zi, pr))
                walls[k].append(time.perf_counter() - t)
        return {k: min(v) for k, v in walls.items()}

    from calibration.problem import residuals

    fres = eqx_jit(residuals)
    fns = {"evaluate": evaluate, "forward": fres}
    if not a.skip_reverse:
        fns["reverse"] = loss_and_grad
    if pr.prepare is not None:
        fns.update(prepare_functions(pr))
    compiles = {k: compile_time(fn) for k, fn in fns.items()}
    best = best_interleaved(fns, 3 * a.repeat)
    t_ev, t_fw = best["evaluate"], best["forward"]
    print(f"\none evaluation, warm (best of {3 * a.repeat} interleaved rounds; compile times in brackets):")
    print(f"  loss + gradient, forward mode (evaluate: residuals, Jacobian, J^T r): {t_ev * 1e3:.2f} ms "
          f"({compiles['evaluate']:.1f} s)")
    print(f"  forward model only (residuals): {t_fw * 1e3:.2f} ms ({compiles['forward']:.1f} s); "
          f"forward-mode gradient / forward = {t_ev / t_fw:.2f}")
    if "reverse" in best:
        print(f"  loss + gradient, reverse mode (jax.value_and_grad): {best['reverse'] * 1e3:.2f} ms "
              f"({compiles['reverse']:.1f} s); reverse gradient / forward = {best['reverse'] / t_fw:.2f}")
    if pr.prepare is not None:
        print_split(best, compiles, len(pr.names))

    # tolerances: the package defaults, and (LM) SciPy least_squares' defaults ftol = xtol = gtol = 1e-8 with
    # the same meaning (FitOptions: gtol on max|J^T r|, xtol on the relative step, ftol on the Gauss-Newton
    # predicted decrease), so that both methods stop on equal terms
    runs = []
    for opt in a.optimizers:
        runs.append((opt, opt, {}))
        if opt == "lm" and not a.package_defaults_only:
            runs.append((opt, "lm-tol8", dict(ftol=1e-8, xtol=1e-8, gtol=1e-8)))
            # the larger start damping tau 1e-3, for comparison (benchmarks/README.md)
            runs.append((opt, "lm-tau3", dict(ftol=1e-8, xtol=1e-8, gtol=1e-8, lm_tau=1e-3)))
    for opt in dict.fromkeys(o for o, _, _ in runs):
        t = time.perf_counter()
        fit(pr, FitOptions(optimizer=opt, max_iter=1))  # compile the step
        print(f"\n{opt}: compile (first iteration) {time.perf_counter() - t:.1f} s")

    # baseline: SciPy least_squares with a finite-difference Jacobian of the same compiled residuals
    n_eval = [0]

    def fun(z):
        n_eval[0] += 1
        return np.asarray(fres(jnp.asarray(z), pr))

    # every round runs each fit once, then the baseline (interleaved, as above)
    results, walls = {}, {label: [] for _, label, _ in runs}
    walls["scipy"] = []
    for _ in range(a.repeat):
        for opt, label, kw in runs:
            res = fit(pr, FitOptions(optimizer=opt, max_iter=a.max_iter, **kw))
            results[label] = res
            walls[label].append(res.wall_time)
        n_eval[0] = 0
        t = time.perf_counter()
        ls = scipy.optimize.least_squares(fun, np.asarray(z0), jac="2-point", method="trf", x_scale=1.0,
                                           max_nfev=a.scipy_max_nfev, diff_step=a.scipy_diff_step)
        walls["scipy"].append(time.perf_counter() - t)
    for _opt, label, kw in runs:
        res, w = results[label], walls[label]
        print(f"\n{label} ({', '.join(f'{k} {v:g}' for k, v in kw.items()) or 'package defaults'}): "
              f"{res.iterations} iterations ({res.iterations + 1} evaluations of residuals and Jacobian), "
              f"{min(w):.3f} s (warm, best of {a.repeat}; median {np.median(w):.3f} s), loss {res.loss:.9g}, "
              f"converged {res.converged} ({res.best.reason})")
        for n, v in res.values.items():
            tv = md.get("true_parameters", {}).get(n)
            print(f"  {n:<30} {v:.7g}" + (f"   true {tv:.7g}" if tv is not None else ""))
    t_ls, t_ls_med = min(walls["scipy"]), float(np.median(walls["scipy"]))
    vals = pr.physical(ls.x)
    print(f"\nbaseline scipy least_squares (trf, 2-point FD Jacobian, default tolerances): {ls.nfev} iterations "
          f"(Jacobians {ls.njev}), {n_eval[0]} residual evaluations, {t_ls:.3f} s (best of {a.repeat}; median "
          f"{t_ls_med:.3f} s), loss {0.5 * np.sum(ls.fun ** 2):.6g}, status {ls.status} ({ls.message})")
    truth = md.get("true_parameters", {})
    for n, v in vals.items():
        print(f"  {n:<34} {v:.7g}" + "".join(f"   {opt} {res.values[n]:.7g}" for opt, res in results.items()))
    print(f"\nsummary ({len(params)} parameters, {pr.n_residuals} residual components, {n_cond} conditions; "
          f"one loss+gradient (forward-mode Jacobian) {t_ev * 1e3:.2f} ms, one forward {t_fw * 1e3:.2f} ms; "
          f"wall time to converge, warm; per evaluation = fit time / evaluations):")
    for label, res in results.items():
        dz = np.max(np.abs(np.asarray(res.z) - np.asarray(ls.x)))
        tb = min(walls[label])
        per_round = np.asarray(walls["scipy"]) / np.asarray(walls[label])
        print(f"  {label:<8} {res.iterations:4d} iterations {tb:8.3f} s ({tb / (res.iterations + 1) * 1e3:.1f} ms per "
              f"evaluation)   converged {res.converged}   baseline/this = {t_ls / tb:6.2f}x (best/best; median of "
              f"the rounds' ratios {np.median(per_round):.2f}x)   (max |z - z_scipy| = {dz:.1e}, "
              f"loss {res.loss:.9g} vs {0.5 * np.sum(ls.fun ** 2):.9g})")
    print(f"  scipy    {ls.nfev:4d} iterations {t_ls:8.3f} s ({t_ls / n_eval[0] * 1e3:.1f} ms per forward; "
          f"{n_eval[0]} forward evaluations)")
    print(f"load average at the end {os.getloadavg()[0]:.1f}")
    if truth:
        print("true values (the data set's sidecar; parameters it does not list are at the vessel file's value): "
              + ", ".join(f"{n} {truth.get(n, float(get_parameter(vessel, n))):.6g}" for n in params))
    figures = {"model": model_name, "params": list(params), "rows": len(data), "conditions": n_cond,
               "residuals": int(pr.n_residuals), **figures_of(best, compiles, results, walls, ls, n_eval[0])}
    append_record("calibration", a, figures, load_start)
    return 0


if __name__ == "__main__":
    sys.exit(main())
