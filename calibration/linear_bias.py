"""The bias of a linear-model fit to data of the nonlinear model, per wave amplitude (why the nonlinear fit
matters; paper section 2.4: leakage "cannot be captured by a linear formulation").

    python -m calibration.linear_bias NAME [--max-iter 300] [--starts 6]

For a data set made by the nonlinear time-domain model (`calibration.make_datasets.DATASETS[NAME]` with
model "nonlinear"), the first-harmonic rows of each amplitude (or steepness) level are fitted alone with
jaxses' linear frequency-domain model (`calibration.models.linear_model`; Levenberg-Marquardt, the best of
the set's documented start values and the screened starts of `calibration.fit`), and each fitted parameter
is compared with the truth that made the data:

    bias_j = (x_fit,j - x_true,j) / se_j,

se_j the Gauss-Newton standard error of that fit (the set's own uncertainties, not scaled by chi^2). A
parameter the fit drives onto a bound, where the data hardly depend on it, is flagged not identifiable by
`calibration.uncertainty.gauss_newton` (se > |x| or no sensitivity): it gets no bias in se, and the report
says so and gives its change in per cent. The mean rows (added resistance) are left out: the linear model
has no second-order output. With the nonlinear model's exact output as data (noise-free, the set's
uncertainties kept as weights) bias_j is the linear model's error alone; the command line also fits the
set as shipped (the same output plus its documented noise draw, `calibration.coverage.draw_noise`).
chi^2/dof > 1 says the linear model cannot fit the nonlinear data within their uncertainties.

A set made by the linear model would give bias 0 to the fit's tolerance (checked on an analytic model in
tests/test_calibration_linear_bias.py, which also checks the bias of an amplitude-dependent damping against
its closed form).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time

import numpy as np

__all__ = ["LevelBias", "linear_bias", "report", "main"]


@dataclasses.dataclass
class LevelBias:
    """The linear fit of one amplitude (by = "amplitude", level in m) or steepness (by = "steepness") level:
    fitted values and standard errors {name: x}, bias (fitted - true) / se [-] (NaN where the fit does not
    identify the parameter: se > |x| or no sensitivity, e.g. on its bound), chi2 and dof of the fit, rows and conditions fitted, converged, iterations."""

    by: str
    level: float
    values: dict
    std_error: dict
    bias: dict
    chi2: float
    dof: int
    rows: int
    conditions: int
    converged: bool
    iterations: int


def linear_bias(data, vessel, params, *, truth: dict | None = None, start: dict | None = None, model=None,
                prepare=None, max_iter: int = 300, starts: int = 6) -> list[LevelBias]:
    """Fit each amplitude (or steepness) level of `data` (calibration.tankdata.TankData) alone with the linear
    model and return one LevelBias per level, lowest first (module docstring).

    params: the names to fit; truth, start: {name: x} (default: the data's true_parameters and
    start_parameters metadata, else the vessel's values for the start); model, prepare: the linear model
    (default `calibration.models.get_model("linear")`; any ForwardModel linear in the amplitude). Rows of
    mean quantities are dropped; a level left without rows is skipped.
    """
    from .coverage import fit_with_errors
    from .models import get_model
    from .parameters import get_parameter
    from .tankdata import QUANTITIES

    if model is None:
        model, prepare = get_model("linear")
    truth = dict(data.true_parameters if truth is None else truth)
    missing = [n for n in params if n not in truth]
    if missing:
        raise ValueError(f"no true value for {missing}: give truth= or a data set with true_parameters")
    if start is None:
        start = data.metadata.get("start_parameters") or {n: float(get_parameter(vessel, n)) for n in params}
    start = {n: float(start[n]) for n in params}
    first = np.array([QUANTITIES[q].kind != "mean" for q in data.quantity])
    by_amplitude = np.isfinite(data.amplitude)
    if by_amplitude.any() and not by_amplitude.all():
        raise ValueError("the data mix amplitude and steepness levels: split them first")
    by = "amplitude" if by_amplitude.all() else "steepness"
    level = data.amplitude if by == "amplitude" else data.steepness
    out = []
    for lev in np.unique(level[first]):
        sub = data.select(first & (level == lev))
        res, unc = fit_with_errors(sub, vessel, list(params), start, model, prepare, max_iter, starts)
        se = {n: float(unc.std_error[j]) for j, n in enumerate(params)}
        out.append(LevelBias(
            by=by, level=float(lev), values={n: float(res.values[n]) for n in params}, std_error=se,
            bias={n: (float(res.values[n]) - float(truth[n])) / se[n] if unc.identifiable[j] else float("nan")
                  for j, n in enumerate(params)}, chi2=float(unc.chi2),
            dof=int(unc.dof), rows=len(sub), conditions=len({float(w) for w in sub.omega}),
            converged=bool(res.converged), iterations=int(res.iterations)))
    return out


def report(levels: list[LevelBias], truth: dict) -> str:
    """A text table: per level and parameter the fitted value, se, truth and bias in se; chi2/dof per level."""
    lines = []
    for b in levels:
        unit = " m" if b.by == "amplitude" else ""
        lines.append(f"{b.by} {b.level:g}{unit}: {b.conditions} conditions, {b.rows} rows, chi2/dof = "
                     f"{b.chi2:.1f}/{b.dof} = {b.chi2 / max(b.dof, 1):.2f}, "
                     f"{'converged' if b.converged else 'NOT converged'} in {b.iterations} iterations")
        for n, x in b.values.items():
            change = f"{100 * (x / float(truth[n]) - 1):+.1f} %"
            if np.isfinite(b.bias[n]):
                lines.append(f"  {n:<28} fit {x:+.5g} +- {b.std_error[n]:.3g}  true {float(truth[n]):+.5g}  "
                             f"bias {b.bias[n]:+.2f} se ({change})")
            else:
                lines.append(f"  {n:<28} fit {x:+.5g} (not identified, se {b.std_error[n]:.3g}: the data hardly "
                             f"depend on it there)  true {float(truth[n]):+.5g}  ({change})")
    return "\n".join(lines)


def main(argv=None) -> int:
    from .coverage import draw_noise
    from .make_datasets import DATASETS, synthesize

    nonlinear = [n for n, s in DATASETS.items() if s.model == "nonlinear"]
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("name", choices=nonlinear, help="a data set made by the nonlinear model")
    ap.add_argument("--max-iter", type=int, default=300, help="LM iterations per start (default 300)")
    ap.add_argument("--starts", type=int, default=6, help="LM starts per level, the best kept (default 6)")
    a = ap.parse_args(argv)
    spec = DATASETS[a.name]
    t0 = time.perf_counter()
    clean, vessel, p = synthesize(spec, noise=False, with_prediction=True)
    print(f"{a.name}: {len(clean)} rows of the nonlinear model in {time.perf_counter() - t0:.0f} s", flush=True)
    truth = clean.true_parameters
    for label, data in (("the nonlinear model's exact output (the bias alone)", clean),
                        (f"the set as shipped (seed {spec.seed}: bias plus its noise)", draw_noise(clean, spec.seed, p))):
        t0 = time.perf_counter()
        levels = linear_bias(data, vessel, spec.params, max_iter=a.max_iter, starts=a.starts)
        print(f"\nlinear fits to {label}, {len(levels)} levels in {time.perf_counter() - t0:.0f} s:")
        print(report(levels, truth), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
