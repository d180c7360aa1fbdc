"""Parameter uncertainty at the optimum from the Gauss-Newton approximation, and identifiability warnings.

With weighted residuals r = (model - data)/sigma (calibration.problem) and J = dr/dx the Jacobian with
respect to the PHYSICAL parameters x (J = dr/dz diag(dz/dx)), the Gauss-Newton (Fisher) covariance is

    C = s^2 (J^T W J)^{-1},   W = I here because the weights 1/sigma are already inside r,

with s^2 = 1 when the stated uncertainties are trusted (default), or s^2 = chi^2 / (m - p) (the reduced
chi-square; m informative residual components, p parameters) when `scale_by_chi2=True`. Standard errors are
sqrt(diag C), correlations C_ij / sqrt(C_ii C_jj).

The inverse is taken by an SVD of the column-equilibrated Jacobian J D (D = diag(1/||J_:,j||)), so the
condition number kappa = s_max / s_min measures identifiability independently of the parameters' units.
A parameter is reported NOT identifiable (NonIdentifiableWarning) when its column of J is zero (the data do
not depend on it), when kappa > max_condition (some combination is undetermined: the parameters with the
largest weights in the weakest singular vector are named), or when its relative standard error exceeds
max_relative_error.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from .parameters import physical_jacobian_diag
from .problem import Problem, evaluate

__all__ = ["Uncertainty", "NonIdentifiableWarning", "gauss_newton", "competing_minima"]


class NonIdentifiableWarning(UserWarning):
    """A fitted parameter (or a combination) is not determined by the data."""


@dataclasses.dataclass
class Uncertainty:
    """names; values x; std_error [units of x]; correlation [p, p]; covariance [p, p]; condition number of
    the equilibrated Jacobian; chi2 = sum r^2; dof = m - p; identifiable flags; messages (the warnings)."""

    names: list
    values: np.ndarray
    std_error: np.ndarray
    covariance: np.ndarray
    correlation: np.ndarray
    condition: float
    chi2: float
    dof: int
    identifiable: np.ndarray
    messages: list

    @property
    def relative_error(self):
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.std_error / np.abs(self.values)

    def as_dict(self):
        return {n: {"value": float(v), "std_error": float(e)} for n, v, e in
                zip(self.names, self.values, self.std_error)}


def gauss_newton(problem: Problem, z, *, scale_by_chi2: bool = False, max_condition: float = 1e8,
                 max_relative_error: float = 1.0, warn: bool = True) -> Uncertainty:
    """Standard errors and correlations at z (module docstring). Warns NonIdentifiableWarning if needed."""
    z = np.asarray(z, dtype=float)
    jz, r, _ = (np.asarray(a) for a in evaluate(z, problem))
    dxdz = physical_jacobian_diag(problem.specs, z)
    jx = jz / dxdz[None, :]
    x = np.array(list(problem.physical(z).values()))
    names = problem.names
    p = len(names)
    m = problem.n_residuals
    chi2 = float(r @ r)
    dof = m - p
    s2 = chi2 / dof if (scale_by_chi2 and dof > 0) else 1.0

    col = np.linalg.norm(jx, axis=0)
    zero = ~(col > 0)
    live = np.nonzero(~zero)[0]
    cov = np.full((p, p), np.inf)
    cond, s, vt = 1.0, np.zeros(0), np.zeros((0, len(live)))
    if live.size:
        scale = 1.0 / col[live]
        _, s, vt = np.linalg.svd(jx[:, live] * scale[None, :], full_matrices=False)
        cond = float(s.max() / s.min()) if s.min() > 0 else np.inf
        good = s > s.max() * 1e-14
        cov_l = (vt[good].T / s[good][None, :] ** 2) @ vt[good]
        if not good.all():  # exactly singular: the undetermined directions have infinite variance
            bad = np.any(np.abs(vt[~good]) > 1e-8, axis=0)
            cov_l[bad, :] = np.inf
            cov_l[:, bad] = np.inf
        cov[np.ix_(live, live)] = s2 * cov_l * scale[:, None] * scale[None, :]
    std = np.sqrt(np.diag(cov))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std, std)
    corr[~np.isfinite(corr)] = np.nan
    np.fill_diagonal(corr, 1.0)

    ok = np.ones(p, dtype=bool)
    msgs = []
    for j in np.nonzero(zero)[0]:
        ok[j] = False
        msgs.append(f"{names[j]}: the data do not depend on it (zero sensitivity); it is not identifiable")
    if cond > max_condition and s.size:
        weak = np.abs(vt[-1])
        involved = [names[live[j]] for j in np.argsort(-weak) if weak[j] > 0.3]
        for n in involved:
            ok[names.index(n)] = False
        combo = " + ".join(f"{vt[-1][j]:+.2f}*d{names[live[j]]}" for j in np.argsort(-weak) if weak[j] > 0.1)
        msgs.append(f"the Gauss-Newton matrix is near-singular (condition number {cond:.3g} > {max_condition:g}):"
                    f" the combination {combo} (relative changes) is not determined by the data; "
                    f"not identifiable: {', '.join(involved)}")
    rel = std / np.abs(np.where(x == 0, np.nan, x))
    for j in range(p):
        if ok[j] and not zero[j] and (not np.isfinite(std[j]) or (np.isfinite(rel[j]) and
                                                                 rel[j] > max_relative_error)):
            ok[j] = False
            msgs.append(f"{names[j]}: standard error {std[j]:.3g} is {rel[j]:.0%} of its value "
                        f"{x[j]:.4g}; it is not identifiable from these data")
    if warn:
        for msg in msgs:
            warnings.warn(msg, NonIdentifiableWarning, stacklevel=2)
    return Uncertainty(names=list(names), values=x, std_error=std, covariance=cov, correlation=corr,
                       condition=cond, chi2=chi2, dof=dof, identifiable=ok, messages=msgs)


def competing_minima(problem: Problem, result, unc: Uncertainty, *, delta_chi2: float = 4.0, n_se: float = 2.0,
                     warn: bool = True) -> list:
    """Other starts of a multi-start fit (`calibration.fit.FitResult`) that converged to a different minimum
    nearly as good as the best: chi2_k - chi2_best < delta_chi2 (4: the two-standard-error level of one
    parameter, chi2 = 2 x loss) with some parameter more than n_se Gauss-Newton standard errors from the best
    value. The Gauss-Newton standard errors (a quadratic model of one minimum) then understate the
    uncertainty. The messages are appended to ``unc.messages`` and returned; each is also warned
    (NonIdentifiableWarning) unless warn=False.
    """
    best = 2.0 * float(result.loss)
    msgs = []
    for k, st in enumerate(result.starts):
        chi2_k = 2.0 * float(st.loss)
        if not (st.converged and np.isfinite(chi2_k)) or chi2_k - best >= delta_chi2:
            continue
        xk = np.array(list(problem.physical(np.asarray(st.z, float)).values()), dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            dev = (xk - unc.values) / unc.std_error
        far = np.nonzero(np.isfinite(dev) & (np.abs(dev) > n_se))[0]
        if far.size:
            where = ", ".join(f"{unc.names[j]} = {xk[j]:.5g} ({dev[j]:+.1f} se)" for j in far)
            msgs.append(f"start {k + 1} converged to another minimum with chi2 only {chi2_k - best:.3g} above the "
                        f"best ({chi2_k:.5g} vs {best:.5g}) at {where}: the Gauss-Newton standard errors describe "
                        "one minimum and understate the uncertainty; the data do not single out one answer")
    unc.messages.extend(msgs)
    if warn:
        for msg in msgs:
            warnings.warn(msg, NonIdentifiableWarning, stacklevel=2)
    return msgs
