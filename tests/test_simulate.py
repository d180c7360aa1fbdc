"""Time-domain simulation (issue 2 items 8-12): consistency with the linear model at small amplitude,
physics checks in words, vmap == loop, gradients of simulated RAOs == finite differences."""

import dataclasses

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import pytest

import jaxses
from jaxses.dynamics import I_PC, I_PS, layout_of, make_forcing, seal_states
from jaxses.equilibrium import equilibrium
from jaxses.linear import linear_diagnostics
from jaxses.seals import STATUS_MESSAGES
from jaxses.simulate import PhysicsError, Settings, describe_failures, initial_bag_solution, initial_state, state_scale
from jaxses.sweep import response, response_grid
from jaxses.vessel import get_parameter, set_parameters
from jaxses.vessel_io import load_vessel

SETTINGS = Settings(n_transient=2, n_periods=4, samples_per_period=32, rtol=1e-8, atol=1e-10)


@pytest.fixture(scope="module")
def dutses():
    return load_vessel("DUTSES")


@pytest.fixture(scope="module")
def dutses_eq(dutses):
    return jax.jit(equilibrium)(dutses)


@pytest.fixture(scope="module")
def run_one(dutses, dutses_eq):
    return jax.jit(lambda w, a: response(dutses, w, a, SETTINGS, dutses_eq))


@pytest.fixture(scope="module")
def linear_one(dutses, dutses_eq):
    """The linear model's first harmonics, its state amplitude by central differences of the right-hand
    side (the simulator's warm start; equal to the forward-mode linear model within 1e-7 relative,
    tests/test_linear.py::test_difference_warm_start_equals_forward_mode, slow): a forward-mode Jacobian's
    graph, the file's largest compile before, is not needed for a check at 1 %."""
    scale = state_scale(dutses, layout_of(dutses))

    def f(w, a):
        fo = make_forcing(dutses, w, a, mode="captive", hold=dutses_eq.eta, bag_guess=dutses_eq.bag_solution)
        return linear_diagnostics(dutses, fo, dutses_eq, radiation="state_space", difference_scale=scale)[1]

    return jax.jit(f)


# omega = 3.0 is slow-marked to keep the default run under 15 minutes on 2 cores (its own run at rtol 1e-8
# takes about 100 s); 5.5 stays in the default run
@pytest.mark.parametrize("omega", [pytest.param(3.0, marks=pytest.mark.slow), 5.5])
def test_small_amplitude_matches_linear_model(run_one, linear_one, omega):
    A = 2e-5  # kA ~ 5e-5: far inside the linear range
    r = run_one(omega, A)
    lin = linear_one(omega, A)
    assert bool(r.solver_ok) and bool(r.finite)
    for nonlinear, linear in [(r.cushion_pressure, lin.p[0]), (r.bag_pressure, lin.p[1]),
                              (r.heave_force, lin.force_z), (r.pitch_moment, lin.moment_y)]:
        assert abs(nonlinear - linear) < 0.01 * abs(linear), (nonlinear, linear)
    assert float(r.steady_state_change) < 1e-3


def test_captive_added_resistance_is_second_order(run_one):
    """The mean added resistance of DUTSES captive (omega = 4 rad/s) is quadratic in the wave amplitude while
    the seals stay clear of the water (the bag's 0.7 mm calm clearance swings by 2.2 A, the bow's 3.5 mm by
    1.1 A): doubling A = 1e-4 m multiplies it by 4 within 0.5 % (measured: R_add/A^2 = 7360.81 and 7360.79
    N/m^2, ratio 3.99999). Both seals stay outside the gap smoothing's band (|h| < 0.125 mm), where the
    smoothed gap is exact (jaxses.air.smooth_gap), so this is the unsmoothed model's limit; a smoothing with a
    tail at every clearance fails it by a factor 2.4 (docs/design.md 3.3.1)."""
    r1 = run_one(4.0, 1e-4)
    r2 = run_one(4.0, 2e-4)
    for r in (r1, r2):
        assert bool(r.solver_ok & r.finite & r.bag_ok & ~r.left_physics & ~r.left_bag_model)
    ratio = float(r2.added_resistance) / float(r1.added_resistance)
    print("R_add/A^2", float(r1.added_resistance) / 1e-8, float(r2.added_resistance) / 4e-8, "ratio", ratio)
    assert float(r1.added_resistance) != 0.0
    assert ratio == pytest.approx(4.0, rel=5e-3)


