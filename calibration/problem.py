"""The calibration problem: tank data + vessel + model -> weighted residuals, loss and its gradient.

The model is any function with the signature of `jaxses.response`,

    model(vessel, omega, amplitude[, settings]) -> Response

for ONE regular-wave condition (wave frequency omega [rad/s], amplitude A [m]; the experiment is the static
field vessel.experiment), returning an object whose fields are the first-harmonic complex amplitudes
(a(t) = Re{a exp(+i omega_e t)}, phase referenced to the incident crest at x = 0) and real mean values named
in `calibration.tankdata.QUANTITIES`, plus the wave number k [rad/m].

What a model declares about itself it declares as a `ForwardModel` (a callable record: the response function
and two flags); a plain function is a model with both flags off.

Rows are grouped by (experiment, speed); within a group the model is mapped over the distinct (omega, A)
conditions (`jaxses.sweep.map_runs`: vmapped on an accelerator, one after another on a CPU, where vmapped
simulations gain nothing and their batched LAPACK calls can deadlock), each response is computed once and
every row picks its quantity from it. A model whose
output is linear in the amplitude (`ForwardModel.linear_in_amplitude`, as the linear frequency-domain
model `calibration.models.LINEAR_MODEL`) is evaluated once per distinct omega at A = 1
and scaled by each row's A: a test matrix of n levels then costs one model evaluation per frequency. For row i with
measurement m_i, standard deviation sigma_i and model prediction p_i(x) (normalised as the quantity says,
e.g. heave_rao = heave / A), the residual pair is

    with a phase:        r_i = (Re(p_i - m_i) / sigma_i,  Im(p_i - m_i) / sigma_i),  m_i = value e^{i phase}
    amplitude only:      r_i = ((|p_i| - value_i) / sigma_i,  0)
    mean quantity:       r_i = ((p_i - value_i) / sigma_i,   0)

and the loss is L(z) = 1/2 sum r^2 = chi^2 / 2 with x = x(z) the transformed parameters
(`calibration.parameters`). `loss_and_grad` is ONE jit-compiled function of z over the whole data set.

Rows left out: `Problem.active` marks the rows in the loss (all, from `make_problem`); a left-out row's
residual pair is zero whatever the model gives there (NaN included, and so its Jacobian rows), and it is
not counted in `Problem.n_residuals`. The mask is an array of fixed shape, so leaving rows out or taking
them back (`Problem.without_rows`, `Problem.with_active`; what `calibration.fit` does with a test condition
whose simulation stops) compiles nothing new. `conditions_of` names the test conditions of data rows.

Derivatives through the nonlinear simulation are taken in forward mode: the simulator's default model
(`default_model`, `ForwardModel.forward_mode`) runs with `Settings.adjoint = diffrax.ForwardMode()`
(`make_problem` sets it), one tangent per
fitted parameter, which compiles in far less time and memory than reverse mode through the adaptive
solve and is what the residual Jacobian of Levenberg-Marquardt needs (`evaluate`), with step-control
tolerances of at most FORWARD_MODE_RTOL / FORWARD_MODE_ATOL (the tangents' own error is not controlled). For
such a problem `loss` is given a custom reverse rule, dL/dz = J^T r with J from the same forward pass, so the optax
optimisers and `loss_and_grad` work unchanged (tests/test_calibration_fit.py,
tests/test_calibration_jaxses.py).
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable
from typing import Any

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

import jaxses
from jaxses.sweep import map_runs
from jaxses.waves import wavenumber

from .parameters import ParameterSpec, get_parameter, make_specs, set_parameters, to_physical, to_unconstrained
from .tankdata import QUANTITIES, TankData

__all__ = ["Problem", "make_problem", "residuals", "loss", "loss_and_grad", "residual_jacobian", "predict",
           "frequency_range", "default_model", "group_vessel", "forward_mode", "nonfinite_conditions",
           "conditions_of", "ForwardModel"]


FORWARD_MODE_RTOL = 1e-8
FORWARD_MODE_ATOL = 1e-10
"""The simulator's step-control tolerances for a fit in forward mode (`make_problem` tightens looser ones to
these): diffrax controls the steps on the solution alone, so the tangents' error is uncontrolled. At the
jaxses default rtol 1e-5 the forward-mode Jacobian of DUTSES captive at omega = 2 rad/s, A = 0.01 m was 80
times the central differences (1.2 against 105.7 in a bag-pressure row, every parameter's column wrong by
0.7-10 relative), and a fit of the nonlinear set stopped on that; at 1e-8 / 1e-10 the columns agree to
7e-6 - 2.3e-4 (h = 1e-3 and 3e-4 in z). tests/test_calibration_jaxses.py::
test_nonlinear_jacobian_equals_central_differences; docs/design.md 3.9 (forward-mode accuracy) measures the
tangents' error against rtol and with constant steps."""


