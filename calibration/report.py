"""Fit reports: parameter table (value, standard error, true value where known), correlations, data-vs-model
plots per experiment, quantity and wave amplitude (or steepness), and the fitted vessel file.

Every file is written through jaxses._files.atomic_file (a temporary file in the target folder, fsync,
os.replace), so an interrupted run never leaves a half-written result.
"""

from __future__ import annotations

import json
import math
import os

import numpy as np

from jaxses import vessel_io
from jaxses._files import atomic_file, write_text

from .fit import FitResult
from .problem import Problem, conditions_of, predict
from .tankdata import QUANTITIES, TankData, unit_factor
from .uncertainty import Uncertainty

__all__ = ["parameter_table", "format_table", "write_report", "plot_fit",
           "save_fitted_vessel", "report_dict", "unwrap_phase", "nearest_branch"]


def parameter_table(result: FitResult, unc: Uncertainty, initial: dict, true: dict | None = None) -> list[dict]:
    """One dict per parameter: name, initial, value, std_error, rel_error, true, deviation (value - true)/std."""
    true = true or {}
    rows = []
    for j, n in enumerate(result.names):
        x, e = result.values[n], float(unc.std_error[j])
        t = true.get(n)
        rows.append({"name": n, "initial": float(initial[n]), "value": x, "std_error": e,
                     "rel_error": e / abs(x) if x != 0 else math.inf,
                     "true": None if t is None else float(t),
                     "deviation": None if t is None or not (e > 0) else (x - float(t)) / e,
                     "identifiable": bool(unc.identifiable[j])})
    return rows


def format_table(rows: list[dict]) -> str:
    """A fixed-width text table of parameter_table rows."""
    head = f"{'parameter':<32} {'initial':>12} {'fitted':>13} {'std error':>11} {'rel':>8} {'true':>12} {'(fit-true)/se':>14}"
    out = [head, "-" * len(head)]
    for r in rows:
        t = "" if r["true"] is None else f"{r['true']:.6g}"
        d = "" if r["deviation"] is None else f"{r['deviation']:+.2f}"
        flag = "" if r["identifiable"] else "  NOT IDENTIFIABLE"
        out.append(f"{r['name']:<32} {r['initial']:>12.6g} {r['value']:>13.7g} {r['std_error']:>11.3g} "
                   f"{r['rel_error']:>8.2%} {t:>12} {d:>14}{flag}")
    return "\n".join(out)


def _profile_dict(pf) -> dict:
    return {"name": pf.name, "level": pf.level, "lower": pf.interval[0], "upper": pf.interval[1],
            "chi2_best": pf.chi2_best, "threshold": pf.threshold,
            "values": [float(v) for v in pf.values],
            "chi2": [None if not np.isfinite(c) else float(c) for c in pf.chi2],
            "converged": [bool(c) for c in pf.converged]}


def report_dict(problem: Problem, data: TankData, result: FitResult, unc: Uncertainty, initial: dict,
                true: dict | None = None, profiles=()) -> dict:
    """Everything about the fit as JSON-able data (profiles: `calibration.uncertainty.Profile`s, written as
    "profiles" with the interval bounds lower/upper, None where unbounded within the grid)."""
    return {
        "data": data.source, "rows": len(data), "residual_components": problem.n_residuals,
        "parameters": parameter_table(result, unc, initial, true),
        "correlation": [[None if not np.isfinite(c) else float(c) for c in row] for row in unc.correlation],
        "chi2": unc.chi2, "dof": unc.dof, "reduced_chi2": unc.chi2 / unc.dof if unc.dof > 0 else None,
        "condition_number": unc.condition, "warnings": unc.messages,
        "optimizer": result.options.optimizer, "iterations": result.iterations, "converged": result.converged,
        "stop_reason": result.best.reason, "wall_time_s": result.wall_time,
        "left_out_conditions": conditions_of(data, result.left_out), "notes": result.best.notes,
        "starts": [{"loss": s.loss, "iterations": s.iterations, "converged": s.converged, "reason": s.reason}
                   for s in result.starts],
        "screen_losses": [None if not np.isfinite(v) else float(v) for v in result.screen_losses],
        "loss_history": [v if np.isfinite(v) else None for v in result.best.loss_history],
        "decrement_history": [v if np.isfinite(v) else None for v in result.best.decrement_history],
        "profiles": [_profile_dict(pf) for pf in profiles],
    }


