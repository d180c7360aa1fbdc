"""Gradient-based fitting of a `Problem`: optax Adam, optax L-BFGS, or Levenberg-Marquardt; several starts;
stopping on gradient norm and loss change; checkpoints that make a resumed fit identical to an uninterrupted one.

Optimisers (all work on the unconstrained vector z of `calibration.parameters`, loss L = chi^2/2):

* "lbfgs": optax.lbfgs (memory 10, zoom line search satisfying the strong Wolfe conditions), with a trust
           region: a step with max|dz| > max_step is shortened to max_step (then the loss and gradient are
           re-evaluated there), so a first step cannot jump over a resonance into another basin;
* "adam":  optax.adam(learning_rate) -- robust far from the optimum, slow to polish;
* "lm":    Levenberg-Marquardt on the residual vector (Madsen, Nielsen & Tingleff 2004, "Methods for
           non-linear least squares problems", section 3.2, Algorithm 3.16; Nocedal & Wright 2006, section
           10.3): (J^T J + mu diag(J^T J)) dz = -J^T r with J = dr/dz by forward-mode jacfwd, dz shortened to
           max|dz| <= max_step (a trust region in z); start damping mu_0 = lm_tau (1e-6: Marquardt's scaling
           gives the scaled J^T J a unit diagonal, so this is MNT's tau * max diag; their choice for a good
           start -- the max_step cap guards the first steps); Nielsen's update from the gain ratio rho
           (actual / predicted decrease): accepted, mu *= max(1/3, 1 - (2 rho - 1)^3); rejected, mu *= nu,
           nu *= 2 (nu = 2 after an acceptance), and mu at least the smallest eigenvalue of the scaled J^T J
           (`_lm_update`; tests/test_calibration_fit.py::test_lm_rejection_raises_the_damping_to_the_weakest_
           eigenvalue). Not an optax optimiser; the classical choice for least
           squares. One iteration = one evaluation of residuals AND Jacobian at a trial point (accepted or
           rejected), so an accepted point's Jacobian is already there; a rejected step costs one such
           evaluation (its cost in forward runs: benchmarks/README.md). A larger lm_tau (1e-3) is slower: the
           damping decays by at most 3x per step and stays above the smallest eigenvalue of the scaled
           J^T J (for a column-equilibrated J of condition c, 1/c^2 of the largest, which lies in [1, p])
           for several steps, holding the weakest direction back. Checked on linear least squares (one
           step) and Rosenbrock (tests/test_calibration_fit.py::test_lm_solves_linear_least_squares_in_one_step,
           test_lm_rosenbrock_iterations_and_optimum).

Stopping (checked after every iteration k on the iterate z_k): converged when ||dL/dz||_inf <= gtol, or when
|L_k - L_{k-1}| <= ftol * max(L_k, 1) for `patience` consecutive iterations (for LM: consecutive ACCEPTED
steps; a rejected LM step does not count, and 12 rejections in a row stop the start as stalled), or (LM)
when, at the current point, the Gauss-Newton model predicts a further decrease of only
1/2 g^T (J^T J)^-1 g <= ftol * max(L_k, 1) (no step can change the loss by more than ftol any more; checked
at every point, so the converged point needs no further evaluation; after a rejection it says the rejection
is the model's own evaluation noise -- the implicit seal solves -- not a lack of iterations; the predicted
step is then sqrt(2 ftol L) standard errors, ~1e-5 at L ~ 50), or (LM, xtol > 0) when the step proposed
from the current point has ||dz||_2 <= xtol (||z||_2 + xtol) (MNT Algorithm 3.16; SciPy least_squares'
xtol tests the trial step the same way): after a run of rejected steps the doubled damping has shrunk the
step below anything the model's evaluation noise resolves, which is convergence to that noise (default
1e-10; the fit that set it: benchmarks/README.md, history; checked by tests/test_calibration_fit.py::
test_lm_stops_on_a_negligible_step_when_the_model_noise_dominates), or (LM, se_tol > 0) when a step has been
rejected and the Gauss-Newton step that remains at the current point, measured in standard errors,
sqrt(g^T (J^T J)^-1 g) <= se_tol (default 0.01): with r = (model - data)/sigma the Gauss-Newton
covariance of z is (J^T J)^-1 (calibration.uncertainty, s^2 = 1), and by Cauchy-Schwarz no parameter is
further from the local model's minimum than that many of its standard errors. The rejection says the loss's
evaluation noise (the simulator's adaptive steps and seal solves) exceeds the decrease still to be had, and
the decrement 1/2 g^T (J^T J)^-1 g says that decrease is worth less than se_tol^2 / 2 in L, so going on
can only trade noise (checked by tests/test_calibration_fit.py::test_lm_stops_at_the_noise_floor_within_
se_tol); otherwise stop at max_iter. SciPy's defaults ftol = xtol = gtol = 1e-8 are FitOptions(ftol=1e-8,
xtol=1e-8, gtol=1e-8) here (gtol on the same max|J^T r|; ftol on the predicted rather than the last actual
decrease). The default ftol (None) is the model's: 1e-12, or 1e-9 for the time-domain simulator, whose loss
is not smooth below its evaluation noise (`SIMULATOR_FTOL`).

Starts: start 0 is the initial vector z0. With `screen_per_start` = m > 0 (default 8) the other
starts - 1 are screened: the loss is evaluated, through the optimiser's own compiled function (LM: `evaluate`;
L-BFGS and Adam: `loss_and_grad`), at m (starts - 1) points of a scrambled Halton sequence
(scipy.stats.qmc.Halton, seeded by `seed`) filling the box z0 +- 3 spread in every coordinate, and the
starts - 1 points of lowest loss become starts 1, 2, ... (non-finite losses rank last). With m = 0, start
j > 0 is z0 + spread * N(0, I) drawn from numpy.random.default_rng(seed). Either way the starts are
reproducible. Screening finds basins that random draws about z0 miss: a narrow valley behind a ridge, as
a regime change of the model makes (the DUTSES stern bag lifting off the water as the bow leakage changes:
calibration/data/README.md). The best start (lowest final loss) is the result; where it did not converge
and a converged start ends within SAME_MINIMUM_RTOL = 1e-6 of its loss (relative, at least 1e-6 absolute: a
chi^2 difference of 2e-6 L, far below what moves a parameter by a visible fraction of its standard error),
the converged one is taken instead -- the same minimum, reached (`best_start`).

Conditions that stop (`leave_out_stopped`, default True): where the loss at a start is not finite because
some test conditions' predictions are not (a nonlinear run stopped outside the model's range: p_c below
ambient, the wet deck on the water, a failed seal solve), the rows of those conditions are left out of the
loss (`Problem.active`; nothing is recompiled) and the start begins again from the same point on the rest.
At every accepted Levenberg-Marquardt point the left-out conditions' predictions are already there (each
evaluation simulates every condition; the mask only zeroes residuals): those that run are taken back and
the start goes on from that point (the LM state begun afresh, one evaluation). When a start has converged
(with any optimiser) the left-out conditions are simulated at its point and those that now run are taken back
the same way, until none comes back. An
accepted LM point always has every row in the loss finite (a trial point where one is not is a rejected
step), so the rows in the loss only grow after the first evaluation and the stages end. The conditions
still left out at the end are the StartResult's `left_out` (data rows) and are named by the caller
(`jaxses calibrate`: in its report and its warnings, with each simulation's reason); `notes` says what
happened when. Among the starts, the best is taken from those that leave out the fewest rows (their
losses are over the same rows). With leave_out_stopped False a non-finite loss ends the start, and a fit
whose every start ended so raises NonFiniteLoss. Rows the given Problem already leaves out stay out.
Checked by tests/test_calibration_fit.py::test_stopped_conditions_are_left_out_and_taken_back.

Checkpoints (`checkpoint=path`): every `checkpoint_every` iterations, at the end of every start and on
KeyboardInterrupt, the whole fit state (current start, iterate, optimiser state leaves, stopping counters,
history, the rows in the loss, finished starts) is written through jaxses._files.atomic_file (temporary
file in the same folder, fsync, os.replace), so a checkpoint file is always complete. `resume=True` loads it
(after checking it belongs to the same problem and options) and continues; because every step is the same
compiled function of the same float64 state, the resumed fit is bit-for-bit the uninterrupted one.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import time
from collections.abc import Callable

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax
from scipy.stats import qmc

from jaxses._files import atomic_file

from .problem import Problem, evaluate, loss, loss_and_grad, predict

__all__ = ["FitOptions", "FitResult", "StartResult", "fit", "OPTIMIZERS", "CheckpointMismatch", "NonFiniteLoss",
           "default_ftol", "LINEAR_FTOL", "SIMULATOR_FTOL"]

OPTIMIZERS = ("lbfgs", "adam", "lm")
SAME_MINIMUM_RTOL = 1e-6
LM_MAX_REJECTIONS = 12
CHECKPOINT_VERSION = 5


class NonFiniteLoss(RuntimeError):
    """Every start of a fit ended at a point where the loss or its gradient is not finite (a model output
    that is NaN: e.g. a nonlinear run that stopped outside the model's range). `starts`: the StartResults,
    each with the point z where it stopped (`calibration.problem.nonfinite_conditions` names the data
    conditions whose predictions are not finite there)."""

    def __init__(self, message, starts):
        super().__init__(message)
        self.starts = starts


class CheckpointMismatch(ValueError):
    """The checkpoint on disk was written by a different problem or different options."""


LINEAR_FTOL = 1e-12
SIMULATOR_FTOL = 1e-9
"""ftol of a fit whose model is the time-domain simulator (`default_ftol`): its loss has an evaluation noise
at the forward-mode tolerances (calibration.problem.FORWARD_MODE_RTOL), the adaptive steps of each run
moving with the parameters, so at LINEAR_FTOL (1e-12, for models without such noise) LM would go on at a
flat loss until its steps are negligible. Measured on the shipped nonlinear sets' fits: 1e-6 (DUTSES) and
5e-6 (HYDROSES) of L: the outputs' integration noise (2-3 rtol relative at rtol <= 1e-8) through weights
sigma of a few percent of the outputs, 2 sqrt(sum r_i^2 s_i^2) for output noises s_i in se (docs/design.md
3.12, docs/studies/nonlinear_loss_noise.py), so their fits end on the noise-floor test (se_tol, module
docstring) before this one, every parameter within 1.7 se of the truth; the DUTSES noise-free twin (L -> 0,
where the noise shrinks with the residuals) stops on this one, at the truth to 1.3e-6 or better
(calibration/data/README.md)."""


def default_ftol(problem) -> float:
    """ftol when FitOptions.ftol is None: SIMULATOR_FTOL for a model differentiated in forward mode (the
    time-domain simulator, calibration.problem.forward_mode), else LINEAR_FTOL. Checked by
    tests/test_calibration_fit.py::test_ftol_defaults_to_the_model_s_own."""
    from .problem import forward_mode

    return SIMULATOR_FTOL if forward_mode(problem) else LINEAR_FTOL


@dataclasses.dataclass(frozen=True)
class FitOptions:
    """Optimiser and stopping options (see module docstring). learning_rate is Adam's step in z; ftol None is
    the problem's default (`default_ftol`: 1e-12, or SIMULATOR_FTOL for the time-domain simulator)."""

    optimizer: str = "lm"
    max_iter: int = 100
    gtol: float = 1e-6
    ftol: float | None = None
    xtol: float = 1e-10
    patience: int = 3
    learning_rate: float = 0.05
    max_step: float = 0.5
    starts: int = 1
    spread: float = 0.5
    screen_per_start: int = 8
    seed: int = 0
    lm_tau: float = 1e-6
    se_tol: float = 0.01
    leave_out_stopped: bool = True
    checkpoint: str | None = None
    checkpoint_every: int = 10
    resume: bool = False

    def __post_init__(self):
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {OPTIMIZERS}, got {self.optimizer!r}")
        for name in ("max_iter", "starts", "checkpoint_every", "patience"):
            if int(getattr(self, name)) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not (self.max_step > 0):
            raise ValueError(f"max_step must be > 0, got {self.max_step}")
        if not (self.lm_tau > 0):
            raise ValueError(f"lm_tau must be > 0, got {self.lm_tau}")
        if int(self.screen_per_start) < 0:
            raise ValueError(f"screen_per_start must be >= 0, got {self.screen_per_start}")
        if self.ftol is not None and not (self.ftol >= 0):
            raise ValueError(f"ftol must be >= 0 or None (the model's default, default_ftol), got {self.ftol}")
        for name in ("gtol", "xtol", "se_tol", "learning_rate", "spread"):
            if not (getattr(self, name) >= 0):
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")

    def fingerprint(self) -> dict:
        """The options that determine the iterates (checkpoint/resume excluded)."""
        d = dataclasses.asdict(self)
        for k in ("checkpoint", "resume", "checkpoint_every"):
            d.pop(k)
        return d


@dataclasses.dataclass
class StartResult:
    """One start: initial and final z, final loss and gradient norm, iterations, stop reason, history
    (loss, ||grad||_inf and, for LM, the current point's Gauss-Newton decrement 1/2 g^T (J^T J)^-1 g per
    iteration, iterate k = 0 first; NaN for the other optimisers), left_out (the data rows, indices into the
    problem's TankData, that the fit left out of the loss because their conditions' predictions were not
    finite, module docstring) and notes (when conditions were left out or taken back, in words)."""

    z_initial: np.ndarray
    z: np.ndarray
    loss: float
    grad_norm: float
    iterations: int
    converged: bool
    reason: str
    loss_history: list
    grad_history: list
    decrement_history: list = dataclasses.field(default_factory=list)
    left_out: list = dataclasses.field(default_factory=list)
    notes: list = dataclasses.field(default_factory=list)


@dataclasses.dataclass
class FitResult:
    """The best start's parameters (values: {name: x}), its StartResult, all starts, wall time [s], and
    the losses of the screened start candidates (`start_points`; empty without screening)."""

    names: list
    values: dict
    z: np.ndarray
    loss: float
    best: StartResult
    starts: list
    wall_time: float
    options: FitOptions
    screen_losses: list = dataclasses.field(default_factory=list)

    @property
    def converged(self):
        return self.best.converged

    @property
    def iterations(self):
        return self.best.iterations

    @property
    def left_out(self) -> list:
        """The best start's left-out data rows (StartResult.left_out)."""
        return self.best.left_out

    def problem(self, problem: Problem) -> Problem:
        """`problem` with the rows the best start left out taken out of the loss: the problem whose optimum
        this result is (for the uncertainty, the report and the plots)."""
        return problem.without_rows(self.left_out) if self.left_out else problem


# ----------------------------------------------------------------------------------------------------
# optimiser steps: (z, state, problem) -> (z_new, state_new, loss(z), grad(z))  -- jit compiled


def _make_optax(options):
    if options.optimizer == "adam":
        return optax.adam(options.learning_rate)
    return optax.lbfgs()


@eqx.filter_jit
def _adam_step(z, state, problem, lr):
    value, grad = jax.value_and_grad(loss)(z, problem)
    updates, state = optax.adam(lr).update(grad, state, z)
    return optax.apply_updates(z, updates), state, value, grad


@eqx.filter_jit
def _lbfgs_step(z, state, problem, max_step):
    opt = optax.lbfgs()
    f = lambda zz: loss(zz, problem)  # noqa: E731
    value, grad = optax.value_and_grad_from_state(f)(z, state=state)
    updates, state = opt.update(grad, state, z, value=value, grad=grad, value_fn=f)
    # trust region: a step longer than max_step (inf-norm in z) is shortened; the line search's stored value
    # and gradient (reused by value_and_grad_from_state) are then recomputed at the shortened step.
    scale = jnp.minimum(1.0, max_step / jnp.maximum(jnp.max(jnp.abs(updates)), 1e-300))

    def shortened(_):
        zn = z + scale * updates
        v, g = jax.value_and_grad(f)(zn)
        ls = state[-1]._replace(value=v.astype(state[-1].value.dtype), grad=g.astype(state[-1].grad.dtype))
        return zn, state[:-1] + (ls,)

    z_new, state = jax.lax.cond(scale < 1.0, shortened, lambda _: (z + updates, state), None)
    return z_new, state, value, grad


class _LMState(eqx.Module):
    """The Levenberg-Marquardt state between iterations (`_lm_update`). At the current point: z, residuals r
    [2n], Jacobian jac [2n, p] and loss f = 1/2 sum r^2. Damping: lam (mu) and nu, and pred, the loss decrease
    the Gauss-Newton model predicted for the step to the trial point. init: False before the first
    evaluation (the first trial point is accepted). For the stopping tests of `fit`: accepted (the last trial
    point became the current one), decrement (1/2 g^T (J^T J)^-1 g, the decrease the model still predicts)
    and step (||dz||_2 of the next trial step). All array leaves.

    The fields are in sorted-name order, the order of the state's leaves in a checkpoint file
    (`_save_checkpoint` stores them by position): reordering them needs a new CHECKPOINT_VERSION.
    tests/test_calibration_fit.py::test_resume_equals_uninterrupted resumes from such a file."""

    accepted: jax.Array
    decrement: jax.Array
    f: jax.Array
    init: jax.Array
    jac: jax.Array
    lam: jax.Array
    nu: jax.Array
    pred: jax.Array
    r: jax.Array
    step: jax.Array
    z: jax.Array


def _lm_step(z, state, problem, max_step):
    """One Levenberg-Marquardt iteration with ONE forward-mode evaluation (`problem.evaluate`: residuals AND
    their Jacobian at the trial point z, the same compiled function the uncertainty and the plots use, so an
    accepted step's Jacobian is already there). z is accepted (becomes the current point) if its loss is
    below the current one, else rejected; the damping is updated by Nielsen's rule and the next trial point
    is computed from the current point (`_lm_update`). Returns (next trial point, state, value and gradient
    at the current point, the predictions at z)."""
    jac, r, p = evaluate(z, problem)
    return (*_lm_update(z, jac, r, state, max_step), p)


@jax.jit
def _lm_update(z, jac, r, state, max_step):
    """The Levenberg-Marquardt bookkeeping of Madsen, Nielsen & Tingleff (2004), "Methods for non-linear
    least squares problems", 2nd ed., DTU IMM, section 3.2 and Algorithm 3.16, with Marquardt's scaling
    D = diag(J^T J) (Nocedal & Wright 2006, section 10.3):

        (J^T J + mu D) h = -J^T r,     mu_0 = tau = FitOptions.lm_tau, held in the initial state (MNT's
        tau * max diag of the D-scaled J^T J, which is 1);
        gain ratio rho = (F(z) - F(z + h)) / (L(0) - L(h)),  L(0) - L(h) = -g^T h - 1/2 h^T J^T J h;
        accepted (F decreases): mu *= max(1/3, 1 - (2 rho - 1)^3), nu = 2;   rejected: mu *= nu, nu *= 2,
        and then mu >= lambda_min, the smallest eigenvalue of D^-1/2 J^T J D^-1/2 (below it the damped step
        is the rejected one again to within mu / lambda_min; at it its weakest component is halved).

    h is shortened to max|h| <= max_step (the gain ratio uses the shortened step's prediction)."""
    f = 0.5 * jnp.sum(r**2)
    first = ~state.init
    improved = jnp.isfinite(f) & (f < state.f)
    accept = first | improved
    pick = lambda new, old: jnp.where(accept, new, old)  # noqa: E731
    cur_z, cur_r, cur_jac, cur_f = pick(z, state.z), pick(r, state.r), pick(jac, state.jac), pick(f, state.f)
    rho = jnp.where(first | ~jnp.isfinite(f), -jnp.inf,
                    (state.f - f) / jnp.maximum(state.pred, 1e-300))
    nielsen = jnp.maximum(1.0 / 3.0, 1.0 - (2.0 * jnp.clip(rho, 0.0, 1.0) - 1.0) ** 3)
    grad = cur_jac.T @ cur_r
    h = cur_jac.T @ cur_jac
    d = jnp.diag(h)
    floor = 1e-12 * jnp.max(d) + 1e-300
    # after a rejection the damping is at least the smallest eigenvalue of the D-scaled J^T J: below it the
    # damped step is the rejected Gauss-Newton step again to within mu / lambda_min (Nielsen's doubling from
    # mu_0 = 1e-6 would spend several evaluations on the same point); at it the step's component along the
    # weakest direction is halved
    scale = 1.0 / jnp.sqrt(d + floor)
    lam_min = jnp.linalg.eigvalsh(h * scale[:, None] * scale[None, :])[0]
    lam = jnp.where(first, state.lam, jnp.where(accept, state.lam * nielsen,
                                                 jnp.maximum(state.lam * state.nu, lam_min)))
    lam = jnp.clip(lam, 1e-15, 1e15)
    nu = jnp.where(accept, 2.0, state.nu * 2.0)
    dz = -jnp.linalg.solve(h + lam * jnp.diag(d + floor), grad)
    dz = dz * jnp.minimum(1.0, max_step / jnp.maximum(jnp.max(jnp.abs(dz)), 1e-300))
    pred = -jnp.dot(grad, dz) - 0.5 * jnp.dot(dz, h @ dz)
    # the loss decrease the Gauss-Newton model still predicts at the current point, 1/2 g^T (J^T J)^-1 g
    gn = jnp.linalg.solve(h + jnp.diag(jnp.full_like(d, floor)), grad)
    # the step proposed from the current point (the next trial is cur + dz)
    step = jnp.linalg.norm(dz)
    new_state = _LMState(accepted=accept, decrement=0.5 * jnp.dot(grad, gn), f=cur_f, init=jnp.asarray(True),
                         jac=cur_jac, lam=lam, nu=nu, pred=pred, r=cur_r, step=step, z=cur_z)
    return cur_z + dz, new_state, cur_f, grad


def _current(options, z, state):
    """The point at which _step reported value and gradient (LM: its current point; others: z)."""
    return state.z if options.optimizer == "lm" else z


def _init_state(options, z, problem):
    if options.optimizer == "lm":
        m = 2 * problem.n_rows
        return _LMState(accepted=jnp.asarray(True), decrement=jnp.asarray(jnp.inf), f=jnp.asarray(jnp.inf),
                        init=jnp.asarray(False), jac=jnp.zeros((m, z.shape[0])),
                        lam=jnp.asarray(float(options.lm_tau)), nu=jnp.asarray(2.0), pred=jnp.asarray(0.0),
                        r=jnp.zeros(m), step=jnp.asarray(0.0), z=jnp.zeros_like(z))
    return _make_optax(options).init(z)


def _step(options, z, state, problem):
    """(z_new, state_new, value, grad, p): one iteration of the optimiser; p the predictions at z (problem row
    order) where the step evaluated them (LM), else None."""
    if options.optimizer == "adam":
        return (*_adam_step(z, state, problem, options.learning_rate), None)
    if options.optimizer == "lbfgs":
        return (*_lbfgs_step(z, state, problem, options.max_step), None)
    return _lm_step(z, state, problem, options.max_step)


# ----------------------------------------------------------------------------------------------------
# checkpoints


def _problem_fingerprint(problem: Problem, options: FitOptions) -> str:
    h = hashlib.sha256()
    h.update(json.dumps({"names": problem.names, "specs": [dataclasses.astuple(s) for s in problem.specs],
                         "options": options.fingerprint(), "version": CHECKPOINT_VERSION},
                        sort_keys=True, default=str).encode())
    for a in (problem.measured_re, problem.measured_im, problem.sigma, problem.mode, problem.z0, problem.active):
        h.update(np.ascontiguousarray(np.asarray(a)).tobytes())
    for g in problem.groups:
        h.update(np.asarray(g.omega).tobytes() + np.asarray(g.amplitude).tobytes()
                 + np.asarray(g.row_amplitude).tobytes())
        h.update(repr((g.experiment, g.speed, g.columns)).encode())
    return h.hexdigest()


def _start_to_json(s: StartResult) -> dict:
    d = dataclasses.asdict(s)
    d["z_initial"] = [float(v) for v in s.z_initial]
    d["z"] = [float(v) for v in s.z]
    return d


def _start_from_json(d) -> StartResult:
    d = dict(d)
    d["z_initial"] = np.asarray(d["z_initial"], dtype=float)
    d["z"] = np.asarray(d["z"], dtype=float)
    return StartResult(**d)


def _save_checkpoint(path, fingerprint, start, iteration, z, state, counters, history, finished, fresh, active,
                     notes):
    leaves = jax.tree_util.tree_leaves(state)
    meta = {"version": CHECKPOINT_VERSION, "fingerprint": fingerprint, "start": start, "iteration": iteration,
            "fresh": bool(fresh), "active": [bool(a) for a in active], "notes": list(notes),
            "counters": counters, "history": history, "finished": [_start_to_json(s) for s in finished]}
    arrays = {f"state_{i}": np.asarray(leaf) for i, leaf in enumerate(leaves)}
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, meta=np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8), z=np.asarray(z), **arrays)


