"""`jaxses calibrate`: fit vessel parameters to tank data from the command line.

    jaxses calibrate DATA --vessel VESSEL --params NAME[=LO:HI] ... [--optimizer lm|lbfgs|adam]
                     [--max-iter N] [--starts N [--screen-per-start M]] [--checkpoint PATH] [--resume]
                     [--out DIR]
                     [--profile NAME ... [--profile-points N] [--profile-level P]]

Writes into --out: <vessel>_fitted.toml (the vessel file with the fitted values), report.txt (parameter
table with standard errors and true values where the data file documents them, correlations, the
profile-likelihood intervals asked for with --profile, warnings), report.json (with "profiles"),
parameters.csv and fit_<experiment>_<quantity>.png (data vs fitted model). Exit status: 0 converged, 3
finished without meeting the stopping tolerances (results still written), 1 bad input, 130 interrupted (a
checkpoint is kept; rerun with --resume).
"""

from __future__ import annotations

import argparse
import csv
import inspect
import io
import json
import os
import sys
import time
import warnings

from .fit import FitOptions, NonFiniteLoss
from .uncertainty import profile_likelihood

__all__ = ["main", "build_parser", "CLI_FIT_OPTIONS", "CLI_PROFILE_POINTS"]

# The command line's defaults are the library's: an option named like a FitOptions field takes its default
# from CLI_FIT_OPTIONS (FitOptions() but for the overrides below), --profile-level from profile_likelihood's
# keyword. Where `jaxses calibrate` deliberately differs, it is here, and the option's help says why
# (tests/test_calibration_cli.py::test_defaults_come_from_fit_options checks both).
CLI_FIT_OPTIONS = FitOptions(checkpoint_every=5)
CLI_PROFILE_POINTS = 11
_PROFILE_DEFAULTS = {k: v.default for k, v in inspect.signature(profile_likelihood).parameters.items()
                     if v.default is not inspect.Parameter.empty}


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="jaxses calibrate",
        description="Fit SES model parameters (leakage coefficients, fan slopes, seal geometry, ...) to "
                    "towing-tank data by gradient-based weighted least squares (see calibration/tankdata.py "
                    "for the data format).")
    p.add_argument("data", metavar="DATA", help="tank-data file (.csv with optional .json sidecar, or .nc)")
    p.add_argument("--vessel", required=True,
                   help="shipped vessel name (DUTSES, HYDROSES), a vessel TOML path, or MODULE:FUNCTION returning "
                        "a vessel pytree (with --model)")
    p.add_argument("--model", default="auto",
                   help="the forward model: 'nonlinear' (jaxses.response, the time-domain simulation), 'linear' "
                        "(jaxses' linear frequency-domain model; first harmonics only), 'auto' (default: the "
                        "model named in the data file's metadata, else nonlinear) or MODULE:FUNCTION with the "
                        "signature of jaxses.response")
    p.add_argument("--params", nargs="+", required=True, metavar="NAME[=LO:HI]",
                   help="dotted parameter names to fit, e.g. leakage.bow_coefficient fan_cushion.slope; "
                        "optional bounds NAME=LO:HI, NAME=LO:, NAME=:HI or NAME=free (default: keep the sign "
                        "of the initial value, by a log transform)")
    p.add_argument("--initial", nargs="*", default=[], metavar="NAME=VALUE",
                   help="start values (default: the data file's start_parameters metadata if any, else the "
                        "vessel file's values)")
    p.add_argument("--optimizer", choices=("lm", "lbfgs", "adam"), default=CLI_FIT_OPTIONS.optimizer,
                   help="Levenberg-Marquardt on the residuals with the exact forward-mode Jacobian (default: "
                        "least squares with few parameters; its Jacobian is the same compiled function as the "
                        "uncertainty's), optax L-BFGS, or optax Adam (both reverse-mode gradients)")
    p.add_argument("--max-iter", type=int, default=CLI_FIT_OPTIONS.max_iter,
                   help="iterations per start (default %(default)s)")
    p.add_argument("--starts", type=int, default=CLI_FIT_OPTIONS.starts,
                   help="number of starts (default %(default)s; start 1 is the initial values, the others "
                        "the lowest-loss points of a screening, see --screen-per-start)")
    p.add_argument("--spread", type=float, default=CLI_FIT_OPTIONS.spread,
                   help="scale of the extra starts in transformed units: the screening box is the initial "
                        "values +- 3 SPREAD (with --screen-per-start 0: the std of random perturbations) "
                        "(default %(default)s)")
    p.add_argument("--screen-per-start", type=int, default=CLI_FIT_OPTIONS.screen_per_start,
                   help="candidate points whose loss is evaluated per extra start before fitting (a "
                        "quasi-random Halton screening of the box; the best become the extra starts); 0: "
                        "random perturbations of the initial values instead (default %(default)s)")
    p.add_argument("--seed", type=int, default=CLI_FIT_OPTIONS.seed,
                   help="seed of the start perturbations (default %(default)s)")
    p.add_argument("--learning-rate", type=float, default=CLI_FIT_OPTIONS.learning_rate,
                   help="Adam step size (default %(default)s)")
    p.add_argument("--gtol", type=float, default=CLI_FIT_OPTIONS.gtol,
                   help="stop when max |dL/dz| <= GTOL (default %(default)s)")
    p.add_argument("--ftol", type=float, default=CLI_FIT_OPTIONS.ftol,
                   help=f"stop when |dL| <= FTOL*max(L,1) for {CLI_FIT_OPTIONS.patience} iterations, or (lm) "
                        "when the Gauss-Newton model predicts a decrease <= FTOL*max(L,1) (default: the "
                        "model's, 1e-12, or 1e-9 for the nonlinear model, whose loss has an evaluation "
                        "noise; see --se-tol)")
    p.add_argument("--xtol", type=float, default=CLI_FIT_OPTIONS.xtol,
                   help="(lm) stop when the next step |dz| <= XTOL*(|z| + XTOL) (default %(default)s; 0: off)")
    p.add_argument("--se-tol", type=float, default=CLI_FIT_OPTIONS.se_tol,
                   help="(lm) stop, converged at the loss's noise floor, when a step was rejected and the "
                        "Gauss-Newton step that remains moves the parameters by at most SE_TOL standard errors "
                        "(default %(default)s; 0: off)")
    p.add_argument("--profile", nargs="+", default=[], metavar="NAME",
                   help="after the fit, the profile-likelihood interval of each named fitted parameter (the "
                        "others refitted on a grid, calibration.uncertainty.profile_likelihood), written into "
                        "the report; one LM refit per grid point, and one more compile of the model per profile "
                        "(minutes for the jaxses models)")
    p.add_argument("--profile-points", type=int, default=CLI_PROFILE_POINTS,
                   help="grid points per profile (odd, >= 3; default %(default)s, fewer than "
                        f"profile_likelihood's {_PROFILE_DEFAULTS['n']}: each point is an LM refit of the "
                        "others, a fit in itself with the jaxses models)")
    p.add_argument("--profile-level", type=float, default=_PROFILE_DEFAULTS["level"],
                   help="profile interval level (default %(default)s)")
    p.add_argument("--leave-out-stopped", action=argparse.BooleanOptionalAction,
                   default=CLI_FIT_OPTIONS.leave_out_stopped,
                   help="leave out of the loss the test conditions whose simulations stop where the fit is (p_c "
                        "below ambient, the wet deck, a seal solve), take them back where they run again, and "
                        "name those left out at the end, with each simulation's reason, in the report and its "
                        "warnings (default); --no-leave-out-stopped: such a condition ends the fit with an error "
                        "that names it")
    p.add_argument("--amplitude-only", action="store_true", help="ignore measured phases (fit amplitudes only)")
    p.add_argument("--scale-by-chi2", action="store_true",
                   help="scale the covariance by the reduced chi^2 (default: trust the stated uncertainties)")
    p.add_argument("--n-periods", type=int, default=None,
                   help="encounter periods analysed per simulation (default: the data file's settings, else "
                        "jaxses' default)")
    p.add_argument("--n-transient", type=int, default=None, help="encounter periods discarded per simulation")
    p.add_argument("--checkpoint", default=None,
                   help="checkpoint file (default OUT/checkpoint.npz); written every --checkpoint-every iterations")
    p.add_argument("--checkpoint-every", type=int, default=CLI_FIT_OPTIONS.checkpoint_every,
                   help="iterations between checkpoints (default %(default)s; FitOptions.checkpoint_every is "
                        f"{FitOptions().checkpoint_every}: Ctrl-C writes a checkpoint anyway, but a run that is "
                        "killed or crashes loses the iterations since the last one, each a forward-mode "
                        "Jacobian of every condition with the jaxses models)")
    p.add_argument("--no-checkpoint", action="store_true", help="do not write checkpoints")
    p.add_argument("--resume", action="store_true", help="continue from the checkpoint of an interrupted run")
    p.add_argument("--out", default="calibration_out", help="output folder (default ./calibration_out)")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    return p