def _screening_text(result: FitResult) -> str:
    """The report's words for the screened starts (calibration.fit, Starts): ' (starts 2-N: the lowest-loss
    N-1 of M screened points, loss a to b)', or '' for a fit without screening."""
    losses = np.asarray(result.screen_losses, dtype=float)
    if losses.size == 0:
        return ""
    k = len(result.starts) - 1
    picked = np.sort(losses)[:k]
    return (f" (starts 2-{k + 1}: the lowest-loss {k} of {losses.size} screened points, loss "
            f"{picked[0]:.6g} to {picked[-1]:.6g})")


def write_report(path, problem: Problem, data: TankData, result: FitResult, unc: Uncertainty, initial: dict,
                 true: dict | None = None, header: str = "", profiles=()) -> str:
    """Write the text report (table, correlations, fit statistics, profile-likelihood intervals, warnings)
    and return its text."""
    rows = parameter_table(result, unc, initial, true)
    lines = [header] if header else []
    lines += [f"data: {data.source} ({len(data)} rows, {problem.n_residuals} residual components)",
              f"optimizer: {result.options.optimizer}, {result.iterations} iterations, "
              f"{len(result.starts)} start(s){_screening_text(result)}, {result.wall_time:.1f} s; "
              f"stop: {result.best.reason}"]
    lines += [f"  {note}" for note in result.best.notes]
    lines += [f"chi^2 = {unc.chi2:.6g}, dof = {unc.dof}, reduced chi^2 = "
              f"{unc.chi2 / unc.dof if unc.dof > 0 else float('nan'):.4g}; "
              f"condition number (equilibrated J) = {unc.condition:.3g}", "",
              format_table(rows), "", "correlations:"]
    names = result.names
    w = max(len(n) for n in names)
    for i, n in enumerate(names):
        lines.append(f"  {n:<{w}} " + " ".join(f"{unc.correlation[i, j]:+6.3f}" for j in range(len(names))))
    if profiles:
        lines += ["", "profile-likelihood intervals (the other parameters refitted at each grid value):"]
        lines += [f"  {pf.describe()}" + ("" if np.all(pf.converged) else
                                         f" ({int(np.sum(~pf.converged))} refits not converged)")
                  for pf in profiles]
    if unc.messages:
        lines += ["", "WARNINGS:"] + [f"  {m}" for m in unc.messages]
    text = "\n".join(lines) + "\n"
    write_text(path, text)
    return text


def _display_factor(data: TankData, q: str) -> tuple[float, str]:
    units = data.unit[data.quantity == q]
    u = units[0] if len(units) else QUANTITIES[q].unit
    return unit_factor(q, u), u


def unwrap_phase(phase) -> np.ndarray:
    """Phases [rad] along a curve with every jump > pi removed by adding multiples of 2 pi (numpy.unwrap),
    then shifted by a multiple of 2 pi so that the curve's mean lies in (-pi, pi]."""
    ph = np.unwrap(np.asarray(phase, dtype=float))
    if ph.size:
        ph = ph - 2 * np.pi * np.round(np.mean(ph) / (2 * np.pi))
    return ph


def nearest_branch(phase, reference) -> np.ndarray:
    """phase + 2 pi k with the integer k (per element) that is nearest reference."""
    phase, reference = np.asarray(phase, dtype=float), np.asarray(reference, dtype=float)
    return phase + 2 * np.pi * np.round((reference - phase) / (2 * np.pi))