@dataclasses.dataclass(frozen=True)
class ForwardModel:
    """A calibration model with what it declares about itself (module docstring). response(vessel, omega, A
    [, settings[, aux]]) -> Response for one condition; calling the record calls it. forward_mode: the model
    is a simulation differentiated in forward mode (`make_problem` sets Settings.adjoint =
    diffrax.ForwardMode(), and the loss's reverse rule is J^T r from the forward pass); linear_in_amplitude:
    the output is linear in A, so it is evaluated once per frequency at A = 1 and scaled. Hashable (a static
    field of `Problem`). A plain function passed as a model is ForwardModel(function). Checked by
    tests/test_calibration_fit.py::test_forward_model_declares_what_plain_functions_do_not."""

    response: Callable
    forward_mode: bool = False
    linear_in_amplitude: bool = False

    def __call__(self, *args):
        return self.response(*args)


def _simulated_response(vessel, omega, amplitude, settings, eq):
    return jaxses.response(vessel, omega, amplitude, settings, eq=eq)


def default_model():
    """(model, prepare) for the jaxses simulator: model(vessel, omega, A, settings, eq) = jaxses.response with
    the calm-water equilibrium eq = prepare(vessel) = jaxses.equilibrium(vessel) solved ONCE per group (outside
    the map over conditions) instead of once per condition; a `ForwardModel` in forward mode."""
    return ForwardModel(_simulated_response, forward_mode=True), jaxses.equilibrium


def _env(vessel, name, default):
    try:
        return float(get_parameter(vessel, f"environment.{name}"))
    except (KeyError, TypeError):
        return default


def _depth(vessel):
    env = getattr(vessel, "environment", None)
    return float(getattr(env, "depth", math.inf)) if env is not None else math.inf


def frequency_range(vessel) -> tuple[float, float]:
    """Range of wave frequencies omega [rad/s] accepted in tank data for this vessel.

    If the vessel provides `frequency_range()` that is used. Otherwise wave lengths lambda in
    [L_c / 10, 100 L_c] (L_c the cushion length, 1 m if the vessel has none): shorter waves are below the
    seal and station resolution, longer ones quasi-static; omega = sqrt(2 pi g / lambda) (deep water).
    (The hull coefficient table of a vessel is not used as a limit: jaxses extends it beyond its last
    frequency, and at forward speed the encounter frequency exceeds the wave frequency.)
    DUTSES (L_c = 3.0 m): 0.45-14.3 rad/s; HYDROSES (L_c = 144 m): 0.065-2.07 rad/s.
    """
    if hasattr(vessel, "frequency_range"):
        lo, hi = vessel.frequency_range()
        return float(lo), float(hi)
    try:
        length = float(vessel.cushion_length)
    except Exception:  # noqa: BLE001 - stand-in vessels without a cushion
        length = 1.0
    g = _env(vessel, "g", 9.81)
    return math.sqrt(2 * math.pi * g / (100 * length)), math.sqrt(2 * math.pi * g / (0.1 * length))


class _Group(eqx.Module):
    """Rows with one (experiment, speed): conditions omega_c, amplitude_c [n_c] (amplitude 1 for a model
    linear in the amplitude), and per row the condition index, the column in the group's quantity table,
    the wave amplitude A [m], normalisation code and residual kind. linear_in_amplitude: the model output
    at the condition is scaled by the row's A."""

    omega: jax.Array
    amplitude: jax.Array
    row_condition: jax.Array
    row_column: jax.Array
    row_amplitude: jax.Array
    experiment: str = eqx.field(static=True)
    speed: float = eqx.field(static=True)
    columns: tuple = eqx.field(static=True)  # Response attribute per column
    row_norm: tuple = eqx.field(static=True)  # normalisation code per row ('none', 'A', 'kA', ...)
    linear_in_amplitude: bool = eqx.field(static=True, default=False)