def describe_conditions(problem, conds, z) -> list[str]:
    """One line per test condition of `conds` (`calibration.problem.conditions_of`), and, for the nonlinear
    model, why its simulation stops at the unconstrained point z, in words (jaxses.raos with the vessel at
    that point: one more compile)."""
    import jax.numpy as jnp

    import jaxses

    vessel = problem.vessel_at(jnp.asarray(z))
    lines = []
    for c in conds:
        by = "amplitude" if "amplitude" in c else "steepness"
        where = f"{c['experiment']}, omega = {c['omega']:g} rad/s, {by} = {c[by]:g} ({c['rows']} rows)"
        if problem.settings is not None and c["experiment"] == vessel.experiment:
            try:
                ds = jaxses.raos(vessel, [c["omega"]], settings=problem.settings, on_failure="mask",
                                 **{by: [c[by]]})
                where += ": " + str(ds["status"].values.ravel()[0])
            except (ValueError, RuntimeError) as e:  # the description must not hide the fit's own result
                where += f" (its simulation could not be rerun to say why: {e})"
        lines.append(where)
    return lines


def describe_nonfinite(problem, data, error) -> str:
    """The error of a fit that stopped on a non-finite loss, with the test conditions whose predictions are
    not finite at the point where the first start stopped and why (`describe_conditions`). Checked by
    tests/test_calibration_cli.py::test_cli_names_the_conditions_of_a_nonfinite_loss."""
    from .problem import nonfinite_conditions

    z = error.starts[0].z
    conds = nonfinite_conditions(problem, data, z)
    if not conds:
        return f"{error}; every prediction is finite there (the gradient is not)"
    values = ", ".join(f"{n} = {v:.6g}" for n, v in problem.physical(z).items())
    lines = [f"{error}.", f"At {values}, the model gives no finite prediction for these test conditions:"]
    lines += [f"  {line}" for line in describe_conditions(problem, conds, z)]
    lines.append("Start the fit where these conditions run (--initial NAME=VALUE), or leave their rows out "
                 "(--leave-out-stopped).")
    return "\n".join(lines)


