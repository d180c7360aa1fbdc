"""Coverage check of a shipped synthetic data set: are its stated uncertainties and the Gauss-Newton standard
errors consistent with the scatter of fits over independent noise draws?

    python -m calibration.coverage NAME [--draws 200] [--first-seed 1000] [--max-iter 40] [--starts 1]
                                        [--levels L ...] [--start documented|truth]

For the data set NAME of `calibration.make_datasets.DATASETS` the exact model output at the true parameters
is computed once (`synthesize(noise=False)`); then for each seed in first_seed ... first_seed + draws - 1 the
noise of the documented noise model is drawn exactly as `make_datasets` draws it, the sidecar's parameters
are fitted by Levenberg-Marquardt from the documented start values (with --starts N: the best of N starts,
the start perturbations of `calibration.fit.start_points` with the defaults of `jaxses calibrate --starts N`,
so the estimator studied is the one the command line uses) and the Gauss-Newton standard errors are
computed. If the weights and the model are right, the deviations (fitted - true)/se are ~ N(0, 1) (mean 0,
sd 1, |dev| > 2 in 4.6 % of draws) and chi^2/dof has mean 1 and sd sqrt(2/dof). The documented seed of the
shipped set is fitted too and placed within that distribution (percentile of its chi^2, of |dev|).
Every draw reuses one compiled model (the problem's structure does not change), so after the compile a draw
costs one fit.

A nonlinear (time-domain) set costs minutes per fit, so two options make its study affordable without
changing what is studied: --levels keeps the rows of the named amplitudes or steepnesses only (their noise
is still drawn for the whole shipped matrix and then selected, so each draw's rows are those the shipped
set would have at that seed), and --start truth starts each fit at the true values instead of the
documented start (the fit's minimum is the same where it is unique; only the iterations to reach it fall).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
import warnings

import numpy as np

__all__ = ["draw_noise", "fit_with_errors", "coverage", "main"]


def draw_noise(clean, seed, p):
    """TankData `clean` (noise-free, uncertainty = sigma) with the documented noise of `make_datasets` for seed,
    drawn by `make_datasets.draw` on the exact complex model output p (`synthesize(..., with_prediction=True)`),
    so that the draw of the documented seed IS the shipped set."""
    from .make_datasets import draw
    from .tankdata import QUANTITIES

    mean = np.array([QUANTITIES[q].kind == "mean" for q in clean.quantity])
    value, phase = draw(p, clean.uncertainty, mean, np.isfinite(clean.phase), seed)
    return dataclasses.replace(clean, value=value, phase=phase)


def fit_with_errors(data, vessel, params, start, model, prepare, max_iter, starts=1, settings=None):
    """(FitResult, Uncertainty): `params` fitted to `data` by Levenberg-Marquardt from `start` ({name: x}),
    the best of `starts` (`calibration.fit`), and the Gauss-Newton standard errors there (no warnings: the
    callers judge identifiability from the result); settings: the simulation Settings of a nonlinear
    model (None for the linear one). Used by the coverage draws and `calibration.linear_bias`."""
    from .fit import FitOptions, fit
    from .problem import make_problem
    from .uncertainty import gauss_newton

    pr = make_problem(data, vessel, params, model=model, prepare=prepare, initial=start, settings=settings)
    res = fit(pr, FitOptions(optimizer="lm", max_iter=max_iter, starts=starts))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        unc = gauss_newton(res.problem(pr), res.z, warn=False)
    return res, unc


def coverage(name: str, draws: int = 200, first_seed: int = 1000, max_iter: int = 40, verbose: bool = True,
             starts: int = 1, levels=None, start: str = "documented"):
    """Fit `draws` independent noise draws of data set `name` (each by the best of `starts` LM starts);
    returns a dict with the deviations [draws, p], chi2/dof [draws], iterations, convergence flags, wall
    time per draw [s] and the documented seed's deviations and chi2. levels: keep only the rows at these
    amplitudes [m] or steepnesses (the set's `by`; None: every row); start: "documented" (the sidecar's start
    values) or "truth" (module docstring)."""
    from jaxses import Settings

    from .make_datasets import DATASETS, synthesize
    from .models import get_model

    spec = DATASETS[name]
    if start not in ("documented", "truth"):
        raise ValueError(f"start must be 'documented' or 'truth'; got {start!r}")
    if levels is not None:
        missing = [x for x in levels if not np.any(np.isclose(x, spec.levels))]
        if missing:
            raise ValueError(f"levels: {name} has {spec.by} {list(spec.levels)}; {missing} is not among them")
    t0 = time.perf_counter()
    clean, vessel, p = synthesize(spec, noise=False, with_prediction=True)
    truth = clean.metadata["true_parameters"]
    first = clean.metadata["start_parameters"] if start == "documented" else {n: truth[n] for n in spec.params}
    model, prepare = get_model(spec.model)
    settings = Settings(**spec.settings) if spec.model == "nonlinear" else None
    keep = np.ones(len(p), bool) if levels is None else clean.rows_at(spec.by, levels)
    if verbose:
        print(f"{name}: model compiled and evaluated in {time.perf_counter() - t0:.1f} s; {int(keep.sum())} of "
              f"{len(p)} rows kept", flush=True)

    def noisy(seed):
        return draw_noise(clean, seed, p).select(keep)

    def fitted(seed):
        return fit_with_errors(noisy(seed), vessel, spec.params, first, model, prepare, max_iter, starts, settings)

    def deviations(res, unc):
        return np.array([(res.values[n] - truth[n]) / unc.std_error[j] for j, n in enumerate(spec.params)])

    t0 = time.perf_counter()
    res, unc = fitted(spec.seed)
    documented = {"seed": spec.seed, "deviation": deviations(res, unc), "chi2": unc.chi2, "dof": unc.dof}
    if verbose:
        print(f"documented seed {spec.seed}: {time.perf_counter() - t0:.1f} s (with the compile), deviations "
              f"{np.array2string(documented['deviation'], precision=2)}, chi2/dof {unc.chi2 / unc.dof:.3f}", flush=True)
    devs, chi, its, conv, secs = [], [], [], [], []
    t0 = time.perf_counter()
    for seed in range(first_seed, first_seed + draws):
        t1 = time.perf_counter()
        res, unc = fitted(seed)
        devs.append(deviations(res, unc))
        chi.append(unc.chi2 / unc.dof)
        its.append(res.iterations)
        conv.append(res.converged)
        secs.append(time.perf_counter() - t1)
        if verbose and spec.model == "nonlinear":  # minutes a draw: say where the study is
            print(f"seed {seed}: {secs[-1]:.1f} s, {res.iterations} iterations, deviations "
                  f"{np.array2string(devs[-1], precision=2)}, chi2/dof {chi[-1]:.3f}", flush=True)
    if verbose:
        print(f"{draws} fits in {time.perf_counter() - t0:.1f} s", flush=True)
    return {"name": name, "params": spec.params, "deviation": np.array(devs), "reduced_chi2": np.array(chi),
            "iterations": np.array(its), "converged": np.array(conv), "dof": unc.dof, "documented": documented,
            "starts": starts, "seconds": np.array(secs), "levels": levels, "start": start, "by": spec.by}


def summary(out) -> str:
    d, c, dof = out["deviation"], out["reduced_chi2"], out["dof"]
    doc = out["documented"]
    rows = "" if out.get("levels") is None else f", rows at {out['by']} {list(out['levels'])} only"
    lines = [f"{out['name']}: {len(c)} noise draws{rows}, best of {out.get('starts', 1)} start(s) from the "
             f"{out.get('start', 'documented')} values, dof {dof}, all converged {bool(out['converged'].all())}, "
             f"iterations <= {int(out['iterations'].max())}"]
    for j, n in enumerate(out["params"]):
        lines.append(f"  {n:<34} dev mean {d[:, j].mean():+.3f}  sd {d[:, j].std(ddof=1):.3f}  "
                     f"|dev|>2 {np.mean(np.abs(d[:, j]) > 2):.3f} (N(0,1): 0.046);  documented seed "
                     f"{doc['deviation'][j]:+.2f} (|dev| exceeded by {np.mean(np.abs(d[:, j]) >= abs(doc['deviation'][j])):.3f})")
    lines.append(f"  chi2/dof mean {c.mean():.3f}  sd {c.std(ddof=1):.3f} (expected 1, {np.sqrt(2 / dof):.3f});  "
                 f"documented seed {doc['chi2'] / doc['dof']:.3f} (fraction of draws below: "
                 f"{np.mean(c <= doc['chi2'] / doc['dof']):.3f})")
    lines.append(f"  draws with some |dev| > 2: {np.mean(np.any(np.abs(d) > 2, axis=1)):.3f} "
                 f"(independent N(0,1): {1 - 0.9545 ** d.shape[1]:.3f})")
    return "\n".join(lines)


def main(argv=None) -> int:
    from .make_datasets import DATASETS

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("name", choices=list(DATASETS))
    ap.add_argument("--draws", type=int, default=200)
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--max-iter", type=int, default=40)
    ap.add_argument("--starts", type=int, default=1, help="LM starts per draw (the best is kept; default 1)")
    ap.add_argument("--levels", type=float, nargs="+", help="keep the rows at these amplitudes [m] or "
                    "steepnesses only (the set's levels; default: every row)")
    ap.add_argument("--start", choices=("documented", "truth"), default="documented",
                    help="start each fit at the sidecar's start values (default) or at the truth")
    a = ap.parse_args(argv)
    print(summary(coverage(a.name, a.draws, a.first_seed, a.max_iter, starts=a.starts, levels=a.levels,
                           start=a.start)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