class Problem(eqx.Module):
    """Everything the loss needs, as a pytree: base vessel, parameter specs (static), model (static),
    groups, and per row (in the order of `rows`, a permutation of the data rows): measured real and
    imaginary parts, sigma, mode (0 complex, 1 amplitude only, 2 mean) and active (the row is in the loss;
    module docstring, Rows left out)."""

    vessel: Any
    groups: tuple
    measured_re: jax.Array
    measured_im: jax.Array
    sigma: jax.Array
    mode: jax.Array
    order: jax.Array  # order[j] = data row of the j-th residual pair
    z0: jax.Array
    active: jax.Array  # bool [n]: the j-th residual pair is in the loss
    specs: tuple = eqx.field(static=True)
    model: Callable = eqx.field(static=True)
    prepare: Callable | None = eqx.field(static=True, default=None)
    settings: Any = None

    @property
    def names(self):
        return [s.name for s in self.specs]

    @property
    def n_rows(self):
        return int(self.sigma.shape[0])

    @property
    def n_residuals(self):
        """Number of informative real residual components of the rows in the loss: 2 per row with a phase,
        1 per other row."""
        return int(np.sum(np.where(np.asarray(self.mode) == 0, 2, 1) * np.asarray(self.active)))

    def with_active(self, active) -> Problem:
        """The same problem with the rows in the loss given by `active` (bool [n], in the problem's row
        order); nothing is recompiled (module docstring, Rows left out)."""
        active = jnp.asarray(active, dtype=bool)
        if active.shape != self.active.shape:
            raise ValueError(f"active must have one entry per data row ({self.active.shape[0]}), got shape "
                             f"{active.shape}")
        return eqx.tree_at(lambda p: p.active, self, active)

    def without_rows(self, rows) -> Problem:
        """The problem with the data rows `rows` (indices into its TankData) left out of the loss as well."""
        out = np.isin(np.asarray(self.order), np.asarray(list(rows), dtype=int))
        return self.with_active(np.asarray(self.active) & ~out)

    def condition_index(self) -> np.ndarray:
        """[n] int, in the problem's row order: one number per model condition (group and (omega, A)), the
        same for every row that one simulation answers; `condition_names` in the same numbering."""
        out, offset = [], 0
        for g in self.groups:
            out.append(np.asarray(g.row_condition) + offset)
            offset += int(np.asarray(g.omega).shape[0])
        return np.concatenate(out) if out else np.zeros(0, dtype=int)

    def condition_names(self) -> list[str]:
        """'experiment omega = w rad/s, A = a m' per model condition, numbered as `condition_index` (without
        the amplitude where the model runs at A = 1 and scales by each row's)."""
        return [f"{g.experiment} omega = {w:g} rad/s" + ("" if g.linear_in_amplitude else f", A = {a:g} m")
                for g in self.groups for w, a in zip(np.asarray(g.omega), np.asarray(g.amplitude))]

    def physical(self, z) -> dict:
        """{name: value} (floats) for an unconstrained vector z."""
        x = np.asarray(to_physical(self.specs, jnp.asarray(z)))
        return {s.name: float(v) for s, v in zip(self.specs, x)}

    def unconstrained(self, values) -> np.ndarray:
        return to_unconstrained(self.specs, values)

    def vessel_at(self, z):
        """The vessel with the fitted parameters x(z)."""
        x = to_physical(self.specs, jnp.asarray(z))
        return set_parameters(self.vessel, {s.name: x[i] for i, s in enumerate(self.specs)})