def test_large_waves_leave_physics_in_words(run_one, dutses):
    r = run_one(4.0, 0.2)  # far beyond the model's range: the cushion pressure goes below ambient
    msgs = describe_failures(r, "A=0.2 m")
    assert bool(r.left_physics) and bool(r.pressure_below_ambient)  # at t = 0.03 s (measured)
    reasons = ("cushion pressure fell", "diverged", "integration failed", "left the model's physical range",
               "left the bag model's range")
    assert msgs and any(any(r in m for r in reasons) for m in msgs)
    assert any(" s " in m and "t = " in m for m in msgs), msgs  # the time is named
    with pytest.raises(PhysicsError, match="A=0.2 m"):
        jaxses.check_run(r, "A=0.2 m")


@pytest.mark.slow
def test_a_failed_integration_is_said_as_such_not_as_a_divergence(dutses, dutses_eq):
    """A run whose integration fails (here its step budget, 40 steps, runs out within the first period of
    6) ends at the last accepted step: describe_failures says the integration failed and when, and does
    not call the outputs diffrax leaves unfilled beyond that time (inf) a divergence of the solution.
    Slow: 50 s on 2 cores, a compile of its own (max_steps is static); the default run's 14 minutes are near
    their 15-minute limit."""
    from jaxses.linear import equilibrium_forcing
    from jaxses.simulate import simulate, valid

    settings = dataclasses.replace(SETTINGS, max_steps=40)
    forcing = equilibrium_forcing(dutses, dutses_eq, 4.0, 0.01)
    r = jax.jit(lambda f: simulate(dutses, f, dutses_eq, settings))(forcing)
    assert not bool(r.solver_ok) and not bool(valid(r))
    assert bool(r.finite) and float(r.t_stop) < float(r.t[-1])
    msgs = describe_failures(r, "short budget")
    assert any("the time integration failed at t = " in m and "after 40 steps" in m for m in msgs), msgs
    assert not any("diverged" in m for m in msgs), msgs


def test_bag_stop_names_the_reason(run_one):
    """A run stopped by the stern-bag event says why in words (jaxses.seals.STATUS_MESSAGES), with the time."""
    r = run_one(4.0, 2e-4)
    stopped = eqx.tree_at(lambda x: (x.left_bag_model, x.bag_status, x.t_min_pc), r,
                          (jnp.asarray(True), jnp.asarray(4, dtype=jnp.int32), jnp.asarray(1.25)))
    msgs = describe_failures(stopped, "case")
    assert any(STATUS_MESSAGES[4] in m and "t = 1.25 s" in m for m in msgs), msgs
    assert int(r.bag_status) == 0 and not describe_failures(r)


def test_bow_stop_names_the_reason(run_one):
    """A run stopped because the wet deck at the bow seal's attachment reached the water (Run.bow_deck_wet,
    set with the first event) says so in words, with the time, and is not a valid steady state."""
    from jaxses.simulate import valid

    r = run_one(4.0, 2e-4)
    stopped = eqx.tree_at(lambda x: (x.left_physics, x.bow_deck_wet, x.t_min_pc), r,
                          (jnp.asarray(True), jnp.asarray(True), jnp.asarray(0.75)))
    msgs = describe_failures(stopped, "case")
    assert msgs == ["case: the wet deck at the bow seal's attachment reached the water at t = 0.75 s (the bow "
                    "ploughs into the wave, outside the finger seal model); the run was stopped there"], msgs
    assert not bool(valid(stopped)) and bool(valid(r)) and not bool(r.bow_deck_wet)


