"""Time-domain simulation to a periodic steady state (docs/design.md 3.1-3.4, 3.9).

`simulate` integrates the nonlinear model y' = f(t, y; vessel, forcing) of jaxses.dynamics with diffrax
from the calm-water equilibrium and records whole encounter periods of the diagnostics; `simulate_direct`
does the same with the radiation memory as a direct convolution. Time t [s], the state as in
jaxses.dynamics (SI units).

Solver: `Settings.solver` = diffrax.Tsit5() (default: Tsitouras' explicit 5(4) Runge-Kutta pair with a PID
step-size controller) or diffrax.Kvaerno5() (an L-stable ESDIRK 5(4) method for stiff cases). The plenum
pressure time constants tau = (V/(kappa p) + dV/dp) / (dQ/dp) are about 0.5-3 s at full scale (HYDROSES)
against encounter periods of 1-20 s, so the explicit method is limited by accuracy, not stability;
at model scale (DUTSES) tau is a few ms against periods of 0.25-2 s: mildly stiff, the adaptive explicit
method then takes steps of order tau (it stays stable, just smaller steps). The implicit method needs
the Jacobian of the right-hand side, i.e. second derivatives through the stern-bag solve, which makes
it far slower to compile; it is offered for strongly stiff vessel definitions. The state is scaled to
O(1) (`state_scale`: deck height, fan pressures, fan flows, memory and water states by the force or
volume change of one unit) so that one rtol/atol pair controls all components.
The radiation memory uses the state-space realisation (auxiliary ODE states, adaptive steps). The direct
convolution over a stored velocity history needs a fixed step: `simulate_direct` advances a lax.scan
with a preallocated history buffer and one Kvaerno3 step per time step; the two agree
(tests/test_radiation.py::test_direct_vs_state_space_convolution).

The stern-bag shape (9 scaled unknowns of an implicit Newton solve, docs/design.md 3.4) is carried along as
extra ODE states with its exact rate from the implicit function theorem (jaxses.dynamics.rhs_with_bag_guess),
so each right-hand side warm-starts the bag solve one step away from its solution and follows the
water-contact branch. `Settings.bag_iterations` caps the Newton iterations per right-hand side (default 16);
the solve stops once max|residual| <= 1e-12 (jaxses.seals.stern_bag), after 0-2 iterations almost everywhere
along a run. The cap matters where the bag's state is near-singular: where the water contact switches on or
off, and where the pocket under the web junction closes as the web goes slack (the web tension and the
pocket length then vary as the square root of the distance to the closure, and Newton's steps shrink);
tests/test_seals_stern_bag.py::test_warm_solves_cross_the_pocket_closure_within_the_simulators_cap checks
that the default cap converges there (the measurements behind it: benchmarks/README.md).
A terminating event stops a run whose cushion pressure falls below zero (gauge: below ambient,
`Run.pressure_below_ambient`), whose wet deck at the bow seal's attachment comes within 1 % of the finger
length of the water (the bow ploughs into the wave; the finger seal model needs its attachment above the
water, and beyond it the run's step size collapsed: `Run.bow_deck_wet`) or whose state stops being finite
(`Run.left_physics` alone), a second one a run whose stern bag leaves its model (e.g. the wet deck at the bag
reaching the water, `Run.left_bag_model`); `describe_failures` names the reason (jaxses.seals.STATUS_MESSAGES)
and the time (tests/test_simulate.py::test_large_waves_leave_physics_in_words, test_bag_stop_names_the_reason,
test_pressure_and_divergence_stops_are_told_apart). Where the bag's warm-started solve fails at the stop, the
bag is solved once more there by continuation from the calm equilibrium's shape: a shape away from the run's
is another branch of the quasi-static membrane, so the shape the run followed has folded (`STATUS_FOLD`: the
bag would snap through, which a model without membrane inertia cannot follow; docs/design.md 3.4.4); where the
step size collapses first (the shape's rate grows without bound near the fold) with the run's solve converging
and the second solve finding another shape, the failed integration is reported as one where the shape folds. A
run whose wet deck at the bag's forward attachment comes within 1 % of the membrane length of the water is
stopped there, the wet deck reaching it (status 4), whether the bag solve still converges (the front span then
lies flat on the water nearly to the deck, the bag's compliance vanishes and its pressure climbs steeply:
without the stop the step size collapses) or fails a step early.

Runs start from the calm-water equilibrium plus the linear model's steady state at t = 0 ("warm start",
jaxses.linear.linear_state), so the transient is small; `n_transient` periods are discarded and `n_periods`
whole encounter periods are recorded at `samples_per_period` points each. At small amplitude the run agrees
with the linear model (tests/test_simulate.py::test_small_amplitude_matches_linear_model).
"""

from __future__ import annotations

