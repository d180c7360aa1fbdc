"""Coverage check of a shipped synthetic data set: are its stated uncertainties and the Gauss-Newton standard
errors consistent with the scatter of fits over independent noise draws?

    python -m calibration.coverage NAME [--draws 200] [--first-seed 1000] [--max-iter 40] [--starts 1]
                                        [--levels L ...] [--start documented|truth] [--out FILE.json]
    python -m calibration.coverage --merge FILE.json [FILE.json ...]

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

--out FILE.json keeps the study on disk: after the documented seed and after every draw the whole record so
far (per draw: seed, deviations, chi^2/dof, fitted values, loss, iterations, convergence, seconds) is
rewritten atomically (jaxses._files.write_text), so a study stopped part-way keeps its finished draws. Such
a study can be split over processes by --first-seed and --draws, and `--merge` prints the summary of the
draws of several files together (they must be of the same set, rows, parameters and starts; the documented
seed is the first file's). Checked by tests/test_calibration_coverage.py.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
import warnings

import numpy as np

__all__ = ["draw_noise", "fit_with_errors", "coverage", "save", "load", "merge", "summary", "main"]

# the per-draw arrays of a coverage record (`coverage`), in the order of its draws
_PER_DRAW = ("seeds", "deviation", "reduced_chi2", "iterations", "converged", "seconds", "values", "loss")
# what must be the same for the draws of two records to be one study (`merge`)
_STUDY = ("name", "params", "dof", "starts", "levels", "start", "by")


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
             starts: int = 1, levels=None, start: str = "documented", out=None):
    """Fit `draws` independent noise draws of data set `name` (each by the best of `starts` LM starts);
    returns a dict with the seeds, deviations [draws, p], chi2/dof [draws], fitted values [draws, p] and
    loss [draws] (sum of squared weighted residuals), iterations, convergence flags, wall time per draw [s]
    and the documented seed's deviations and chi2. levels: keep only the rows at these amplitudes [m] or
    steepnesses (the set's `by`; None: every row); start: "documented" (the sidecar's start values) or
    "truth" (module docstring); out: a JSON file rewritten after every draw with the record so far (`save`)."""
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
    record = {"name": name, "params": list(spec.params), "dof": unc.dof, "documented": documented,
              "starts": starts, "levels": levels, "start": start, "by": spec.by, **{k: [] for k in _PER_DRAW}}
    if out is not None:
        save(out, record)
    t0 = time.perf_counter()
    for seed in range(first_seed, first_seed + draws):
        t1 = time.perf_counter()
        res, unc = fitted(seed)
        draw = {"seeds": seed, "deviation": deviations(res, unc), "reduced_chi2": unc.chi2 / unc.dof,
                "iterations": res.iterations, "converged": res.converged, "seconds": time.perf_counter() - t1,
                "values": [float(res.values[n]) for n in spec.params], "loss": float(unc.chi2)}
        for key in _PER_DRAW:
            record[key].append(draw[key])
        if out is not None:
            save(out, record)
        if verbose and spec.model == "nonlinear":  # minutes a draw: say where the study is
            print(f"seed {seed}: {record['seconds'][-1]:.1f} s, {res.iterations} iterations, deviations "
                  f"{np.array2string(record['deviation'][-1], precision=2)}, chi2/dof "
                  f"{record['reduced_chi2'][-1]:.3f}", flush=True)
    if verbose:
        print(f"{draws} fits in {time.perf_counter() - t0:.1f} s", flush=True)
    return _as_arrays(record)


def _as_arrays(record: dict) -> dict:
    """The record with its per-draw lists as NumPy arrays (deviation and values [draws, p])."""
    out = dict(record)
    p = len(record["params"])
    for key in _PER_DRAW:
        a = np.asarray(record[key])
        out[key] = a.reshape(-1, p) if key in ("deviation", "values") else a
    out["documented"] = dict(record["documented"], deviation=np.asarray(record["documented"]["deviation"]))
    return out


def save(path, record: dict) -> None:
    """Write a coverage record (`coverage`) as JSON, atomically."""
    from jaxses._files import write_text

    def plain(x):
        if isinstance(x, dict):
            return {k: plain(v) for k, v in x.items()}
        if isinstance(x, (list, tuple, np.ndarray)):
            return [plain(v) for v in x]
        return x.item() if isinstance(x, np.generic) else x

    write_text(path, json.dumps(plain(record), indent=1) + "\n")


def load(path) -> dict:
    """A coverage record written by `save`, with its per-draw arrays as NumPy arrays."""
    with open(path) as f:
        return _as_arrays(json.load(f))


def merge(records) -> dict:
    """One record of the draws of several records of the same study (set, parameters, rows, starts, start
    point); the documented seed is the first record's. A ValueError names the first field that differs, or a
    seed drawn twice."""
    records = list(records)
    first = records[0]
    for r in records[1:]:
        for key in _STUDY:
            if r[key] != first[key]:
                raise ValueError(f"merge: the records differ in {key!r}: {first[key]!r} and {r[key]!r}")
    out = dict(first)
    for key in _PER_DRAW:
        out[key] = np.concatenate([np.asarray(r[key]) for r in records])
    seeds, counts = np.unique(out["seeds"], return_counts=True)
    if np.any(counts > 1):
        raise ValueError(f"merge: seeds {seeds[counts > 1].tolist()} are in more than one record")
    return out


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
    if d.shape[0] > 2 and d.shape[1] > 1:  # to set beside the Gauss-Newton correlations of a fit's report
        r = np.corrcoef(d.T)
        pairs = [f"({i + 1},{j + 1}) {r[i, j]:+.2f}" for i in range(d.shape[1]) for j in range(i + 1, d.shape[1])]
        lines.append("  sample correlations of the deviations, parameters numbered as listed: " + ", ".join(pairs))
    return "\n".join(lines)


def main(argv=None) -> int:
    from .make_datasets import DATASETS

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("name", nargs="?", choices=list(DATASETS))
    ap.add_argument("--draws", type=int, default=200)
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--max-iter", type=int, default=40)
    ap.add_argument("--starts", type=int, default=1, help="LM starts per draw (the best is kept; default 1)")
    ap.add_argument("--levels", type=float, nargs="+", help="keep the rows at these amplitudes [m] or "
                    "steepnesses only (the set's levels; default: every row)")
    ap.add_argument("--start", choices=("documented", "truth"), default="documented",
                    help="start each fit at the sidecar's start values (default) or at the truth")
    ap.add_argument("--out", help="JSON file rewritten with the record after every draw")
    ap.add_argument("--merge", nargs="+", metavar="FILE", help="print the summary of these records' draws together "
                    "(no fit)")
    a = ap.parse_args(argv)
    if a.merge:
        print(summary(merge(load(f) for f in a.merge)))
        return 0
    if a.name is None:
        ap.error("the data set NAME is required (unless --merge)")
    print(summary(coverage(a.name, a.draws, a.first_seed, a.max_iter, starts=a.starts, levels=a.levels,
                           start=a.start, out=a.out)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