def plot_fit(problem: Problem, data: TankData, z, folder, *, z_initial=None, prefix="fit") -> list[str]:
    """PNG plots of data (error bars, +-1 sigma) and fitted model (line) against omega, one figure per
    (experiment, quantity), one colour per wave amplitude or steepness; amplitude and, where phases were
    measured, phase panels (the model phase unwrapped along omega, the data on the branch nearest it).
    Returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pred = predict(problem, z)
    pred0 = predict(problem, z_initial) if z_initial is not None else None
    paths = []
    for exp in np.unique(data.experiment):
        for q in np.unique(data.quantity[data.experiment == exp]):
            m = (data.experiment == exp) & (data.quantity == q)
            fac, unit = _display_factor(data, q)
            by_steep = np.all(np.isnan(data.amplitude[m]))
            levels = data.steepness if by_steep else data.amplitude
            has_ph = np.any(np.isfinite(data.phase[m]))
            fig, axes = plt.subplots(2 if has_ph else 1, 1, figsize=(7, 6 if has_ph else 4), sharex=True,
                                     squeeze=False)
            ax = axes[0, 0]
            for i, lev in enumerate(np.unique(levels[m])):
                mm = m & (levels == lev)
                idx = np.nonzero(mm)[0][np.argsort(data.omega[mm])]
                col = f"C{i % 10}"
                lab = f"kA = {lev:g}" if by_steep else f"A = {lev * 1000:g} mm"
                mean = QUANTITIES[q].kind == "mean"
                model = (pred[idx].real if mean else np.abs(pred[idx])) / fac
                ax.errorbar(data.omega[idx], data.value[idx] / fac, yerr=data.uncertainty[idx] / fac, fmt="o",
                            color=col, ms=4, capsize=2, label=f"data {lab}")
                ax.plot(data.omega[idx], model, "-", color=col, label=f"fitted {lab}")
                if pred0 is not None:
                    m0 = (pred0[idx].real if mean else np.abs(pred0[idx])) / fac
                    ax.plot(data.omega[idx], m0, ":", color=col, alpha=0.6)
                if has_ph:
                    # the model phase unwrapped along omega; each measured phase shifted by the multiple of
                    # 2 pi that puts it nearest the model curve (a phase is known only modulo 2 pi)
                    ph_model = unwrap_phase(np.angle(pred[idx]))
                    okm = np.isfinite(data.phase[idx])
                    ok = idx[okm]
                    ph_data = nearest_branch(data.phase[ok], ph_model[okm])
                    axes[1, 0].errorbar(data.omega[ok], np.degrees(ph_data),
                                        yerr=np.degrees(data.uncertainty[ok] / np.maximum(data.value[ok], 1e-300)),
                                        fmt="o", color=col, ms=4, capsize=2)
                    axes[1, 0].plot(data.omega[idx], np.degrees(ph_model), "-", color=col)
            ax.set_ylabel(f"{q} [{unit}]")
            ax.set_title(f"{exp}: {q} ({'dotted: initial model, ' if pred0 is not None else ''}data +-1 sigma)")
            ax.legend(fontsize=7, ncol=2)
            ax.grid(alpha=0.3)
            if has_ph:
                axes[1, 0].set_ylabel("phase [deg]")
                axes[1, 0].grid(alpha=0.3)
            axes[-1, 0].set_xlabel("wave frequency omega [rad/s]")
            fig.tight_layout()
            path = os.path.join(folder, f"{prefix}_{exp}_{q}.png")
            with atomic_file(path) as tmp:
                fig.savefig(tmp, format="png", dpi=110)
            plt.close(fig)
            paths.append(path)
    return paths


def save_fitted_vessel(vessel_name_or_path, values: dict, path, source: str) -> str:
    """Write the vessel file with the fitted values replaced and return its path.

    For a jaxses vessel (a shipped name or a TOML path) the original file is rewritten through
    jaxses.vessel_io (every other field, unit and source kept; the fitted fields get `source`), so the
    result loads with jaxses.load_vessel. Fitted names that are not vessel-file fields are listed in a
    leading comment. For anything else (e.g. a test stand-in) a small TOML of the fitted values is written:
    a [fitted] table of "dotted.name" = value.
    """
    try:
        data = vessel_io.read_vessel_dict(vessel_name_or_path)
    except (AttributeError, ValueError, FileNotFoundError, OSError):  # not a jaxses vessel file
        lines = [f"# {source}", f"# base vessel: {vessel_name_or_path}", "[fitted]"]
        lines += [f'"{k}" = {float(v)!r}' for k, v in values.items()]
        write_text(path, "\n".join(lines) + "\n")
        return os.fspath(path)
    file_values, other = {}, {}
    for k, v in values.items():
        name = "vessel.speed" if k == "speed" else k
        sec, _, key = name.partition(".")
        (file_values if (sec, key) in vessel_io.SCHEMA else other)[name] = v
    new = vessel_io.updated_vessel_dict(data, file_values, source)
    vessel_io.save_vessel_dict(new, path)
    if other:
        with open(path) as f:
            text = f.read()
        write_text(path, "# fitted values of derived fields (not vessel-file fields): "
                          + json.dumps(other) + "\n" + text)
    return os.fspath(path)