import math
import warnings
from typing import NamedTuple

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .dynamics import (
    I_PC,
    I_PS,
    Diagnostics,
    bow_seal_state,
    diagnostics,
    layout_of,
    rhs,
    rhs_with_bag_guess,
    seal_states,
    seal_water_own,
    water_line_memory,
)
from .equilibrium import Equilibrium, equilibrium, state_at_rest
from .linear import linear_state
from .seals import STATUS_FOLD, STATUS_MESSAGES, wet_deck_height

# The diffrax solvers and adjoints that `simulate` supports (Settings.solver, Settings.adjoint), by name.
SOLVERS = {"tsit5": diffrax.Tsit5, "kvaerno5": diffrax.Kvaerno5}
ADJOINTS = {"recursive": diffrax.RecursiveCheckpointAdjoint, "forward": diffrax.ForwardMode}


def _check_choice(field: str, value, allowed: dict):
    """ValueError naming Settings.<field> and the allowed diffrax classes unless value is an instance of one."""
    if isinstance(value, tuple(allowed.values())):
        return
    options = " or ".join(f"diffrax.{cls.__name__}()" for cls in allowed.values())
    named = isinstance(value, str) and value in allowed
    hint = f" (for {value!r}, pass diffrax.{allowed[value].__name__}())" if named else ""
    raise ValueError(f"Settings.{field} must be {options}, got {value!r}{hint}")


class Settings(eqx.Module):
    """Simulation settings, all static: Settings is hashable and equal settings hash equal, so a jitted
    function that takes them as a static argument compiles once per distinct value.

    n_transient, n_periods: encounter periods discarded / analysed; samples_per_period: output points per
    period; rtol, atol: step control on the scaled state; max_steps: solver step budget; warm_start: start
    from the linear steady state; solver: the diffrax solver of `simulate`, diffrax.Tsit5() (default) or
    diffrax.Kvaerno5() (module docstring); bag_iterations: most Newton iterations of the stern-bag solve per
    right-hand side, warm-started from the bag solution carried along the trajectory (see `simulate`);
    adjoint: how the solve is differentiated, diffrax.RecursiveCheckpointAdjoint() (default; reverse mode for
    jax.grad/vjp, with its `checkpoints`, None = diffrax's choice from max_steps) or diffrax.ForwardMode()
    (forward mode for jax.jvp/jacfwd: the tangents are integrated along the same steps). Both give the same
    forward run and the derivative of the same discrete solution; forward mode compiles far faster here
    (see benchmarks/bench_simulator.py) and costs about one tangent run per parameter. Any other solver or
    adjoint, a name such as "tsit5" included, is a ValueError naming the field and the allowed objects
    (SOLVERS, ADJOINTS). steps_per_period: None (default) for adaptive steps under rtol / atol (diffrax
    PIDController), or an integer n >= 1 for n constant steps per encounter period (rtol, atol then unused):
    a fixed discrete map, smooth in the parameters, whose forward-mode derivative central differences
    reproduce (tests/test_simulate.py::test_forward_mode_gradient_is_exact_along_fixed_steps). n must keep
    the step inside the solver's stability region for the stiffest mode (DUTSES: the bag's pressure mode,
    about -250 1/s, needs h < 3.5/250 s, more than about 130 steps a period at omega = 2 rad/s); a run
    beyond it blows up and stops on whatever it reaches first (p_c < 0, a non-finite state). Adaptive
    steps follow the solution's error only, so the tangents' own discretisation error is not controlled
    (docs/design.md 3.9). `simulate_direct` uses neither: it takes fixed Kvaerno3 steps."""

    n_transient: int = eqx.field(static=True, default=5)
    n_periods: int = eqx.field(static=True, default=30)
    samples_per_period: int = eqx.field(static=True, default=32)
    rtol: float = eqx.field(static=True, default=1e-5)
    atol: float = eqx.field(static=True, default=1e-7)
    max_steps: int = eqx.field(static=True, default=40_000)
    warm_start: bool = eqx.field(static=True, default=True)
    solver: diffrax.AbstractSolver = eqx.field(static=True, default=diffrax.Tsit5())
    bag_iterations: int = eqx.field(static=True, default=16)
    adjoint: diffrax.AbstractAdjoint = eqx.field(static=True, default=diffrax.RecursiveCheckpointAdjoint())
    steps_per_period: int | None = eqx.field(static=True, default=None)

    def __check_init__(self):
        _check_choice("solver", self.solver, SOLVERS)
        _check_choice("adjoint", self.adjoint, ADJOINTS)
        n = self.steps_per_period
        if n is not None:
            if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
                raise ValueError(f"Settings.steps_per_period must be None (adaptive steps) or an integer >= 1, "
                                 f"got {n!r}")
            need = int(n) * (self.n_transient + self.n_periods)
            if need > self.max_steps:
                raise ValueError(f"Settings.steps_per_period = {n} needs {need} steps for n_transient + n_periods "
                                 f"= {self.n_transient + self.n_periods} periods, more than max_steps = "
                                 f"{self.max_steps}: raise max_steps to at least {need}")