def left_out_message(problem, data, result) -> str:
    """The warning for the test conditions a fit left out (`calibration.fit`, Conditions that stop): which,
    and why each stops at the fitted point (`describe_conditions`). Checked by
    tests/test_calibration_cli.py::test_cli_leaves_out_stopped_conditions_and_names_them."""
    from .problem import conditions_of

    conds = conditions_of(data, result.left_out)
    lines = [f"{len(conds)} test condition{'s' if len(conds) != 1 else ''} ({len(result.left_out)} rows) left "
             "out of the fit: the model gives no finite prediction there at the fitted values, so the fit is "
             "of the other rows only:"]
    lines += [f"    {line}" for line in describe_conditions(problem, conds, result.z)]
    return "\n".join(lines)


def _settings(data, args):
    from jaxses import Settings

    kw = dict(data.metadata.get("settings", {}))
    if args.n_periods is not None:
        kw["n_periods"] = args.n_periods
    if args.n_transient is not None:
        kw["n_transient"] = args.n_transient
    return Settings(**kw) if kw else None


def _import(spec):
    import importlib

    mod, _, attr = spec.partition(":")
    return getattr(importlib.import_module(mod), attr)


def _load_vessel(spec):
    from jaxses import load_vessel

    if ":" in spec and not os.path.exists(spec):
        return _import(spec)()
    return load_vessel(spec)