def _load_checkpoint(path, fingerprint, state_template):
    with np.load(path) as f:
        meta = json.loads(f["meta"].tobytes().decode())
        if meta.get("version") != CHECKPOINT_VERSION or meta.get("fingerprint") != fingerprint:
            raise CheckpointMismatch(
                f"checkpoint {path} was written for a different data set, parameter list or optimiser "
                "options; remove it or run without --resume")
        leaves, treedef = jax.tree_util.tree_flatten(state_template)
        new = []
        for i, leaf in enumerate(leaves):
            a = f[f"state_{i}"]
            new.append(jnp.asarray(a, dtype=jnp.asarray(leaf).dtype).reshape(jnp.shape(leaf)))
        state = jax.tree_util.tree_unflatten(treedef, new)
        z = np.array(f["z"])
    meta["finished"] = [_start_from_json(s) for s in meta["finished"]]
    return meta, z, state


# ----------------------------------------------------------------------------------------------------


def _screening_loss(options: FitOptions, problem: Problem) -> Callable:
    """z -> L(z) (float) through the compiled function the optimiser itself uses (no further compile for
    LM)."""
    if options.optimizer == "lm":
        return lambda z: 0.5 * float(jnp.sum(evaluate(jnp.asarray(z), problem)[1] ** 2))
    return lambda z: float(loss_and_grad(jnp.asarray(z), problem)[0])