# Where a run's warm-started bag solve fails, a shape found by continuation from the calm equilibrium that
# differs from the run's last bag unknowns by more than this (scaled units: lengths / (L_f + L_a), tensions
# / (p_ref (L_f + L_a))) is another branch, not the one the run followed (`simulate`'s at_end).
_FOLD_DISTANCE = 0.05
# A run whose wet deck at the bag's forward attachment A comes less than this fraction of the membrane length
# L_f + L_a above the water is stopped there (the `left_bag_model` event of `simulate`, whether the bag solve
# converges or fails there) and reported as the wet deck reaching the water (status 4).
_WET_DECK_MARGIN = 0.01


class Run(eqx.Module):
    """A simulation: t (n,) [s] output times (whole periods after the transient); d: Diagnostics with a
    leading time axis; omega_e [rad/s]; status flags: solver_ok (the solver finished), finite (no NaN/inf in
    the outputs up to t_stop), min_pc [Pa] and t_min_pc [s] (lowest cushion pressure), bag_ok (the bag solve
    converged throughout), left_physics (the run was stopped by the terminating event: p_c < 0 or a
    non-finite state; then t_min_pc is the time it was stopped), left_bag_model (stopped because the stern
    bag left its model, e.g. the wet deck at the bag reached the water; t_min_pc is again the stop time),
    bag_status (why: an index into jaxses.seals.STATUS_MESSAGES, the bag's status at the stop, STATUS_FOLD
    where the shape the run followed has ended and another exists, also with solver_ok false where the step
    size collapsed as the shape neared its fold; 0 otherwise); bow_deck_wet (stopped by the
    first event because the wet deck at the bow seal's attachment reached the water: the bow ploughs in);
    pressure_below_ambient (stopped by the first event with the cushion pressure below ambient; left_physics
    without this or bow_deck_wet is a state that stopped being finite); t_stop [s]: where the integration
    ended (t1, an event, or a solver failure)."""

    t: jax.Array
    d: Diagnostics
    omega_e: jax.Array
    solver_ok: jax.Array
    finite: jax.Array
    min_pc: jax.Array
    t_min_pc: jax.Array
    bag_ok: jax.Array
    n_steps: jax.Array
    left_physics: jax.Array
    left_bag_model: jax.Array
    t_stop: jax.Array
    bag_status: jax.Array
    bow_deck_wet: jax.Array
    pressure_below_ambient: jax.Array


def state_scale(vessel, layout):
    """Nominal magnitudes of the state components (for step-size control on O(1) numbers)."""
    zd = vessel.cushion.deck_height
    L = vessel.cushion_length
    p0 = vessel.fan_cushion.pressure0
    q0 = vessel.fan_cushion.flow0
    parts = [zd, zd / L, zd, zd / L, p0, vessel.fan_bag.pressure0]
    if layout.fan_cushion_lag:
        parts.append(q0)
    if layout.fan_bag_lag:
        parts.append(vessel.fan_bag.flow0)
    scale = jnp.stack([jnp.asarray(x, float) for x in parts])
    if layout.n_rad:
        rad = vessel.hulls.radiation
        # A unit of a scaled memory state is a memory force of the weight, x ~ W / |C|, so the step
        # control allows the same force error through the memory states as through heave (a unit of
        # heave, the deck height, also moves forces of the order of W). A much smaller scale lets the
        # lightly damped memory modes near the table's top frequency (6.2 rad/s for HYDROSES) set the
        # step for no gain in accuracy (benchmarks/README.md, history).
        cnorm = jnp.max(jnp.abs(rad.ss_C), axis=0) + 1e-300
        x_scale = vessel.weight / cnorm
        if rad.n_integrators:
            # the C_inf integrators hold eta - eta_0 [m, rad]: the scales of heave and pitch
            x_scale = x_scale.at[-2:].set(jnp.stack([jnp.asarray(zd, float), jnp.asarray(zd / L, float)]))
        scale = jnp.concatenate([scale, x_scale])
    if layout.n_water:
        # A unit of a scaled water state changes the cushion volume by what a change of p0 in p_c does
        # to the air alone, (V_c / (kappa (p_a + p0))) p0: the same error through the water states as
        # through p_c (whose unit is p0). The seal-line elevation states (no volume output) change the
        # elevation at a seal line by at most the deck height z_d per unit, as heave's unit does.
        env, water = vessel.environment, vessel.cushion.water
        v_c = vessel.cushion_area * zd
        dv = v_c / (env.kappa * (env.p_atm + p0)) * p0
        by_volume = dv / (jnp.abs(water.ss_C) + 1e-300)
        by_edge = zd / (jnp.max(jnp.abs(water.edge_C), axis=0) + 1e-300)
        scale = jnp.concatenate([scale, jnp.minimum(by_volume, by_edge)])
    if layout.n_coupling:
        scale = jnp.concatenate([scale, _coupling_scale(vessel)])
    return scale