def test_pressure_and_divergence_stops_are_told_apart(run_one):
    """The first event stops a run where the cushion pressure falls below ambient or the state stops being
    finite (besides the bow's wet deck): Run.pressure_below_ambient says which, and the words name that one
    alone, with the time."""
    r = run_one(4.0, 2e-4)
    below = eqx.tree_at(lambda x: (x.left_physics, x.pressure_below_ambient, x.t_min_pc), r,
                        (jnp.asarray(True), jnp.asarray(True), jnp.asarray(0.5)))
    assert describe_failures(below, "case") == [
        "case: the cushion pressure fell below ambient at t = 0.5 s (the seals collapse, outside the model's "
        "physical range); the run was stopped there"]
    diverged = eqx.tree_at(lambda x: (x.left_physics, x.t_min_pc), r, (jnp.asarray(True), jnp.asarray(0.5)))
    assert describe_failures(diverged, "case") == [
        "case: the state stopped being finite at t = 0.5 s (the solution diverged); the run was stopped there"]
    assert not bool(r.pressure_below_ambient)


def test_raos_refuses_bad_arguments(dutses):
    with pytest.raises(ValueError, match="omega"):
        jaxses.raos(dutses, [-1.0, 2.0], amplitude=[0.01])
    with pytest.raises(ValueError, match="breaking limit"):
        jaxses.raos(dutses, [6.0], steepness=[0.6])
    with pytest.raises(ValueError, match="exactly one"):
        jaxses.raos(dutses, [3.0])


@pytest.mark.slow
def test_gradient_of_simulated_pressure_rao_matches_finite_differences(dutses, dutses_eq):
    """jax.grad through diffrax (and the implicit seal and equilibrium solves) vs central differences."""

    def amp(x, name):
        v = set_parameters(dutses, {name: x})
        return jnp.abs(response(v, 4.0, 0.005, SETTINGS).cushion_pressure)

    for name in ["leakage.stern_coefficient", "fan_cushion.slope"]:
        f = jax.jit(lambda x: amp(x, name))
        x0 = float(get_parameter(dutses, name))
        g = float(jax.jit(jax.grad(lambda x: amp(x, name)))(x0))
        h = 1e-4 * abs(x0)
        fd = (float(f(x0 + h)) - float(f(x0 - h))) / (2 * h)
        assert g == pytest.approx(fd, rel=1e-5), (name, g, fd)


_GRADIENT_NAMES = ["leakage.stern_coefficient", "fan_cushion.slope"]


def _cushion_pressure_amplitude(vessel, settings, eq=None):
    """x -> |first harmonic of p_c| [Pa] of DUTSES captive at omega = 4 rad/s, A = 0.005 m, as a function of
    the parameters x (dict name -> value); the equilibrium re-solved for each x, or eq held."""
    return lambda x: jnp.abs(response(set_parameters(vessel, x), 4.0, 0.005, settings, eq).cushion_pressure)


def _central_differences(f, x0, name, relative_step):
    h = relative_step * abs(float(x0[name]))
    return (float(f({**x0, name: x0[name] + h})) - float(f({**x0, name: x0[name] - h}))) / (2 * h)


@pytest.mark.slow
def test_forward_mode_gradient_is_exact_along_fixed_steps(dutses, dutses_eq):
    """With constant steps (Settings.steps_per_period = 256, 1536 steps) the run is one fixed discrete map of
    the parameters, and jax.jacfwd (diffrax.ForwardMode) is its exact derivative: central differences of the
    same map with a step of 1e-4 of each parameter agree within 1e-7 relative. The equilibrium is held (its
    own derivative: tests/test_equilibrium.py::test_equilibrium_gradient_matches_finite_difference), so the
    map has no solver-tolerance noise: measured 5.3e-9 for the stern leakage coefficient (5.4e-7 at a step of
    1e-3, the differences' h^2 error) and 2.5e-10 for the fan slope; the bag solve's implicit derivative,
    the carried bag guess and the water states are on the way. With the equilibrium re-solved for each x
    the same comparison gives 1.3e-6 (its solves' tolerance seen through steps of 1e-4)."""
    x0 = {nm: get_parameter(dutses, nm) for nm in _GRADIENT_NAMES}
    fixed = Settings(n_transient=2, n_periods=4, samples_per_period=32, steps_per_period=256)
    forward = dataclasses.replace(fixed, adjoint=diffrax.ForwardMode())
    g = jax.jit(jax.jacfwd(_cushion_pressure_amplitude(dutses, forward, dutses_eq)))(x0)
    f = jax.jit(_cushion_pressure_amplitude(dutses, fixed, dutses_eq))
    for name in _GRADIENT_NAMES:
        fd = _central_differences(f, x0, name, 1e-4)
        print(name, float(g[name]), fd, float(g[name]) / fd - 1)
        assert float(g[name]) == pytest.approx(fd, rel=1e-7), (name, float(g[name]), fd)


