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

For such a parameter the quadratic approximation says nothing useful; `profile_likelihood` gives the
likelihood-ratio interval instead: the parameter is held at each value of a grid and the others are refitted,
and the interval is where chi^2_min(x_j) - chi^2_best <= chi2.ppf(level, 1) (3.84 for 95 %). A side on which
the profile does not rise that far within the grid (or the parameter's bounds) is reported unbounded: the
data do not limit the parameter in that direction.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from .parameters import physical_jacobian_diag
from .problem import Problem, evaluate

__all__ = ["Uncertainty", "NonIdentifiableWarning", "gauss_newton", "physical_covariance", "competing_minima",
           "Profile", "profile_likelihood"]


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


def physical_covariance(jx, s2: float = 1.0):
    """Gauss-Newton covariance s2 (J^T J)^-1 [p, p] of the physical parameters from the weighted residual
    Jacobian jx = dr/dx [m, p], by the SVD of the column-equilibrated Jacobian (module docstring). Returns
    (covariance, condition, zero, live, s, vt): zero [p] flags columns without sensitivity (infinite
    variance), live their complement; condition, s and vt are of the equilibrated live columns. Exactly
    singular directions (s <= 1e-14 s_max) give the parameters in them infinite variance."""
    p = jx.shape[1]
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
    return cov, cond, zero, live, s, vt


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

    cov, cond, zero, live, s, vt = physical_covariance(jx, s2)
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
        if st.left_out != result.best.left_out:  # a loss over other rows: not comparable
            continue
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


@dataclasses.dataclass
class Profile:
    """Profile likelihood of one parameter: values x_j [grid], chi2 (minimum over the other parameters at each
    value), chi2_best, threshold = chi2_best + chi2.ppf(level, 1), the interval (lower, upper) where the profile
    is below the threshold (linear interpolation between grid points; None on a side where it stays below up to
    the end of the grid: unbounded there), converged (the refit at each value), level."""

    name: str
    values: np.ndarray
    chi2: np.ndarray
    chi2_best: float
    threshold: float
    interval: tuple
    converged: np.ndarray
    level: float

    @property
    def bounded(self) -> bool:
        return self.interval[0] is not None and self.interval[1] is not None

    def describe(self) -> str:
        lo, hi = ("-inf (not limited by the data within the grid)" if self.interval[0] is None
                  else f"{self.interval[0]:.6g}",
                  "+inf (not limited by the data within the grid)" if self.interval[1] is None
                  else f"{self.interval[1]:.6g}")
        return (f"{self.name}: {self.level:.0%} profile-likelihood interval [{lo}, {hi}] (grid "
                f"{self.values.min():.6g} ... {self.values.max():.6g}, chi2 rise to {self.threshold - self.chi2_best:.3g})")


def profile_likelihood(problem: Problem, z, name: str, *, n: int = 21, span: float = 4.0, max_dz: float = 2.0,
                       level: float = 0.95, options=None) -> Profile:
    """Profile likelihood of parameter `name` about the optimum z (module docstring).

    The grid is uniform in the parameter's unconstrained coordinate z_j (`calibration.parameters`): z_j +
    dz * linspace(-1, 1, n) with dz = min(span * (Gauss-Newton standard error of z_j), max_dz), so it spans
    +-span standard errors where the parameter is determined and a relative change of order e^max_dz where
    it is not (infinite standard error). At each value the other parameters are refitted (LM, `options`,
    default calibration.fit.FitOptions(optimizer="lm", max_iter=40)), walking outwards from z and starting
    each refit at its neighbour's solution. The refits keep the problem's rows (leave_out_stopped False: a
    profile over fewer rows would not be comparable), so a value where a condition stops raises
    calibration.fit.NonFiniteLoss. The held problem has one parameter less: its model is compiled
    once for the whole profile.
    """
    from scipy.stats import chi2 as chi2_dist

    from .fit import FitOptions, fit
    from .parameters import set_parameters
    from .problem import residuals

    names = problem.names
    if name not in names:
        raise ValueError(f"{name!r} is not a fitted parameter of this problem ({', '.join(names)})")
    if n < 3 or n % 2 == 0:
        raise ValueError(f"n must be odd and >= 3 (the optimum is the middle point), got {n}")
    options = dataclasses.replace(options or FitOptions(optimizer="lm", max_iter=40), leave_out_stopped=False)
    z = np.asarray(z, dtype=float)
    j = names.index(name)
    spec = problem.specs[j]
    others = [i for i in range(len(names)) if i != j]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        unc = gauss_newton(problem, z, warn=False)
    se_z = unc.std_error[j] / abs(float(physical_jacobian_diag((spec,), z[j:j + 1])[0]))  # dz = dx / (dx/dz)
    dz = min(span * se_z, max_dz) if np.isfinite(se_z) and se_z > 0 else max_dz
    zj = z[j] + dz * np.linspace(-1.0, 1.0, n)
    values = np.array([float(spec.physical(v)) for v in zj])
    chi2 = np.full(n, np.nan)
    conv = np.zeros(n, dtype=bool)
    mid = n // 2

    def held(v, z_rest):
        import jax.numpy as jnp

        return dataclasses.replace(problem, vessel=set_parameters(problem.vessel, {name: v}),
                                   specs=tuple(problem.specs[i] for i in others),
                                   z0=jnp.asarray(z_rest, dtype=float))

    for side in (range(mid, n), range(mid, -1, -1)):
        z_rest = z[others]
        for k in side:
            if others:
                pr = held(values[k], z_rest)
                res = fit(pr, options)
                z_rest = np.asarray(res.z, dtype=float)
                chi2[k], conv[k] = 2.0 * float(res.loss), res.converged
            else:
                r = np.asarray(residuals(np.asarray([zj[k]]), problem))
                chi2[k], conv[k] = float(r @ r), True
    best = float(min(np.nanmin(chi2), unc.chi2))
    threshold = best + float(chi2_dist.ppf(level, 1))

    def crossing(ks):
        prev = ks[0]
        for k in ks[1:]:
            if chi2[k] > threshold:
                t = (threshold - chi2[prev]) / (chi2[k] - chi2[prev])
                return float(values[prev] + t * (values[k] - values[prev]))
            prev = k
        return None

    lo, hi = crossing(list(range(mid, -1, -1))), crossing(list(range(mid, n)))
    if values[0] > values[-1]:  # a decreasing transform: the low-z side is the high-x side
        lo, hi = hi, lo
    return Profile(name=name, values=values, chi2=chi2, chi2_best=best, threshold=threshold, interval=(lo, hi),
                   converged=conv, level=level)