def _coupling_scale(vessel):
    """Nominal magnitudes of the hull-cushion coupling's states (docs/design.md 3.2.3): its deviations those
    of heave, pitch and p_c; a fitted state's unit changes the air volume by at most what p0 in p_c does to
    the air alone (as the water's states), a seal line's elevation by at most z_d and the hull force by at
    most the weight (the moment by W L)."""
    model = vessel.cushion.hull_coupling
    env = vessel.environment
    zd, L, p0 = vessel.cushion.deck_height, vessel.cushion_length, vessel.fan_cushion.pressure0
    dv = vessel.cushion_area * zd / (env.kappa * (env.p_atm + p0)) * p0
    W = vessel.weight
    limits = jnp.stack([dv, W, W * L, zd, zd])
    by_p = jnp.min(limits[:, None] / (jnp.abs(model.pressure_C) + 1e-300), axis=0)
    by_m = jnp.min(limits[jnp.array([0, 3, 4]), None] / (jnp.abs(model.motion_C) + 1e-300), axis=0)
    dev = jnp.stack([jnp.asarray(zd, float), jnp.asarray(zd / L, float), jnp.asarray(p0, float)])
    return jnp.concatenate([dev, by_p, by_m])


def initial_state(vessel, forcing, eq, layout, warm_start=True):
    """The state a run starts from: the calm equilibrium (held motions in captive mode) plus, with
    warm_start, the linear steady state at t = 0 (jaxses.linear.linear_state by central differences,
    state-space radiation), scaled down so that |p_hat| <= 0.5 p."""
    y0 = state_at_rest(vessel, eq.eta, eq.p, layout)
    if forcing.mode != "free":
        y0 = y0.at[0].set(forcing.hold[0]).at[1].set(forcing.hold[1])
    if warm_start:
        # the linear steady state by central differences of the right-hand side (jaxses.linear.linear_state:
        # forward mode would put second derivatives through the bag solve into the simulation's graph)
        _, y_hat, _ = linear_state(vessel, forcing, eq, difference_scale=state_scale(vessel, layout))
        # In steep waves the linear response can exceed the physical range (|p_hat| > p): the warm start
        # is then scaled down so the run starts inside it, and the transient periods do the rest.
        ratio = jnp.max(jnp.abs(y_hat[jnp.array([I_PC, I_PS])]) / jnp.abs(eq.p))
        y0 = y0 + jnp.real(y_hat) * jnp.minimum(1.0, 0.5 / jnp.maximum(ratio, 1e-300))
    return y0


def initial_bag_solution(vessel, forcing, eq: Equilibrium, y0, stages: int = 4,
                         iterations: int = Settings().bag_iterations, t=0.0):
    """(u, converged): the stern-bag solution (scaled unknowns) at the state y0 at time t [s] (the run's
    start, t = 0; `simulate` also calls it at a stop, to tell a fold of the bag's shape from a failed solve).

    Continuation from the calm-water equilibrium, whose bag solution `eq.bag_solution` is known: in
    `stages` equal steps s = 1/stages ... 1 the displacement, the pressures, the wave amplitude and the
    dynamic water's seal-line memory (`jaxses.dynamics.water_line_memory`) go linearly from their
    equilibrium values (calm water) to those of y0, and each step runs `iterations`
    warm-started Newton iterations (jaxses.seals.stern_bag.stern_bag_response(guess=, iterations=)) from
    the previous step's solution. One traced bag solve in a lax.fori_loop: far cheaper to compile than the
    from-scratch solve (geometric guess + continuation in water height + final Newton), with the same
    solution; a single warm solve from the equilibrium is not enough in steep waves (DUTSES kA = 0.10 at
    omega = 2.32 rad/s then converges elsewhere). No derivative flows through it: u only seeds the bag
    solves of the run (see `simulate`)."""
    nodiff = lambda tree: jax.tree.map(lambda x: jax.lax.stop_gradient(x) if eqx.is_array(x) else x, tree)  # noqa: E731
    vessel, forcing, y0 = nodiff(vessel), nodiff(forcing), nodiff(y0)
    q1, _ = forcing.motion(t, y0)
    p1 = y0[jnp.array([I_PC, I_PS])]
    q_eq, p_eq, u_eq = nodiff((eq.eta, eq.p, eq.bag_solution))
    wave = forcing.wave
    layout = layout_of(vessel)
    m1 = water_line_memory(vessel, layout, y0, forcing, t)
    m_eq = water_line_memory(vessel, layout, state_at_rest(vessel, q_eq, p_eq, layout))

    def stage(i, carry):
        u, _ = carry
        s = i / stages
        wave_s = eqx.tree_at(lambda w: w.amplitude, wave, s * wave.amplitude)
        m_s = None if m1 is None else m_eq + s * (m1 - m_eq)
        bag = seal_states(vessel, q_eq + s * (q1 - q_eq), p_eq + s * (p1 - p_eq), t, wave_s, u, iterations,
                          m_s)[1]
        return bag.solution, bag.converged

    return jax.lax.fori_loop(1, stages + 1, stage, (u_eq, jnp.asarray(False)))