def make_problem(data: TankData, vessel, params, *, model: Callable | None = None, settings=None,
                 prepare: Callable | None = None, use_phase: bool = True,
                 initial: dict | None = None) -> Problem:
    """Build the Problem.

    params: names or 'NAME=LO:HI' strings or ParameterSpecs (calibration.parameters). model: a
    `ForwardModel` or a function model(vessel, omega, A[, settings]) -> Response; or, with prepare given,
    model(vessel, omega, A, settings, prepare(vessel)) where prepare runs once per (experiment, speed)
    group. Default: jaxses.response with prepare = jaxses.equilibrium (`default_model`). use_phase False
    fits amplitudes only even where phases were measured. initial: start values {name: x} (default: the
    vessel's values).
    """
    if model is None:
        model, prepare = default_model()
    if not isinstance(model, ForwardModel):
        if not callable(model):
            raise ValueError(f"model must be a ForwardModel or a function; got {model!r}")
        model = ForwardModel(model)
    if model.forward_mode:  # the simulator: differentiated in forward mode (module docstring)
        settings = settings or jaxses.Settings()
        settings = dataclasses.replace(settings, adjoint=diffrax.ForwardMode(),
                                       rtol=min(settings.rtol, FORWARD_MODE_RTOL),
                                       atol=min(settings.atol, FORWARD_MODE_ATOL))
    if initial:
        names = {p.name if isinstance(p, ParameterSpec) else p.split("=", 1)[0].strip() for p in params}
        unknown = set(initial) - names
        if unknown:
            raise ValueError(f"initial values for parameters that are not fitted: {sorted(unknown)}")
        vessel = set_parameters(vessel, {k: float(v) for k, v in initial.items()})
    specs = make_specs(vessel, params)
    z0 = to_unconstrained(specs, [float(get_parameter(vessel, s.name)) for s in specs])
    g, depth = _env(vessel, "g", 9.81), _depth(vessel)
    amp = np.array(data.amplitude, dtype=float)
    given_by_steepness = ~np.isfinite(amp)
    if np.any(given_by_steepness):  # A = kA / k, k from omega^2 = g k tanh(k h) (jaxses.waves.wavenumber)
        k = np.asarray(wavenumber(np.asarray(data.omega[given_by_steepness], dtype=float), depth, g), dtype=float)
        amp[given_by_steepness] = data.steepness[given_by_steepness] / k
    mode = np.where([QUANTITIES[q].kind == "mean" for q in data.quantity], 2,
                    np.where(np.isfinite(data.phase) & use_phase, 0, 1))
    phase = np.where(mode == 0, data.phase, 0.0)
    m_re = np.where(mode == 0, data.value * np.cos(phase), data.value)
    m_im = np.where(mode == 0, data.value * np.sin(phase), 0.0)

    linear = model.linear_in_amplitude
    if linear:
        mean_rows = np.nonzero(mode == 2)[0]
        if mean_rows.size:
            i = int(mean_rows[0])
            raise ValueError(f"row {i + 1}: quantity {str(data.quantity[i])!r} is a mean (second-order) quantity, but the "
                             "model is linear in the wave amplitude (first harmonics only): drop those rows or use "
                             "the nonlinear model")
    groups, order = [], []
    keys = sorted({(str(e), float(s)) for e, s in zip(data.experiment, data.speed)})
    for exp, speed in keys:
        rows = np.nonzero((data.experiment == exp) & (data.speed == speed))[0]
        conds, cond_index = {}, []
        for i in rows:
            key = (float(data.omega[i]), 1.0 if linear else float(amp[i]))
            cond_index.append(conds.setdefault(key, len(conds)))
        columns = tuple(sorted({QUANTITIES[data.quantity[i]].attribute for i in rows}))
        c = np.array(list(conds))
        groups.append(_Group(
            omega=jnp.asarray(c[:, 0]), amplitude=jnp.asarray(c[:, 1]),
            row_condition=jnp.asarray(cond_index, dtype=int),
            row_column=jnp.asarray([columns.index(QUANTITIES[data.quantity[i]].attribute) for i in rows],
                                   dtype=int),
            row_amplitude=jnp.asarray(amp[rows]),
            experiment=exp, speed=speed, columns=columns,
            row_norm=tuple(QUANTITIES[data.quantity[i]].normalisation for i in rows),
            linear_in_amplitude=linear))
        order.extend(rows.tolist())
    order = np.asarray(order, dtype=int)
    try:
        u0 = float(get_parameter(vessel, "speed"))
    except KeyError:
        u0 = None
    if u0 is not None and getattr(getattr(vessel, "hulls", None), "radiation", None) is not None:
        for _, speed in keys:
            if abs(speed - u0) > 0.01 * max(u0, 1e-9):
                warnings.warn(f"data at speed {speed:g} m/s but the vessel's hydrodynamic coefficients are for "
                              f"{u0:g} m/s; the rows are simulated at the data speed with those coefficients",
                              stacklevel=2)
    return Problem(vessel=vessel, groups=tuple(groups), measured_re=jnp.asarray(m_re[order]),
                   measured_im=jnp.asarray(m_im[order]), sigma=jnp.asarray(data.uncertainty[order]),
                   mode=jnp.asarray(mode[order]), order=jnp.asarray(order), z0=jnp.asarray(z0),
                   active=jnp.ones(order.shape[0], dtype=bool), specs=specs, model=model, prepare=prepare,
                   settings=settings)