@pytest.mark.slow
def test_forward_mode_gradient_matches_finite_differences(dutses):
    """Settings(adjoint=diffrax.ForwardMode()) (what the benchmark's gradient and the nonlinear fits use,
    at calibration.problem.FORWARD_MODE_RTOL 1e-8): the same forward run as the default adjoint, and
    jax.jacfwd over two parameters == central differences (step 1e-2 of each) within 1e-3.

    The bound is the tangents' own discretisation error: diffrax's step control follows the solution alone
    (the step size carries no derivative), and the sensitivity of p_c to the stern leakage coefficient is
    less smooth in time than the solution (docs/design.md 3.9: with dynamic water; not the gap smoothing).
    Measured (one process each): central differences converge to 5.32756 for the stern coefficient (rtol
    1e-10, steps 4e-2 ... 1e-3 of it within 1.5e-5); jax.jacfwd gives 5.32967 (+4.0e-4) at rtol 1e-8 and
    5.32786 (+5.6e-5) at 1e-10, jax.jvp alone 5.32683 (-1.4e-4) at 1e-8; for the fan slope jacfwd is 4.5e-5
    off at 1e-8 and 3e-7 at 1e-10. The derivative rules themselves are exact (the fixed-step test above)."""
    x0 = {nm: get_parameter(dutses, nm) for nm in _GRADIENT_NAMES}
    fwd_settings = dataclasses.replace(SETTINGS, adjoint=diffrax.ForwardMode())
    f = jax.jit(_cushion_pressure_amplitude(dutses, SETTINGS))
    assert float(jax.jit(_cushion_pressure_amplitude(dutses, fwd_settings))(x0)) == float(f(x0))
    g = jax.jit(jax.jacfwd(_cushion_pressure_amplitude(dutses, fwd_settings)))(x0)
    for name in _GRADIENT_NAMES:
        fd = _central_differences(f, x0, name, 1e-2)
        print(name, float(g[name]), fd, float(g[name]) / fd - 1)
        assert float(g[name]) == pytest.approx(fd, rel=1e-3), (name, float(g[name]), fd)


@pytest.mark.slow
@pytest.mark.parametrize("batch_size", ["all", None])
def test_vmap_sweep_equals_loop(dutses, dutses_eq, run_one, batch_size):
    """The sweep (every run vmapped, or one run at a time in frequency order, the CPU default) equals
    the loop of single runs; the frequencies are given out of order, so the sweep's sorting and
    un-sorting is exercised."""
    w = jnp.array([5.0, 3.0])
    a = jnp.array([0.01, 0.005])
    batched = response_grid(dutses, w, a, SETTINGS, batch_size=batch_size)
    for i in range(2):
        single = run_one(w[i], a[i])
        assert float(batched.omega[i]) == float(w[i])
        assert abs(batched.cushion_pressure[i] - single.cushion_pressure) < 1e-8 * abs(single.cushion_pressure)
        assert abs(batched.added_resistance[i] - single.added_resistance) < 1e-8 * abs(single.added_resistance) + 1e-12


_SHARDED = """
import jax, jax.numpy as jnp, numpy as np, jaxses
from jaxses.sweep import response_grid
from jaxses.simulate import Settings
assert jax.device_count() == 2
v = jaxses.load_vessel("DUTSES")
s = Settings(n_transient=2, n_periods=4, samples_per_period=16, rtol=1e-8, atol=1e-10)
w, a = jnp.array([5.0, 3.0, 4.0]), jnp.array([0.01, 0.005, 0.008])
sharded = response_grid(v, w, a, s)
loop = [response_grid(v, w[i:i + 1], a[i:i + 1], s, batch_size="all") for i in range(3)]
for i in range(3):
    assert float(sharded.omega[i]) == float(w[i])
    for f in ("heave_force", "cushion_pressure", "added_resistance"):
        x, y = complex(getattr(sharded, f)[i]), complex(getattr(loop[i], f)[0])
        assert abs(x - y) <= 1e-6 * abs(y) + 1e-12, (i, f, x, y)
print("OK")
"""


