"""Benchmark of the calibration fit on the shipped (synthetic) DUTSES captive data set.

    python benchmarks/bench_calibration.py [--data calibration/data/dutses_captive.csv] [--optimizers lm lbfgs]
                                           [--params realistic|sidecar|NAME ...] [--skip-reverse]

Parameters (--params): "realistic" (default) fits the parameter set a naval architect would calibrate
(issue 4) as far as the model depends on it -- for DUTSES: the leakage coefficients under the bow and stern
seals and of the bag-to-cushion feed holes, both fan slopes, the bow finger length, the stern bag's aft
membrane length and the web position: 8 parameters. The fan lag and the hull damping scale are in the
issue's list but not in this data set's model (DUTSES has static fans, `fan_*.dynamic = false`, and no hull
hydrodynamics, `hydro = "none"`): their sensitivity is exactly zero, so fitting them would only make the
problem singular. For HYDROSES (hull tables) the realistic set adds `hulls.damping_scale` (9). The
parameters listed in the sidecar's start_parameters start there; the others start at the vessel file's
(design) values, where a naval architect would start them -- in these twin data sets that is their true
value, so say so when quoting the figures. --offset-start moves those others to the offsets of
REALISTIC_START (a few per cent; 1 % of the aft membrane is 3 mm against a 0.7 mm bag clearance): measured
2026-12-14 on DUTSES captive, neither LM (100 iterations, loss 694) nor SciPy (800 evaluations of the
Jacobian budget, loss 758) converged from there -- the 8-parameter problem is multimodal that far out.
"sidecar" fits only the sidecar's fit_parameters (3 for DUTSES captive). "determined" starts from the
realistic set and keeps the parameters the data determine: from the residual Jacobian at the start (one
compile of the 8-parameter problem), the parameter with the largest Gauss-Newton relative standard error
(with the others still kept) is dropped, held at its start value, until every kept one has a relative
standard error <= --max-relative-error (default 10 %) and the condition number of the column-equilibrated
Jacobian is <= --max-condition (default 1e3); the benchmark then fits the kept ones (a second compile).

Prints, on this machine (uses the model named in the data file's metadata):
  * compile time and warm time of ONE loss+gradient evaluation over the whole data set, in forward mode
    (`calibration.problem.evaluate`: residuals and their Jacobian by jax.jacfwd, gradient J^T r) and in
    reverse mode (`loss_and_grad`, jax.value_and_grad), both vmapped over the rows' conditions; and of the
    forward model alone (residuals), for the ratios gradient/forward; and the split of both into the
    per-group `prepare` (equilibrium, and for the linear model its state matrix) and the rest. Best of
    3 x --repeat rounds in which every function runs once (interleaved, so that all see the same load);
  * for each gradient optimiser: compile time, iterations, wall time to converge (warm, best and median of
    --repeat 5 rounds; every round runs each fit once and then the baseline, so the ratios compare runs
    made under the same load; the median of the rounds' ratios is printed beside best/best), fitted
    values; for LM three runs: "lm" with the package's default tolerances
    (gtol 1e-6, ftol 1e-12, xtol 1e-10), "lm-tol8" with SciPy least_squares' defaults ftol = xtol = gtol =
    1e-8 (same meaning: calibration.fit module docstring) and "lm-tau3", that with the start damping used
    before 2026-12-17 (lm_tau 1e-3), for the record;
  * the baseline: the same weighted least-squares problem solved by scipy.optimize.least_squares (its default
    method trf and default tolerances, from the same start) with a finite-difference ('2-point') Jacobian of
    the SAME jit-compiled residual function: iterations, residual evaluations, wall time (best and median of
    --repeat), and the ratio baseline time / gradient-fit time.
Compile time is reported separately and excluded from the fit times on BOTH sides (both methods reuse
compiled code: LM the residual-and-Jacobian function `evaluate`, SciPy the residual function); the compile
times are printed, and they are not small (below).
Targets (issue 4): the gradient fit converges in <= 100 iterations and >= 5x faster than the baseline.

Measured 2026-12-17, `--params determined --skip-reverse` on dutses_captive (pinned to one core with `taskset
-c 1`, the other core busy with another session's runs; load average 2.6 at the start, 2.3 at the end). The
determined set is as before: bow coefficient, bow_seal.length, stern_seal.length_aft, stern_seal.x_web
(relative se 3.35, 0.25, 2.76, 0.44 %, condition 205; dropped in order fan_bag.slope, stern coefficient,
fan_cushion.slope, bag orifice). Compile: 8-parameter analysis 346 s, 4-parameter residuals+Jacobian 338 s,
residuals alone 102 s, the LM update 4 s. Warm: one residuals+Jacobian evaluation (forward mode, 4 tangents)
22.6 ms = 1.73 forwards (13.1 ms). Wall time to converge, warm, best of 3:

    lm        (package tolerances)            7 evaluations (6 iterations)   0.158 s   2.18x
    lm-tol8   (SciPy's tolerances)            5 evaluations (4 iterations)   0.113 s   3.06x
    lm-tau3   (SciPy's tolerances, tau 1e-3) 14 evaluations (13 iterations)  0.309 s   1.12x
    scipy trf (2-point FD Jacobian)           6 iterations, 30 residual evaluations, 0.345 s

All converged to the same optimum: loss 32.0215402 (lm, scipy), 32.0215403 (lm-tol8), 32.0215404 (lm-tau3);
max |z - z_scipy| 1.1e-6 (lm), 1.3e-5 (lm-tol8), 1.9e-5 (lm-tau3) in the unconstrained coordinates, where the
smallest Gauss-Newton standard error is 2.5e-3 (bow_seal.length, log transform): within 0.01 se. The LM before
2026-12-17 (start damping 1e-3, /3 on success, *4 on failure, decrement test only after a rejection) took 19
evaluations, 0.372 s, 0.88x on the same machine (separate run, load ~1-2.5). The iteration target is met. The
5x target is NOT met, and cannot be on this problem with these costs: Gauss-Newton needs 4 steps from this
start (trf too: its losses 260.4, 89.5, 33.1, 32.022, then two confirming evaluations; LM's 260.4, 88.2,
32.94, 32.0216, 32.02154), so LM evaluates residuals and Jacobian at least 5 times, 5 x 22.6 ms = 113 ms = 8.6
forwards, against trf's 30 forwards (6 x (p + 1), 345 ms): 3.5x at most from the counts, 3.06x measured (0.113
s / 5 = 22.6 ms per iteration: the Python overhead is below 1 ms). 5x would need 3 evaluations, or a Jacobian
at <= 1.05 forwards. Per-iteration Python dispatch is not the limit, so the whole LM loop as one jit-compiled
lax.while_loop would save at most ~5 % and cost another ~340 s compile of the model graph (the persistent
cache does not store it: host callbacks). Counting compile time, a single fit is far slower with the exact
Jacobian: 338 + 4 + 0.11 s against 102 + 0.35 s for SciPy. The gain per iteration grows with the number of
parameters ((p + 1)/1.73), but the data determine 4. The held stern coefficient and fan_cushion.slope stay at
their start values, 1/0.8 and 1/1.2 of the truth, so the fitted bow coefficient (0.8135, true 0.7625) absorbs
that mismatch; both methods solve the same problem, so this does not affect the timing.
Rerun the same day with the final code (default xtol 1e-10; load 2.6 at the start, 3.0 at the end): the same
iteration counts, losses and optima; one evaluation 24.6 ms = 1.82 forwards (13.5 ms); lm 0.155 s (2.37x),
lm-tol8 0.111 s (3.30x), lm-tau3 0.320 s (1.14x), SciPy 0.366 s; compile 323 s (Jacobian), 113 s (residuals).

Measured 2026-12-18 after the linear model's state matrix moved to the per-group prepare (computed once, not
once per frequency) and the per-frequency evaluation of models linear in the amplitude (6 conditions instead
of 12), same command, both cores free (load average 1.8 at the start, 1.7 at the end), interleaved timing.
The machine was slow and noisy during this run: the residuals' best was 17.47 ms, against 10.54 ms in a
separate process 50 minutes earlier (one core, the other busy), and 30 back-to-back residual calls (as SciPy
makes them) took min 20-22 ms, median 29-34 ms each in a separate check just after. Best
single evaluations: residuals 17.47 ms; residuals + Jacobian 26.12 ms = 1.49 forwards (was 1.73-1.82); of
which prepare 14.80 ms forward, 21.53 ms with the 4 tangents (1.46x), the rest 2.67 ms and 4.59 ms. Compile:
evaluate 388 s, residuals 117 s. Same optima and iteration counts as before (loss 32.0215402/403/404):

    lm        (package tolerances)            7 evaluations   0.317 s (45.3 ms each)   3.48x (median of rounds 3.63x)
    lm-tol8   (SciPy's tolerances)            5 evaluations   0.202 s (40.5 ms each)   5.45x (median of rounds 5.22x)
    lm-tau3   (SciPy's tolerances, tau 1e-3) 14 evaluations   0.626 s (44.7 ms each)   1.76x (1.76x)
    scipy trf (2-point FD Jacobian)           30 residual evaluations, 1.104 s (36.8 ms each)

So the 5x target is met in this run's wall times, but not with margin, and not in the compute alone. From the best
single-call times the counts give 30 x 17.47 / (5 x 26.12) = 4.0x (3.5x at most before this change). Inside the
fits every call cost 14-19 ms more than its best (SciPy 36.8 against 17.5 ms, LM 40.5 against 26.1 ms). Such
a per-call latency costs SciPy's 30 calls more than LM's 5. On 2026-12-17 the per-call cost inside the fits
was within 1 ms of the best, and the ratio was 3.06-3.30x. A quiet machine is expected to give 3-4x. A
robust 5x needs an evaluation at <= 1.2 forwards. The prepare's tangents are what cost: the state matrix is
a Jacobian of a right-hand side that itself differentiates the seal solve, so its tangents are third
derivatives through the bag's implicit solve.
A second run an hour later (same command, both cores free, load 1.8): residuals 14.25 ms, residuals + Jacobian
27.32 ms (1.92 forwards; the best times scatter by as much as the difference); lm-tol8 0.230 s, SciPy 0.986 s:
4.29x (median of rounds 4.45x); lm 3.59x (3.32x); lm-tau3 1.84x (1.86x). So, over the two runs: 4.3-5.5x in
wall time, 3.1-4.0x from the best single-call times: the 5x target is not robustly met.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))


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
    ap.add_argument("--skip-reverse", action="store_true",
                    help="skip the reverse-mode loss+gradient timing (its compile takes long on the nonlinear model)")
    a = ap.parse_args(argv)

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
        if opt == "lm":
            runs.append((opt, "lm-tol8", dict(ftol=1e-8, xtol=1e-8, gtol=1e-8)))
            # the start damping used before 2026-12-17 (tau 1e-3), for the record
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
        ls = scipy.optimize.least_squares(fun, np.asarray(z0), jac="2-point", method="trf", x_scale=1.0)
        walls["scipy"].append(time.perf_counter() - t)
    for opt, label, kw in runs:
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