def group_vessel(vessel, group):
    """The vessel a group's rows are simulated with: its experiment set to the group's and its speed to the
    group's speed [m/s] (the vessel itself where both already agree)."""
    v = vessel
    if getattr(v, "experiment", group.experiment) != group.experiment:
        v = dataclasses.replace(v, experiment=group.experiment)
    try:
        current = float(get_parameter(v, "speed"))
    except (KeyError, TypeError, jax.errors.ConcretizationTypeError):
        current = None
    if current is None or current != group.speed:
        v = set_parameters(v, {"speed": group.speed})
    return v


def _group_predictions(problem: Problem, vessel, group: _Group):
    """Complex predictions for the group's rows (normalised as each row's quantity says)."""
    v = group_vessel(vessel, group)
    settings = problem.settings
    aux = problem.prepare(v) if problem.prepare is not None else None

    def one(w, a):
        if problem.prepare is not None:
            r = problem.model(v, w, a, settings, aux)
        else:
            r = problem.model(v, w, a) if settings is None else problem.model(v, w, a, settings)
        cols = jnp.stack([jnp.asarray(getattr(r, c)).astype(complex) for c in group.columns])
        return cols, jnp.asarray(r.k, dtype=float)

    # the conditions as jaxses shares a device between runs (one at a time on a CPU: jaxses.sweep.map_runs)
    table, k = map_runs(lambda wa: one(*wa), (group.omega, group.amplitude))
    p = table[group.row_condition, group.row_column]
    a = group.row_amplitude
    if group.linear_in_amplitude:  # the model ran at A = 1
        p = p * a
    kk = k[group.row_condition]
    norms = []
    rho_g = None
    for j, code in enumerate(group.row_norm):
        if code == "none":
            norms.append(jnp.ones(()))
        elif code == "A":
            norms.append(a[j])
        elif code == "A2":
            norms.append(a[j] ** 2)
        elif code == "kA":
            norms.append(kk[j] * a[j])
        elif code == "rho_g_A":
            if rho_g is None:
                rho_g = get_parameter(vessel, "environment.rho_water") * get_parameter(vessel, "environment.g")
            norms.append(rho_g * a[j])
        else:  # pragma: no cover - QUANTITIES is closed
            raise ValueError(f"unknown normalisation {code!r}")
    return p / jnp.stack(norms)


def _predict_sorted(z, problem: Problem):
    vessel = problem.vessel_at(z)
    return jnp.concatenate([_group_predictions(problem, vessel, g) for g in problem.groups])


def _residuals_from(p, problem: Problem):
    re, im = jnp.real(p), jnp.imag(p)
    amp = jnp.sqrt(re**2 + im**2 + 1e-300)  # |p|, gradient-safe at p = 0
    r1 = jnp.where(problem.mode == 0, re - problem.measured_re,
                   jnp.where(problem.mode == 1, amp - problem.measured_re, re - problem.measured_re))
    r2 = jnp.where(problem.mode == 0, im - problem.measured_im, 0.0)
    r = jnp.concatenate([r1, r2]) / jnp.concatenate([problem.sigma, problem.sigma])
    # a left-out row's pair is zero, also where its prediction is NaN (a select: no NaN in the tangents)
    return jnp.where(jnp.concatenate([problem.active, problem.active]), r, 0.0)


def residuals(z, problem: Problem):
    """Weighted residual vector r(z) of length 2 n (module docstring; zeros pad the unused components)."""
    return _residuals_from(_predict_sorted(z, problem), problem)