def _model(spec, data):
    from .models import MODELS, get_model

    if spec == "auto":
        spec = data.metadata.get("model", "nonlinear")
    if spec in MODELS:
        return spec, get_model(spec)
    if ":" not in spec:
        raise ValueError(f"--model {spec!r}: use one of {', '.join(MODELS)}, auto, or MODULE:FUNCTION")
    return spec, (_import(spec), None)


def main(argv: list[str] | None = None) -> int:
    """Run `jaxses calibrate` with argv (without the program and subcommand names); returns the exit status."""
    args = build_parser().parse_args(argv)
    from tqdm import tqdm

    from jaxses._files import write_text

    from .fit import CheckpointMismatch, fit
    from .parameters import get_parameter
    from .problem import frequency_range, make_problem
    from .report import plot_fit, report_dict, save_fitted_vessel, write_report
    from .tankdata import TankDataError, load
    from .uncertainty import NonIdentifiableWarning, competing_minima, gauss_newton, profile_likelihood

    def fail(msg):
        print(f"jaxses calibrate: error: {msg}", file=sys.stderr)
        return 1

    try:
        vessel = _load_vessel(args.vessel)
        env = vessel.environment
        data = load(args.data, vessel_name=vessel.name, omega_range=frequency_range(vessel),
                    depth=float(getattr(env, "depth", float("inf"))), g=float(env.g))
        model_name, (model, prepare) = _model(args.model, data)
        initial = {}
        for item in args.initial:
            if "=" not in item:
                return fail(f"--initial {item!r}: expected NAME=VALUE")
            k, v = item.split("=", 1)
            initial[k.strip()] = float(v)
        if not initial:
            # a (synthetic) data file may say where its fits start; the vessel file otherwise
            names = {x.split("=", 1)[0].strip() for x in args.params}
            initial = {k: float(v) for k, v in data.metadata.get("start_parameters", {}).items() if k in names}
        settings = _settings(data, args) if model_name == "nonlinear" else None
        problem = make_problem(data, vessel, args.params, settings=settings, model=model, prepare=prepare,
                               use_phase=not args.amplitude_only, initial=initial or None)
        os.makedirs(args.out, exist_ok=True)
        ck = None if args.no_checkpoint else (args.checkpoint or os.path.join(args.out, "checkpoint.npz"))
        unknown = [n for n in args.profile if n not in problem.names]
        if unknown:
            return fail(f"--profile {' '.join(unknown)}: not a fitted parameter (fitted: {', '.join(problem.names)})")
        if args.profile and (args.profile_points < 3 or args.profile_points % 2 == 0):
            return fail(f"--profile-points {args.profile_points}: must be odd and >= 3")
        if not (0.0 < args.profile_level < 1.0):
            return fail(f"--profile-level {args.profile_level}: must be in (0, 1)")
        options = FitOptions(optimizer=args.optimizer, max_iter=args.max_iter, gtol=args.gtol, ftol=args.ftol,
                             xtol=args.xtol, se_tol=args.se_tol,
                             learning_rate=args.learning_rate, starts=args.starts, spread=args.spread,
                             screen_per_start=args.screen_per_start, seed=args.seed,
                             leave_out_stopped=args.leave_out_stopped, checkpoint=ck,
                             checkpoint_every=args.checkpoint_every, resume=args.resume)
    except (TankDataError, KeyError, ValueError, FileNotFoundError, ImportError, AttributeError) as e:
        return fail(str(e).strip("'\""))

    init_values = {s.name: float(get_parameter(problem.vessel, s.name)) for s in problem.specs}
    if not args.quiet:
        print(f"fitting {', '.join(problem.names)} to {len(data)} rows of {args.data} ({model_name} model, "
              f"{args.optimizer}, {args.starts} start(s))", file=sys.stderr)
        if options.starts > 1 and options.screen_per_start > 0:
            print(f"screening {options.screen_per_start * (options.starts - 1)} candidate starts (one model "
                  "evaluation each)", file=sys.stderr)
    bar = None if args.quiet else tqdm(total=args.max_iter * args.starts, unit="it", desc="calibrate",
                                       file=sys.stderr)

    def callback(info):
        if bar is not None:
            bar.n = info["start"] * args.max_iter + info["iteration"]
            bar.set_postfix(start=info["start"], loss=f"{info['loss']:.6g}", grad=f"{info['grad_norm']:.2e}")
            bar.refresh()

    try:
        result = fit(problem, options, callback=callback)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        print(f"\ninterrupted; checkpoint kept in {ck}: rerun with --resume to continue" if ck else
              "\ninterrupted", file=sys.stderr)
        return 130
    except CheckpointMismatch as e:
        if bar is not None:
            bar.close()
        return fail(str(e))
    except NonFiniteLoss as e:
        if bar is not None:
            bar.close()
        return fail(describe_nonfinite(problem, data, e))
    if bar is not None:
        bar.close()

    problem = result.problem(problem)  # the rows the fit ends on
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", NonIdentifiableWarning)
        unc = gauss_newton(problem, result.z, scale_by_chi2=args.scale_by_chi2)
        competing_minima(problem, result, unc)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    if result.left_out:
        msg = left_out_message(problem, data, result)
        unc.messages.append(msg)
        print(f"warning: {msg}", file=sys.stderr)
    profiles = []
    for pname in args.profile:
        if not args.quiet:
            print(f"profile likelihood of {pname} ({args.profile_points} refits)", file=sys.stderr)
        profiles.append(profile_likelihood(problem, result.z, pname, n=args.profile_points,
                                           level=args.profile_level))
    true = data.true_parameters
    name = vessel.name.lower()
    header = (f"jaxses calibrate {time.strftime('%Y-%m-%d %H:%M:%S')}: vessel {args.vessel}, "
              f"model {model_name}, parameters {' '.join(args.params)}")
    text = write_report(os.path.join(args.out, "report.txt"), problem, data, result, unc, init_values, true,
                        header=header, profiles=profiles)
    rep = report_dict(problem, data, result, unc, init_values, true, profiles=profiles)
    write_text(os.path.join(args.out, "report.json"), json.dumps(rep, indent=1, default=float) + "\n")
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(rep["parameters"][0]), lineterminator="\n")
    w.writeheader()
    w.writerows(rep["parameters"])
    write_text(os.path.join(args.out, "parameters.csv"), buf.getvalue())
    vessel_path = save_fitted_vessel(args.vessel, result.values, os.path.join(args.out, f"{name}_fitted.toml"),
                                     source=f"fitted by jaxses calibrate to {os.path.basename(args.data)}")
    plots = [] if args.no_plots else plot_fit(problem, data, result.z, args.out, z_initial=problem.z0)
    print(text)
    print(f"wrote {vessel_path}, {os.path.join(args.out, 'report.txt')}, report.json, parameters.csv"
          + (f" and {len(plots)} plots" if plots else ""))
    if not result.converged:
        print(f"warning: not converged ({result.best.reason})", file=sys.stderr)
        return 3
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