def simulate(vessel, forcing, eq: Equilibrium | None = None, settings: Settings = Settings()) -> Run:
    """Integrate the nonlinear model under `forcing` (jaxses.dynamics.make_forcing) with diffrax."""
    eq = equilibrium(vessel) if eq is None else eq
    layout = layout_of(vessel)
    args = (vessel, layout, forcing)
    w = forcing.omega_e
    T = 2 * jnp.pi / w
    # The solve runs in encounter periods s = t/T_e, so its interval, first step and output times are
    # Python numbers whatever omega is: diffrax's checks of them resolve while tracing, and the compiled
    # graph has no host callback (which would keep it out of JAX's persistent compilation cache).
    spp = settings.samples_per_period
    s_out = settings.n_transient + np.arange(settings.n_periods * spp) / spp
    s1 = float(settings.n_transient + settings.n_periods)
    ts = T * jnp.asarray(s_out)
    scale = state_scale(vessel, layout)
    y0 = initial_state(vessel, forcing, eq, layout, settings.warm_start)
    n = layout.size
    # The stern-bag unknowns u ride along as 9 extra states: du/dt = du*/dt + (u* - u)/tau, where u* is
    # the bag solution warm-started from u (at most settings.bag_iterations Newton steps) and du*/dt its exact
    # rate (implicit function theorem). The relaxation (tau = 1/omega_e) removes integration drift, so
    # u stays within one step of u*: the bag solve is cheap and follows the contact branch. u only
    # seeds the solve (no derivative flows through it), so the physics does not depend on it; its
    # scale (1e3 per unit) keeps it out of the step-size control.
    u0, _ = initial_bag_solution(vessel, forcing, eq, y0, iterations=settings.bag_iterations)
    u_scale = 1e3 * (1.0 + jnp.abs(jax.lax.stop_gradient(u0)))
    tau = 1.0 / w
    its = settings.bag_iterations

    def f(s, z, args):
        # dz/ds = T dz/dt
        y, u = z[:n] * scale, z[n:] * u_scale
        dy, du_star, u_star = rhs_with_bag_guess(s * T, y, args, u, its)
        return T * jnp.concatenate([dy / scale, (du_star + (u_star - u) / tau) / u_scale])

    def save(s, z, args):
        return diagnostics(s * T, z[:n] * scale, args, z[n:] * u_scale, its)

    bow_margin = _WET_DECK_MARGIN * vessel.bow_seal.length
    bag_margin = _WET_DECK_MARGIN * (vessel.stern_seal.length_front + vessel.stern_seal.length_aft)

    def left_physics(s, z, args, **kwargs):
        # Terminating event: the cushion pressure falls below ambient (the seals collapse), the wet deck at
        # the bow seal's attachment comes within _WET_DECK_MARGIN of the plate length of the water (the bow
        # ploughs into the wave: the finger seal model needs its attachment above the water), or the state
        # stops being finite; the run ends there instead of grinding on, and the reason is reported.
        y = z[:n] * scale
        return (y[I_PC] < 0.0) | (bow_deck_at(s * T, z) < bow_margin) | jnp.any(~jnp.isfinite(z))

    def left_bag_model(s, z, args, **kwargs):
        # Terminating event: the stern bag leaves its model at an accepted step (docs/design.md 3.4;
        # jaxses.seals.STATUS_MESSAGES), or the wet deck at its forward attachment A comes within
        # _WET_DECK_MARGIN of the membrane length of the water: the front span then lies flat on the water
        # all but its last millimetres, the bag's compliance vanishes and the run would otherwise grind to a
        # step-size collapse with the bag squeezed to many times its pressure (the deck slamming).
        bag = bag_at(s * T, z)
        return ~bag.converged | (wet_deck_height(bag) < bag_margin)

    def seal_inputs(t, z):
        # what the seals see at (t, z): the state y, the displacement q and the seal lines' water memory
        y = z[:n] * scale
        return y, forcing.motion(t, y)[0], water_line_memory(vessel, layout, y, forcing, t)

    def bow_deck_at(t, z):
        # the bow seal attachment's height above its water line [m] (no bag solve: the first event's check)
        y, q, mem = seal_inputs(t, z)
        own = seal_water_own(vessel, y[I_PC], mem)
        return bow_seal_state(vessel, q, y[I_PC], t, forcing.wave, own[0]).attachment_height

    def bag_at(t, z):
        y, q, mem = seal_inputs(t, z)
        return seal_states(vessel, q, y[jnp.array([I_PC, I_PS])], t, forcing.wave, z[n:] * u_scale, its, mem)[1]

    def at_end(s, z, args):
        # The state at the final time (the event time when a terminating event fires): _EndState.
        # Where the warm-started solve fails, a solve by continuation from the calm equilibrium's shape
        # (initial_bag_solution at the stop) tells why: if it finds a shape away from the one the run
        # followed, that shape's branch has ended (a fold of the quasi-static membrane: STATUS_FOLD);
        # otherwise the solve itself failed (status 1). Where the solve still converges and that second
        # solve finds another shape, the run's shape is about to fold (its rate du*/dt grows without bound
        # at the fold, which no step size follows): STATUS_FOLD too, which `simulate` reports only where the
        # integration failed (a converged run's end has no status).
        # The wet deck at A within _WET_DECK_MARGIN of the water, with a converged or a failed solve, is the
        # wet deck reaching it (status 4): the bag's contact has run forward onto A (a failed solve: a step
        # early).
        bag = bag_at(s * T, z)
        y = z[:n] * scale
        u_alt, alt_ok = initial_bag_solution(vessel, forcing, eq, y, iterations=its, t=s * T)
        away = jnp.max(jnp.abs(u_alt - z[n:] * u_scale)) > _FOLD_DISTANCE
        deck = wet_deck_height(bag)
        status = jnp.where((bag.status <= 1) & alt_ok & away, STATUS_FOLD, bag.status)
        status = jnp.where((bag.status <= 1) & (deck < bag_margin), 4, status)
        return _EndState(t=s * T, bag_status=status.astype(jnp.float64), bow_deck=bow_deck_at(s * T, z),
                         p_c=y[I_PC])

    z0 = jnp.concatenate([y0 / scale, u0 / u_scale])
    with warnings.catch_warnings():
        # The state is real; the complex leaves of args are constant tables (hull excitation, water
        # compliance, the forced motion's amplitude) that are only read, never integrated, so diffrax's
        # warning about complex states does not apply.
        warnings.filterwarnings("ignore", message="Complex dtype support in Diffrax", category=UserWarning)
        sol = _solve(f, settings, s1, z0, args, s_out, save, at_end, left_physics, left_bag_model)
    event = sol.result == diffrax.RESULTS.event_occurred
    ok = sol.result == diffrax.RESULTS.successful
    bag_event = event & sol.event_mask[1]
    physics_event = event & sol.event_mask[0]
    end = jax.tree_util.tree_map(lambda x: x[0], sol.ys[1])
    # the bag's status: of the event that stopped the run, or STATUS_FOLD where the integration failed
    # approaching a fold of the bag's shape (at_end), else 0
    failed_at_fold = ~(ok | event) & (end.bag_status == STATUS_FOLD)
    bag_status = jnp.where(bag_event | failed_at_fold, end.bag_status, 0.0)
    return _make_run(ts, sol.ys[0], w, ok | event, sol.stats["num_steps"], physics_event,
                     bag_event, end.t, bag_status.astype(jnp.int32),
                     physics_event & (end.bow_deck < bow_margin), physics_event & (end.p_c < 0.0))