def screened_points(problem: Problem, options: FitOptions) -> tuple[np.ndarray, np.ndarray]:
    """The screening candidates and their losses (module docstring, Starts): [m (starts - 1), p] points of a
    scrambled Halton sequence in the box z0 +- 3 spread, and L at each (inf where not finite).
    Checked by tests/test_calibration_fit.py::test_screened_starts_are_the_lowest_candidates."""
    z0 = np.asarray(problem.z0, dtype=float)
    n = int(options.screen_per_start) * (options.starts - 1)
    if n == 0:
        return np.zeros((0, z0.size)), np.zeros(0)
    u = qmc.Halton(d=z0.size, scramble=True, seed=options.seed).random(n)
    pts = z0 + 3.0 * options.spread * (2.0 * u - 1.0)
    f = _screening_loss(options, problem)
    losses = np.array([f(z) for z in pts])
    return pts, np.where(np.isfinite(losses), losses, np.inf)


def start_points(problem: Problem, options: FitOptions) -> tuple[np.ndarray, np.ndarray]:
    """([starts, p] unconstrained start vectors, the screened candidates' losses) (module docstring,
    Starts)."""
    z0 = np.asarray(problem.z0, dtype=float)
    if options.screen_per_start > 0 and options.starts > 1:
        pts, losses = screened_points(problem, options)
        best = np.argsort(losses, kind="stable")[: options.starts - 1]
        return np.concatenate([z0[None], pts[best]]), losses
    rng = np.random.default_rng(options.seed)
    pts = [z0]
    for _ in range(options.starts - 1):
        pts.append(z0 + options.spread * rng.standard_normal(z0.shape))
    return np.stack(pts), np.zeros(0)