def forward_mode(problem: Problem) -> bool:
    """Whether the problem's model is differentiated in forward mode only (its simulation settings name
    the forward adjoint, module docstring)."""
    return isinstance(getattr(problem.settings, "adjoint", None), diffrax.ForwardMode)


def loss(z, problem: Problem):
    """L(z) = 1/2 sum r(z)^2 (= chi^2 / 2, dimensionless); reverse-differentiable also for a forward-mode
    model (`forward_mode`: dL/dz = J^T r from one forward-mode pass)."""
    if forward_mode(problem):
        return _loss_forward_mode(z, problem)
    r = residuals(z, problem)
    return 0.5 * jnp.sum(r**2)


@eqx.filter_custom_vjp
def _loss_forward_mode(z, problem):
    r = residuals(z, problem)
    return 0.5 * jnp.sum(r**2)


@_loss_forward_mode.def_fwd
def _loss_forward_mode_fwd(perturbed, z, problem):
    jac, r = jax.jacfwd(lambda zz: (residuals(zz, problem),) * 2, has_aux=True)(z)
    return 0.5 * jnp.sum(r**2), jac.T @ r


@_loss_forward_mode.def_bwd
def _loss_forward_mode_bwd(grad_z, g, perturbed, z, problem):
    return g * grad_z


@eqx.filter_jit
def loss_and_grad(z, problem: Problem):
    """(L(z), dL/dz) over the whole data set: ONE jit-compiled function (reverse mode)."""
    return jax.value_and_grad(loss)(z, problem)


@eqx.filter_jit
def evaluate(z, problem: Problem):
    """(J, r, p): the residual Jacobian dr/dz [2n, p] (forward mode, p tangents through the model), the
    residuals r [2n] and the complex predictions p [n] (in the problem's row order) -- ONE compiled function
    that serves Levenberg-Marquardt, the Gauss-Newton uncertainty, predictions and plots, so the model is
    compiled once for all of them."""

    def f(zz):
        p = _predict_sorted(zz, problem)
        r = _residuals_from(p, problem)
        return r, (r, p)

    jac, (r, p) = jax.jacfwd(f, has_aux=True)(z)
    return jac, r, p


def residual_jacobian(z, problem: Problem):
    """dr/dz [2n, p] (see `evaluate`)."""
    return evaluate(jnp.asarray(z), problem)[0]


@eqx.filter_jit
def _predictions(z, problem: Problem):
    return _predict_sorted(z, problem)


def conditions_of(data, rows) -> list[dict]:
    """The test conditions of the data rows `rows` (indices into the TankData `data`): one dict per
    (experiment, omega, amplitude or steepness), sorted, with `rows`, how many of the given rows it has."""
    found = {}
    for i in rows:
        level = ("amplitude", float(data.amplitude[i])) if np.isfinite(data.amplitude[i]) else \
            ("steepness", float(data.steepness[i]))
        key = (str(data.experiment[i]), float(data.omega[i])) + level
        found[key] = found.get(key, 0) + 1
    return [{"experiment": e, "omega": w, by: a, "rows": n} for (e, w, by, a), n in sorted(found.items())]


def nonfinite_conditions(problem: Problem, data, z) -> list[dict]:
    """The test conditions of `data` (the TankData the problem was made from) whose model predictions are not
    finite at the unconstrained point z (`conditions_of`), evaluated through the fit's compiled function
    (`predict`). Checked by tests/test_calibration_cli.py::test_cli_names_the_conditions_of_a_nonfinite_loss."""
    return conditions_of(data, np.flatnonzero(~np.isfinite(predict(problem, z))))


def predict(problem: Problem, z, *, reuse_fit_graph: bool = True) -> np.ndarray:
    """Model predictions (complex, normalised like the data) in the ORIGINAL data-row order.
    reuse_fit_graph True: through `evaluate` (the function a fit compiles anyway, Jacobian included);
    False: the predictions alone (a smaller graph, cheaper when nothing is fitted, e.g. synthesis)."""
    z = jnp.asarray(z)
    p = np.asarray(evaluate(z, problem)[2] if reuse_fit_graph else _predictions(z, problem))
    out = np.empty_like(p)
    out[np.asarray(problem.order)] = p
    return out