class _EndState(NamedTuple):
    """`simulate`'s record of the state where the integration ended: t [s]; bag_status (a float: diffrax
    fills its output buffers with inf before the save, which an integer cannot hold); bow_deck [m], the bow
    seal attachment's height above its water line; p_c [Pa]."""

    t: jax.Array
    bag_status: jax.Array
    bow_deck: jax.Array
    p_c: jax.Array


def _solve(f, settings, s1, z0, args, s_out, save, at_end, left_physics, left_bag_model):
    """diffrax.diffeqsolve of the scaled system dz/ds = f(s, z) in encounter periods s = t/T_e from 0 to s1
    (`simulate`); s1, the first step (1/samples_per_period, or every step: 1/steps_per_period) and the
    output times s_out are Python/NumPy numbers, so nothing in the solve's set-up is checked at run time."""
    if settings.steps_per_period is None:
        dt0 = 1.0 / settings.samples_per_period
        # dtmin (1e-10 of a period, not forced): a run whose right-hand side stops being finite fails
        # fast with dt_min_reached instead of shrinking its step until max_steps; small enough for the steps
        # of 1e-6 s a HYDROSES run at rtol 1e-8 takes where the bag's front span meets the water in steep
        # waves (kA 0.15, omega 0.6 rad/s: at 1e-7 of a period it stopped there, short of the wet deck).
        controller = diffrax.PIDController(rtol=settings.rtol, atol=settings.atol, dtmin=1e-10, force_dtmin=False)
    else:
        dt0 = 1.0 / settings.steps_per_period
        controller = diffrax.ConstantStepSize()
    return diffrax.diffeqsolve(
        diffrax.ODETerm(f), settings.solver, 0.0, s1, dt0, z0, args,
        # the recorded outputs, and the final time and bag status
        saveat=diffrax.SaveAt(subs=[diffrax.SubSaveAt(ts=s_out, fn=save), diffrax.SubSaveAt(t1=True, fn=at_end)]),
        stepsize_controller=controller,
        max_steps=settings.max_steps, throw=False, event=diffrax.Event((left_physics, left_bag_model)),
        adjoint=settings.adjoint,
    )