def _stopped_rows(options: FitOptions, z, problem: Problem, p=None) -> np.ndarray:
    """bool [n], in the problem's row order: the rows of every model condition with a prediction that is not
    finite at z. p: the predictions at z in that order if the step has them; else evaluated (through the
    optimiser's compiled function for LM, the predictions' own otherwise)."""
    if p is None:
        p = predict(problem, z, reuse_fit_graph=options.optimizer == "lm")[np.asarray(problem.order)]
    p = np.asarray(p)
    cond = problem.condition_index()
    return np.isin(cond, np.unique(cond[~np.isfinite(p)]))


def _count(problem: Problem, rows) -> str:
    """'N conditions (M rows: experiment omega = w rad/s, A = a m; ...)' for a bool row mask (problem order;
    the amplitude only where the model runs at each row's own)."""
    ids = np.unique(problem.condition_index()[rows])
    every = problem.condition_names()
    names = [every[i] for i in ids]
    n, m = ids.size, int(np.sum(rows))
    return f"{n} condition{'s' if n != 1 else ''} ({m} row{'s' if m != 1 else ''}: {'; '.join(names)})"


def best_start(starts: list) -> StartResult:
    """The result of a multi-start fit among StartResults with finite losses: of those that leave out the
    fewest rows (module docstring, Conditions that stop), the lowest final loss, or, where that start did not
    converge, the lowest converged start within SAME_MINIMUM_RTOL * max(L, 1) of it (module docstring,
    Starts). Checked by tests/test_calibration_fit.py::test_best_start_prefers_a_converged_start_at_the_same_minimum."""
    fewest = min(len(s.left_out) for s in starts)
    starts = [s for s in starts if len(s.left_out) == fewest]
    best = min(starts, key=lambda s: s.loss)
    if best.converged:
        return best
    same = [s for s in starts if s.converged and s.loss - best.loss <= SAME_MINIMUM_RTOL * max(best.loss, 1.0)]
    return min(same, key=lambda s: s.loss) if same else best