@pytest.mark.slow
def test_sweep_sharded_over_two_devices_equals_loop():
    """With two devices (CPU cores exposed as devices) the runs are dealt out over both (shard_map,
    padded to a multiple of 2) and come back in the caller's order, equal to single runs to 1e-6 at
    rtol 1e-8 (another compiled program may round differently and so take other steps; at rtol 1e-5 the
    added resistance differed by 1.3e-4)."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    out = subprocess.run([sys.executable, "-c", _SHARDED], env=env, capture_output=True, text=True, timeout=1500)
    assert out.returncode == 0 and "OK" in out.stdout, out.stderr[-3000:]


@pytest.mark.slow  # 87 s, mostly the from-scratch bag solve's compile; slow-marked for the 15-minute default run
def test_initial_bag_solution_equals_the_from_scratch_solve(dutses, dutses_eq):
    """The run's initial bag shape, continued from the calm equilibrium's bag solution (cheap to compile),
    is the from-scratch bag solve (geometric guess + continuation in water height) at the initial state:
    mild and steep waves; the steep case (omega = 2.32 rad/s, kA = 0.10) is one where a single warm solve
    from the equilibrium converges elsewhere."""
    eq, layout = dutses_eq, layout_of(dutses)

    def both(w, ka):
        a = ka / make_forcing(dutses, w, 1.0).wave.k
        fo = make_forcing(dutses, w, a, mode="captive", hold=eq.eta, bag_guess=eq.bag_solution)
        y0 = initial_state(dutses, fo, eq, layout)
        u, ok = initial_bag_solution(dutses, fo, eq, y0)
        scratch = seal_states(dutses, fo.motion(0.0, y0)[0], y0[jnp.array([I_PC, I_PS])], 0.0, fo.wave)[1]
        return u, ok, scratch.solution, scratch.converged

    u, ok, ref, ref_ok = jax.jit(jax.vmap(both))(jnp.array([5.0, 2.0 + 10.0 / 31.0]), jnp.array([0.01, 0.10]))
    assert bool(jnp.all(ok)) and bool(jnp.all(ref_ok))
    assert float(jnp.max(jnp.abs(u - ref) / (1.0 + jnp.abs(ref)))) < 1e-10


@pytest.mark.slow
def test_small_amplitude_matches_linear_model_with_dynamic_water():
    """DUTSES captive with the water under the cushion dynamic (docs/design.md 3.2.1): the time-domain run at
    A = 2e-5 m, omega = 5.5 rad/s equals the linear model (the same water states) within 1 % in cushion and
    bag pressure and heave force. Slow: a second simulation graph (a few minutes to compile)."""
    from jaxses.vessel_io import read_vessel_dict, vessel_from_dict

    d = read_vessel_dict("DUTSES")
    d["cushion"]["free_surface"] = "dynamic"
    vessel = vessel_from_dict(d, where="DUTSES (dynamic water)")
    eq = jax.jit(equilibrium)(vessel)
    omega, A = 5.5, 2e-5
    r = jax.jit(lambda w, a: response(vessel, w, a, SETTINGS, eq))(omega, A)
    fo = make_forcing(vessel, omega, A, mode="captive", hold=eq.eta, bag_guess=eq.bag_solution)
    lin = jax.jit(lambda f: linear_diagnostics(vessel, f, eq, radiation="state_space")[1])(fo)
    assert bool(r.solver_ok) and bool(r.finite)
    for nonlinear, linear in [(r.cushion_pressure, lin.p[0]), (r.bag_pressure, lin.p[1]),
                              (r.heave_force, lin.force_z)]:
        print(complex(nonlinear), complex(linear))
        assert abs(nonlinear - linear) < 0.01 * abs(linear), (nonlinear, linear)


# (vessel, [(omega [rad/s], wave amplitude [m])], compared first harmonics): conditions where the seals are in
# the water over 40-75 % of each period (the smoothing matters only there; measured for the study's
# conditions: HYDROSES kA 0.10 at 1.0 rad/s replaced its 0.8 rad/s, where the bow now ploughs in at 8.8 s, and
# its contact fraction was not measured)
_SMOOTHING_CASES = {
    "HYDROSES": ([(0.94, 0.05 * 9.81 / 0.94**2), (1.0, 0.10 * 9.81 / 1.0**2)],
                 ("heave", "pitch", "cushion_pressure", "bag_pressure")),
    "DUTSES": ([(2.0, 0.01), (5.0, 0.01)], ("heave_force", "pitch_moment", "cushion_pressure", "bag_pressure")),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(_SMOOTHING_CASES))
def test_gap_smoothing_is_converged_in_waves(name):
    """The shipped leakage.gap_smoothing eps (docs/design.md 3.3.1) against eps/4, full nonlinear model in
    waves where the seals touch the water: first harmonics within 0.05 %, mean cushion pressure and both
    added resistances (eq. 4 and eq. 6) within 0.2 %. Measured (rtol 1e-8): HYDROSES (eps = 5 mm) first
    harmonics within 0.0043 %, eq. 4 0.016 %; DUTSES (eps = 0.125 mm) first harmonics within 0.0023 %, mean
    p_c 0.0044 %, eq. 4 0.038 %, eq. 6 0.019 %. A softplus smoothing of the same widths fails it (its eps/4
    runs: DUTSES eq. 4 0.61 %, eq. 6 0.33 %; HYDROSES eq. 4 0.25 %). Slow: one vmapped simulation graph per
    vessel (60-120 s each on 2 cores)."""
    vessel = load_vessel(name)
    conditions, quantities = _SMOOTHING_CASES[name]
    eps0 = float(get_parameter(vessel, "leakage.gap_smoothing"))
    eps = jnp.asarray([eps0, eps0 / 4] * len(conditions))
    omega = jnp.asarray([w for w, _ in conditions for _ in range(2)])
    amplitude = jnp.asarray([a for _, a in conditions for _ in range(2)])

    # at rtol 1e-8: at the default 1e-5 the bag pressure's first harmonic at kA 0.10, 1.0 rad/s moved by 0.3 % or
    # 0.7 % between the same two runs vmapped in batches of 6 or 4 (the integration's own error, not eps's)
    settings = Settings(rtol=1e-8, atol=1e-10)

    def one(e, w, a):
        return response(set_parameters(vessel, {"leakage.gap_smoothing": e}), w, a, settings)

    r = jax.jit(jax.vmap(one))(eps, omega, amplitude)
    assert bool(jnp.all(r.solver_ok & r.finite & r.bag_ok & ~r.left_physics & ~r.left_bag_model))
    for q in quantities:
        a = jnp.abs(getattr(r, q))
        rel = jnp.abs(a[0::2] / a[1::2] - 1)
        print(name, q, "relative change eps -> eps/4:", rel)
        assert bool(jnp.all(rel < 5e-4)), (q, rel)
    for q in ("mean_cushion_pressure", "added_resistance", "added_resistance_seal_forces"):
        m = getattr(r, q)
        rel = jnp.abs(m[0::2] / m[1::2] - 1)
        print(name, q, "relative change eps -> eps/4:", rel)
        assert bool(jnp.all(rel < 2e-3)), (q, rel)


def test_settings_are_typed_hashable_and_checked():
    """Settings.solver and Settings.adjoint are diffrax objects. Settings is a static argument of jitted
    functions: equal Settings hash equal and reuse the compiled function (jax.jit and equinox's filter_jit,
    which the sweep uses), different ones do not. A name in place of an object, or a solver or adjoint that
    `simulate` does not support, is a ValueError naming the field and the allowed objects; so is a
    steps_per_period that is not a positive integer or needs more than max_steps. Runs no simulation."""
    a = Settings(solver=diffrax.Kvaerno5(), adjoint=diffrax.RecursiveCheckpointAdjoint(checkpoints=8))
    b = Settings(solver=diffrax.Kvaerno5(), adjoint=diffrax.RecursiveCheckpointAdjoint(checkpoints=8))
    assert a == b and hash(a) == hash(b)
    assert Settings() == Settings() and hash(Settings()) == hash(Settings())
    assert a != Settings(solver=diffrax.Kvaerno5()) and Settings() != Settings(adjoint=diffrax.ForwardMode())
    for jit in (lambda fn: jax.jit(fn, static_argnums=1), eqx.filter_jit):
        traced = []

        def fn(x, settings, traced=traced):
            traced.append(settings)
            return x * settings.n_periods

        f = jit(fn)
        f(jnp.asarray(1.0), a)
        f(jnp.asarray(1.0), b)
        assert len(traced) == 1
        f(jnp.asarray(1.0), Settings())
        assert len(traced) == 2
    with pytest.raises(ValueError, match=r"Settings.solver must be diffrax.Tsit5\(\) or diffrax.Kvaerno5\(\), "
                                         r"got 'tsit5' \(for 'tsit5', pass diffrax.Tsit5\(\)\)"):
        Settings(solver="tsit5")
    with pytest.raises(ValueError, match=r"Settings.solver must be .* got Dopri5\(\)"):
        Settings(solver=diffrax.Dopri5())
    with pytest.raises(ValueError, match=r"Settings.adjoint must be diffrax.RecursiveCheckpointAdjoint\(\) or "
                                         r"diffrax.ForwardMode\(\), got 'forward'"):
        Settings(adjoint="forward")
    with pytest.raises(ValueError, match="Settings.adjoint must be"):
        Settings(adjoint=diffrax.BacksolveAdjoint())
    assert Settings(steps_per_period=64) != Settings() and Settings(steps_per_period=64).steps_per_period == 64
    for bad in (0, -3, 2.5, True, "64"):
        with pytest.raises(ValueError, match=r"Settings.steps_per_period must be None \(adaptive steps\) or an "
                                             r"integer >= 1, got "):
            Settings(steps_per_period=bad)
    with pytest.raises(ValueError, match=r"Settings.steps_per_period = 2000 needs 70000 steps for n_transient \+ "
                                         r"n_periods = 35 periods, more than max_steps = 40000: raise max_steps"):
        Settings(steps_per_period=2000)


@pytest.mark.slow
def test_direct_convolution_equals_state_space():
    """`simulate_direct` (the radiation memory as a trapezoid convolution over the velocity history, fixed
    Kvaerno3 steps, docs/design.md 3.1.4) against `simulate` (the fitted state-space memory, adaptive
    Tsit5): HYDROSES free at 45 kn (forward-speed table, so the C_inf restoring too), omega = 0.61 rad/s,
    A = 0.01 m, first harmonics of heave, pitch and p_c within 1 %. Measured: 0.04 %, 0.45 %, 0.23 %. Slow:
    about 6 minutes (the direct run's scan compiles for 4-5 minutes on two shared cores)."""
    from jaxses.analysis import first_harmonic
    from jaxses.linear import equilibrium_forcing
    from jaxses.simulate import simulate, simulate_direct

    vessel = load_vessel("HYDROSES")
    eq = jax.jit(equilibrium)(vessel)
    settings = Settings(n_transient=3, n_periods=3)
    forcing = equilibrium_forcing(vessel, eq, 0.61, 0.01)
    state_space = jax.jit(lambda f: simulate(vessel, f, eq, settings))(forcing)
    direct = simulate_direct(vessel, forcing, eq, settings)
    assert bool(state_space.solver_ok) and bool(direct.finite)
    w = float(forcing.omega_e)
    for name, get in (("heave", lambda d: d.eta[:, 0]), ("pitch", lambda d: d.eta[:, 1]),
                      ("p_c", lambda d: d.p[:, 0])):
        a = complex(first_harmonic(state_space.t, get(state_space.d), w))
        b = complex(first_harmonic(direct.t, get(direct.d), w))
        print(name, a, b, abs(b - a) / abs(a))
        assert abs(b - a) < 0.01 * abs(a), (name, a, b)


@pytest.mark.slow
def test_the_wet_deck_reaching_the_water_stops_a_run_in_words():
    """HYDROSES free at rtol 1e-8 in steep waves, at both ends of the cushion: at kA 0.05, omega 0.37 rad/s the
    bow pitches into the wave and the wet deck at the bow seal's attachment reaches the water within 2 s
    (the finger seal model needs its attachment above the water; the run used to go on with the finger's
    effective length negative); at kA 0.15, omega 0.6 rad/s the stern bag's front span is squeezed flat on
    the water under the wet deck within 0.4 s while its solve still converges and the bag pressure climbs to
    several times its calm value (the run's step size used to collapse there). Each run is stopped by its
    event (the wet deck within 1 % of the seal's length of the water) and the stop is said in words. Slow:
    124 s in the default run's 2 workers, most of it the compile of a HYDROSES run at rtol 1e-8
    (test_bow_stop_names_the_reason checks the words in the default run)."""
    from jaxses.linear import equilibrium_forcing
    from jaxses.simulate import simulate
    from jaxses.waves import wavenumber

    v = load_vessel("HYDROSES")
    eq = equilibrium(v)
    settings = Settings(n_transient=1, n_periods=1, rtol=1e-8, atol=1e-10)
    run = jax.jit(lambda f: simulate(v, f, eq, settings))
    k = lambda w: float(wavenumber(w, float(v.environment.depth), float(v.environment.g)))  # noqa: E731
    bow = run(equilibrium_forcing(v, eq, 0.371429, 0.05 / k(0.371429)))
    assert bool(bow.left_physics) and bool(bow.bow_deck_wet) and not bool(bow.left_bag_model)
    assert 0.5 < float(bow.t_stop) < 2.0
    msgs = describe_failures(bow, "bow")
    assert any("wet deck at the bow seal's attachment reached the water" in m for m in msgs), msgs
    bag = run(equilibrium_forcing(v, eq, 0.6, 0.15 / k(0.6)))
    assert bool(bag.left_bag_model) and int(bag.bag_status) == 4 and not bool(bag.bow_deck_wet)
    assert bool(bag.solver_ok) and float(bag.t_stop) < 0.5
    assert any(STATUS_MESSAGES[4] in m for m in describe_failures(bag, "bag"))


@pytest.mark.slow
def test_a_fold_of_the_bag_s_shape_is_named():
    """HYDROSES free at the hydroses_free_nonlinear set's truth (calibration/make_datasets.py), kA 0.15,
    omega 0.3 rad/s, that set's settings: the run's step size collapses at 0.371 s with its bag solve still
    converging, where a second solve by continuation from the calm shape finds another shape: the bag's
    shape is folding (docs/design.md 3.4.4 and tests/test_seals_stern_bag.py::
    test_the_bag_has_two_shapes_and_the_run_s_shape_folds). The failure is reported as such (Run.bag_status
    STATUS_FOLD with solver_ok false), in words, and not as a divergence (the outputs diffrax leaves unfilled
    after the failure). Slow: about 100 s on 2 cores, most of it the compile of a HYDROSES run at rtol 1e-8.
    (With the hull tables before the free surface was split along the hulls, docs/design.md 3.5, the same run
    stopped at 0.376 s by the bag event, its solve failing there, and a run at the vessel file's values, kA 0.15
    at 0.371 rad/s, folded at 0.39 s; that one now stops at 0.387 s with the cushion pressure below ambient.)"""
    from calibration.make_datasets import DATASETS, true_values
    from jaxses.linear import equilibrium_forcing
    from jaxses.seals import STATUS_FOLD
    from jaxses.simulate import simulate, valid
    from jaxses.waves import wavenumber

    spec = DATASETS["hydroses_free_nonlinear"]
    v = load_vessel("HYDROSES")
    v = set_parameters(v, true_values(spec, v))
    eq = equilibrium(v)
    k = float(wavenumber(0.3, float(v.environment.depth), float(v.environment.g)))
    run = simulate(v, equilibrium_forcing(v, eq, 0.3, 0.15 / k), eq, Settings(**spec.settings))
    assert not bool(run.solver_ok) and not bool(run.left_bag_model) and not bool(valid(run))
    assert int(run.bag_status) == STATUS_FOLD and bool(run.finite)
    assert 0.3 < float(run.t_stop) < 0.45
    msgs = describe_failures(run, "HYDROSES")
    assert any("the time integration failed" in m and "where the bag's shape folds" in m for m in msgs), msgs
    assert not any("diverged" in m for m in msgs), msgs