def _make_run(ts, d: Diagnostics, w, ok, n_steps, event=False, bag_event=False, t_end=None, bag_status=0,
              bow_deck_wet=False, pressure_below_ambient=False) -> Run:
    pc = d.p[..., 0]
    t_end = jnp.asarray(ts[-1] if t_end is None else t_end)
    # After a terminating event or a failed integration the outputs beyond the stop time t_end are not
    # filled (diffrax writes inf there): they are not recorded signals, so they neither count as a divergence
    # nor enter the minimum pressure, and the time reported is t_end (a fixed-step run ends at the last output).
    recorded = ts <= t_end * (1 + 1e-12)
    floats = [x for x in jax.tree_util.tree_leaves(d) if jnp.issubdtype(x.dtype, jnp.floating)]
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(x) | ~recorded.reshape(recorded.shape + (1,) * (x.ndim - 1)))
                                for x in floats]))
    valid = jnp.isfinite(pc)
    i_min = jnp.argmin(jnp.where(valid, pc, jnp.inf))
    min_pc = jnp.where(event, jnp.minimum(pc[i_min], -0.0) - 1e-12, pc[i_min])
    stopped = event | bag_event
    return Run(t=ts, d=d, omega_e=w, solver_ok=ok, finite=finite | stopped, min_pc=min_pc,
               t_min_pc=jnp.where(stopped, t_end, ts[i_min]),
               bag_ok=jnp.all(d.bag_converged | ~valid) & ~bag_event, n_steps=n_steps,
               left_physics=jnp.asarray(event), left_bag_model=jnp.asarray(bag_event), t_stop=t_end,
               bag_status=jnp.asarray(bag_status, dtype=jnp.int32), bow_deck_wet=jnp.asarray(bow_deck_wet),
               pressure_below_ambient=jnp.asarray(pressure_below_ambient))


def simulate_direct(vessel, forcing, eq: Equilibrium | None = None, settings: Settings = Settings(),
                    steps_per_period: int | None = None) -> Run:
    """Fixed-step run with the radiation memory as a direct convolution over the stored velocity history.

    Needs concrete (Python) frequencies: the step is dt = T_e / steps_per_period and the kernel is
    resampled to that step (linear interpolation of K(t)). Each step: F_mem(t_n) from the history
    (trapezoid rule, held over the step), one Kvaerno3 step of the remaining ODE, push v(t_{n+1}).
    """
    from .radiation import memory_force_direct, push_velocity

    eq = equilibrium(vessel) if eq is None else eq
    rad = vessel.hulls.radiation
    if rad is None:
        raise ValueError("simulate_direct needs hull radiation coefficients (vessel hydro is 'none')")
    from .linear import strip_state_space

    spp = settings.samples_per_period
    steps_per_period = steps_per_period or 8 * spp
    if steps_per_period % spp:
        raise ValueError("steps_per_period must be a multiple of settings.samples_per_period")
    w = float(forcing.omega_e)
    T = 2 * math.pi / w
    dt = T / steps_per_period
    t_kernel = rad.kernel_dt * np.arange(rad.n_kernel)
    n_k = int(math.floor(t_kernel[-1] / dt)) + 1
    tk = dt * np.arange(n_k)
    K = jnp.stack([jnp.stack([jnp.interp(tk, t_kernel, rad.kernel[:, i, j]) for j in range(2)], -1)
                   for i in range(2)], -2)

    full_layout = layout_of(vessel)
    y_full = initial_state(vessel, forcing, eq, full_layout, settings.warm_start)
    stripped = strip_state_space(vessel)
    layout = layout_of(stripped)
    # the stripped state: everything but the radiation memory states (the water states stay)
    y0 = jnp.concatenate([y_full[:full_layout.i_rad], full_layout.water_states(y_full)])
    scale = state_scale(stripped, layout)
    # the implicit stages solved by a chord iteration 1000 times tighter than the adaptive runs' step
    # control (rtol, atol on the scaled state): outside diffeqsolve no controller lends it tolerances
    solver = diffrax.Kvaerno3(root_finder=diffrax.VeryChord(rtol=1e-3 * settings.rtol, atol=1e-3 * settings.atol))
    model = (stripped, layout, forcing)
    # the term's args are the step's memory force (held over the step)
    term = diffrax.ODETerm(lambda t, z, f_mem: rhs(t, z * scale, model, memory_force=f_mem) / scale)
    n_steps = (settings.n_transient + settings.n_periods) * steps_per_period
    # Warm start of the history: the linear steady velocity for t <= 0.
    _, y_hat, _ = linear_state(vessel, forcing, eq)
    if forcing.mode == "free":
        v_hat = y_hat[jnp.array([2, 3])]
    else:
        v_hat = 1j * w * forcing.motion_hat
    hist0 = jnp.real(v_hat[None, :] * jnp.exp(-1j * w * jnp.asarray(tk))[:, None]) if settings.warm_start else \
        jnp.zeros((n_k, 2))

    def velocity(t, y):
        return forcing.motion(t, y)[1]

    eta_0 = eq.eta if forcing.mode == "free" else forcing.hold

    def step(carry, n):
        z, hist = carry
        t0 = n * dt
        # memory (trapezoid convolution) times the damping scale, plus the forward-speed restoring
        # C_inf (eta - eta_0) (radiation.radiation_force_state_space), eta_0 the position the state-space
        # integrators refer to: the equilibrium when free, else the hold
        f_mem = (vessel.hulls.damping_scale * memory_force_direct(K, hist, dt)
                 + rad.C_inf @ (forcing.motion(t0, z * scale)[0] - eta_0))
        state = solver.init(term, t0, t0 + dt, z, f_mem)
        z1, _, _, _, res = solver.step(term, t0, t0 + dt, z, f_mem, state, made_jump=False)
        hist = push_velocity(hist, velocity(t0 + dt, z1 * scale))
        return (z1, hist), (z1, f_mem)

    (_, _), (zs, fms) = jax.lax.scan(step, (y0 / scale, hist0), jnp.arange(n_steps))
    # outputs at every (steps_per_period / spp)-th step of the analysed periods
    stride = steps_per_period // spp
    first = settings.n_transient * steps_per_period
    idx = first - 1 + stride * jnp.arange(settings.n_periods * spp)  # zs[n] is the state at (n + 1) dt
    ts = (idx + 1) * dt
    zs_out = zs[idx]
    fm_out = fms[jnp.minimum(idx + 1, n_steps - 1)]

    def diag(t, z, fm):
        return diagnostics(t, z * scale, model, memory_force=fm)

    d = jax.vmap(diag)(ts, zs_out, fm_out)
    return _make_run(ts, d, jnp.asarray(w), jnp.asarray(True), jnp.asarray(n_steps))