def fit(problem: Problem, options: FitOptions = FitOptions(), callback: Callable | None = None) -> FitResult:
    """Minimise L(z) = chi^2/2 from every start; return the best.

    callback(info) is called after every iteration with a dict (start, iteration, loss, grad_norm, z);
    it may raise to stop the fit (KeyboardInterrupt writes a checkpoint first, if enabled).
    """
    t0 = time.perf_counter()
    if options.ftol is None:
        options = dataclasses.replace(options, ftol=default_ftol(problem))
    zs, screen_losses = start_points(problem, options)
    lm = options.optimizer == "lm"
    ck = options.checkpoint
    fp = _problem_fingerprint(problem, options) if ck else ""
    given = np.asarray(problem.active, dtype=bool)  # rows the caller put in the loss
    finished: list[StartResult] = []

    def fresh_snap(start):
        return {"start": start, "it": 0, "z": None, "state": None, "counters": {"small": 0, "prev": None},
                "history": {"loss": [], "grad": [], "decrement": []}, "active": given.copy(), "notes": []}

    # `snap` is the consistent state between iterations: (start, iteration, z, optimiser state, counters,
    # history, rows in the loss, notes); z None means "begin this start afresh".
    snap = fresh_snap(0)
    if ck and options.resume and os.path.exists(ck):
        template = _init_state(options, jnp.asarray(zs[0]), problem)
        meta, z_ck, state = _load_checkpoint(ck, fp, template)
        finished = meta["finished"]
        snap = {"start": meta["start"], "it": meta["iteration"], "z": None if meta["fresh"] else jnp.asarray(z_ck),
                "state": None if meta["fresh"] else state, "counters": meta["counters"],
                "history": meta["history"], "active": np.asarray(meta["active"], dtype=bool),
                "notes": meta["notes"]}

    def save():
        if ck:
            fresh = snap["z"] is None
            z_ = jnp.asarray(zs[min(snap["start"], options.starts - 1)]) if fresh else snap["z"]
            st = _init_state(options, z_, problem) if fresh else snap["state"]
            _save_checkpoint(ck, fp, snap["start"], snap["it"], z_, st, snap["counters"], snap["history"],
                             finished, fresh, snap["active"], snap["notes"])

    def restart(it, z, active, history, notes):
        """The same start begun again at z (a fresh optimiser state) on the rows `active`."""
        pr = problem.with_active(active)
        return dict(snap, it=it + 1, z=jnp.asarray(z), state=_init_state(options, jnp.asarray(z), pr),
                    counters={"small": 0, "prev": None}, history=history, active=active, notes=notes)

    try:
        while snap["start"] < options.starts:
            start = snap["start"]
            if snap["z"] is None:
                z0 = jnp.asarray(zs[start])
                snap = dict(fresh_snap(start), z=z0, state=_init_state(options, z0, problem))
            reason, converged = f"reached max_iter = {options.max_iter}", False
            while True:
                it, z, state = snap["it"], snap["z"], snap["state"]
                active, notes = snap["active"], list(snap["notes"])
                pr = problem.with_active(active) if not np.array_equal(active, given) else problem
                counters = dict(snap["counters"])
                history = {k: list(v) for k, v in snap["history"].items()}
                z_new, state_new, value, grad, p_eval = _step(options, z, state, pr)
                z_rep = _current(options, z, state_new)
                value, gnorm = float(value), float(jnp.max(jnp.abs(grad)))
                history["loss"].append(value)
                history["grad"].append(gnorm)
                history["decrement"].append(float(state_new.decrement) if lm else float("nan"))
                if not np.isfinite(value) or not np.isfinite(gnorm):
                    reason = f"loss or gradient is not finite at iteration {it}: check the bounds and the data"
                    if options.leave_out_stopped and it < options.max_iter:
                        stopped = _stopped_rows(options, z, pr, p_eval) & active
                        if stopped.any() and (active & ~stopped).any():
                            notes.append(f"iteration {it}: {_count(pr, stopped)} left out, their predictions "
                                         "not finite here; the start begun again on the other rows")
                            snap = restart(it, z, active & ~stopped, history, notes)
                            continue
                    break
                rejected = lm and not bool(state_new.accepted)
                left = given & ~active
                if lm and not rejected and left.any() and it < options.max_iter and options.leave_out_stopped:
                    # an accepted LM point (z, now the current one) where left-out conditions run: their
                    # predictions come from this evaluation (every condition is simulated, the mask only
                    # zeroes residuals); the restart evaluates z once more with them in the loss
                    back = left & ~_stopped_rows(options, z, pr, p_eval)
                    if back.any():
                        notes.append(f"iteration {it}: {_count(pr, back)} run here and were taken back (an "
                                     "accepted point), the start going on from this point")
                        snap = restart(it, z, active | back, history, notes)
                        continue
                if gnorm <= options.gtol:
                    reason, converged = f"gradient norm {gnorm:.3g} <= gtol {options.gtol:g}", True
                    break
                prev = counters["prev"]
                if lm:
                    # the current point's Gauss-Newton decrement: no step from here can lower the loss by more
                    # than ftol * max(L, 1) according to the model -- converged without another evaluation
                    dec = float(state_new.decrement)
                    if dec <= options.ftol * max(value, 1.0):
                        reason = (f"the Gauss-Newton model predicts a further loss decrease of only {dec:.3g} "
                                  f"<= ftol*max(L, 1) (gradient norm {gnorm:.3g}"
                                  + (", after a rejected Levenberg-Marquardt step)" if rejected else ")"))
                        converged = True
                        break
                if lm and rejected and options.se_tol > 0:
                    # the noise floor: a rejected step, and the whole Gauss-Newton step that remains at the
                    # current point moves no parameter by more than se_tol of its standard error
                    remaining = float(np.sqrt(2.0 * max(dec, 0.0)))
                    if remaining <= options.se_tol:
                        reason = (f"at the loss's noise floor: a Levenberg-Marquardt step was rejected and the "
                                  f"Gauss-Newton step that remains moves the parameters by at most {remaining:.3g} "
                                  f"standard errors <= se_tol {options.se_tol:g} (gradient norm {gnorm:.3g})")
                        converged = True
                        break
                if lm and options.xtol > 0:
                    # the next trial step is negligible (MNT Algorithm 3.16): after rejections the damping has
                    # shrunk it below what the model's evaluation noise can resolve
                    step, zn = float(state_new.step), float(jnp.linalg.norm(z_rep))
                    if step <= options.xtol * (zn + options.xtol):
                        reason = (f"the next Levenberg-Marquardt step {step:.3g} <= xtol*(|z| + xtol), xtol "
                                  f"{options.xtol:g} (gradient norm {gnorm:.3g}"
                                  + (", after a rejected step)" if rejected else ")"))
                        converged = True
                        break
                if rejected:
                    # an LM trial step was rejected (lam grows): no loss change, and not a sign of convergence
                    counters = {"small": counters["small"], "prev": prev,
                                "rejected": counters.get("rejected", 0) + 1}
                    if counters["rejected"] >= LM_MAX_REJECTIONS:
                        reason = (f"{LM_MAX_REJECTIONS} consecutive rejected Levenberg-Marquardt steps "
                                  f"(stalled at gradient norm {gnorm:.3g})")
                        converged = gnorm <= 1e3 * options.gtol
                        break
                else:
                    small = prev is not None and abs(prev - value) <= options.ftol * max(value, 1.0)
                    counters = {"small": counters["small"] + 1 if small else 0, "prev": value, "rejected": 0}
                if counters["small"] >= options.patience:
                    reason = f"loss change <= ftol {options.ftol:g} for {options.patience} iterations"
                    converged = True
                    break
                if it >= options.max_iter:
                    break
                snap = dict(snap, it=it + 1, z=z_new, state=state_new, counters=counters, history=history)
                if callback is not None:
                    callback({"start": start, "iteration": it + 1, "loss": value, "grad_norm": gnorm,
                              "z": np.asarray(z_new)})
                if ck and (it + 1) % options.checkpoint_every == 0:
                    save()
            left = given & ~active
            if converged and left.any() and it < options.max_iter:
                # converged without some conditions: those that run at this point are taken back
                back = left & ~_stopped_rows(options, z_rep, pr)
                if back.any():
                    notes.append(f"iteration {it}: converged without {_count(pr, left)}; {_count(pr, back)} "
                                 "run here and were taken back, the start going on from this point")
                    snap = restart(it, z_rep, active | back, history, notes)
                    continue
            if left.any():
                notes.append(f"{_count(pr, left)} left out at the end: their predictions are not finite at the "
                             "start's final point")
            finished.append(StartResult(z_initial=np.asarray(zs[start]), z=np.asarray(z_rep, dtype=float),
                                        loss=value, grad_norm=gnorm, iterations=it, converged=converged,
                                        reason=reason, loss_history=history["loss"],
                                        grad_history=history["grad"], decrement_history=history["decrement"],
                                        left_out=sorted(int(i) for i in np.asarray(problem.order)[left]),
                                        notes=notes))
            snap = fresh_snap(start + 1)
            save()
    except KeyboardInterrupt:
        save()
        raise
    ok = [s for s in finished if np.isfinite(s.loss)]
    if not ok:
        raise NonFiniteLoss("every start ended with a non-finite loss: " + "; ".join(s.reason for s in finished),
                            finished)
    best = best_start(ok)
    return FitResult(names=problem.names, values=problem.physical(best.z), z=best.z, loss=best.loss, best=best,
                     starts=finished, wall_time=time.perf_counter() - t0, options=options,
                     screen_losses=[float(v) for v in screen_losses])