class PhysicsError(RuntimeError):
    """A simulation left the model's physical range (said in words, with the time and the quantity)."""


def describe_failures(run: Run, label: str = "") -> list[str]:
    """Python-side: the reasons a (possibly batched) run is not a valid periodic steady state."""
    msgs = []
    flat = jax.tree_util.tree_map(lambda x: np.asarray(x).reshape(-1, *np.shape(x)[np.ndim(run.solver_ok):]), run)
    for i in range(flat.solver_ok.shape[0]):
        tag = f"{label}[{i}]" if flat.solver_ok.shape[0] > 1 else label
        if not flat.solver_ok[i]:
            where = (" where the bag's shape folds: another shape exists there, away from the one the run "
                     "followed, which changes ever faster as it nears its end (the bag would snap through to the "
                     "other, driven by the membrane's inertia, which the quasi-static bag model neglects)"
                     if flat.bag_status[i] == STATUS_FOLD else "")
            msgs.append(f"{tag}: the time integration failed at t = {flat.t_stop[i]:.4g} s (step-size collapse "
                        f"or step budget exhausted after {int(flat.n_steps[i])} steps){where}")
        if not flat.finite[i]:
            msgs.append(f"{tag}: the solution diverged (NaN or inf in the recorded signals)")
        if flat.left_bag_model[i]:
            msgs.append(f"{tag}: the stern bag left the bag model's range at t = {flat.t_min_pc[i]:.4g} s: "
                        f"{STATUS_MESSAGES[int(flat.bag_status[i])]}; the run was stopped there")
        elif flat.left_physics[i] and flat.bow_deck_wet[i]:
            msgs.append(f"{tag}: the wet deck at the bow seal's attachment reached the water at t = "
                        f"{flat.t_min_pc[i]:.4g} s (the bow ploughs into the wave, outside the finger seal "
                        "model); the run was stopped there")
        elif flat.left_physics[i] and flat.pressure_below_ambient[i]:
            msgs.append(f"{tag}: the cushion pressure fell below ambient at t = {flat.t_min_pc[i]:.4g} s (the seals "
                        "collapse, outside the model's physical range); the run was stopped there")
        elif flat.left_physics[i]:
            msgs.append(f"{tag}: the state stopped being finite at t = {flat.t_min_pc[i]:.4g} s (the solution "
                        "diverged); the run was stopped there")
        elif flat.min_pc[i] <= 0:
            msgs.append(f"{tag}: cushion pressure fell to {flat.min_pc[i]:.4g} Pa at t = {flat.t_min_pc[i]:.4g} s: "
                        "below ambient the seals collapse and the model leaves its physical range")
        if not flat.bag_ok[i] and not flat.left_bag_model[i]:
            msgs.append(f"{tag}: the stern-bag shape solve did not converge during the run")
    return msgs


def valid(run: Run):
    """Boolean (batch-shaped): the run is a valid periodic steady state (describe_failures gives no reason)."""
    return (run.solver_ok & run.finite & ~run.left_physics & ~run.left_bag_model & run.bag_ok
            & (run.min_pc > 0))


def check_run(run: Run, label: str = "run") -> Run:
    """Raise PhysicsError listing every failure; return the run unchanged otherwise."""
    msgs = describe_failures(run, label)
    if msgs:
        raise PhysicsError("; ".join(msgs[:10]) + (f" (and {len(msgs) - 10} more)" if len(msgs) > 10 else ""))
    return run
