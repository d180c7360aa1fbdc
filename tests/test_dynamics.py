"""The right-hand side (jaxses.dynamics): the rate of the carried stern-bag unknowns is the exact
derivative of the bag solution along the trajectory (a consistency relation against central differences);
the deck-pressure load is the rotated body-fixed force; the damping scale leaves the forward-speed
restoring; the dynamic water states rest at the equilibrium."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxses.air import smooth_gap
from jaxses.dynamics import (
    I_PC,
    I_PS,
    I_V3,
    I_V5,
    deck_pressure_load,
    layout_of,
    make_forcing,
    mass_matrix,
    rhs,
    rhs_with_bag_guess,
    seal_states,
    water_line_memory,
)
from jaxses.equilibrium import equilibrium, state_at_rest
from jaxses.vessel_io import load_vessel


@pytest.fixture(scope="module")
def hydroses_setup():
    v = load_vessel("HYDROSES")
    eq = jax.jit(equilibrium)(v)
    f = make_forcing(v, 0.8, 0.15, bag_guess=eq.bag_solution)
    layout = layout_of(v)
    # a state off the equilibrium: heaving down at 0.2 m/s, pitching, cushion pressure 2% low (2% high
    # would put p_c on p_s, the straight-front-span snap-through point of the bag model)
    y0 = state_at_rest(v, eq.eta, eq.p, layout)
    y0 = y0.at[2].set(-0.2).at[3].set(0.002).at[I_PC].multiply(0.98)
    return v, eq, f, layout, y0


def test_bag_rate_is_the_derivative_of_the_bag_solution(hydroses_setup):
    v, eq, f, layout, y0 = hydroses_setup
    args = (v, layout, f)
    t0 = 0.7

    def bag_solution(t, y):
        # the bag on the water lines of the model: incident wave + the dynamic water's own seal-line
        # elevation, whose memory moves with the water states along the trajectory
        q, _ = f.motion(t, y)
        mem = water_line_memory(v, layout, y)
        return seal_states(v, q, y[jnp.array([I_PC, I_PS])], t, f.wave, eq.bag_solution, 20, mem)[1].solution

    u0 = jax.jit(bag_solution)(t0, y0)
    dy, du, _ = jax.jit(lambda t, y, u: rhs_with_bag_guess(t, y, args, u, 3))(t0, y0, u0)
    # the trajectory through (t0, y0): y(t0 + h) ~ y0 + h dy (first order is enough for a central
    # difference of u along it: the O(h^2) terms cancel)
    h = 1e-4
    sol = jax.jit(bag_solution)
    fd = (sol(t0 + h, y0 + h * dy) - sol(t0 - h, y0 - h * dy)) / (2 * h)
    scale = np.max(np.abs(np.asarray(fd))) + 1e-300
    assert np.max(np.abs(np.asarray(du - fd))) < 1e-5 * scale, (np.asarray(du), np.asarray(fd))
    # and the state derivative does not depend on the guess once the bag solve has converged
    dy_ref = jax.jit(lambda t, y: rhs(t, y, args))(t0, y0)
    assert np.allclose(np.asarray(dy), np.asarray(dy_ref), rtol=1e-9, atol=1e-12)


def test_dynamic_water_states_rest_at_the_equilibrium():
    """With cushion.free_surface = "dynamic" (docs/design.md 3.2.1) the water states follow the radiation
    states, start at their steady values under p_c0, where the right-hand side is zero (the calm
    equilibrium is a rest state of the augmented system), and hold the steady water volume
    C(0) p_c0 - D p_c0 of the compliance table; a step in p_c drives them at B_w dp_c."""
    from jaxses.cushion_water import water_volume
    from jaxses.vessel_io import read_vessel_dict, vessel_from_dict

    d = read_vessel_dict("DUTSES")
    d["cushion"]["free_surface"] = "dynamic"
    v = vessel_from_dict(d, where="DUTSES (dynamic water)")
    water = v.cushion.water
    layout = layout_of(v)
    assert layout.n_water == water.n_states > 0 and layout.size == layout.i_water + layout.n_water
    eq = jax.jit(equilibrium)(v)
    f = make_forcing(v, 4.0, 0.0, mode="captive", hold=eq.eta, bag_guess=eq.bag_solution)
    y0 = state_at_rest(v, eq.eta, eq.p, layout)
    x0 = layout.water_states(y0)
    steady = complex(water.compliance_table[0]).real * float(eq.p_c)
    assert abs(float(water_volume(water, x0, eq.p_c)) - steady) < 5e-3 * abs(steady)
    f_rhs = jax.jit(lambda y: rhs(0.0, y, (v, layout, f)))
    dy = f_rhs(y0)
    assert float(jnp.max(jnp.abs(layout.water_states(dy)))) < 1e-9 * float(jnp.max(jnp.abs(x0)))
    assert abs(float(dy[I_PC])) < 1e-6 * float(eq.p_c) and abs(float(dy[I_PS])) < 1e-6 * float(eq.p_s)
    dp = 1.0
    dy1 = f_rhs(y0.at[I_PC].add(dp))
    np.testing.assert_allclose(np.asarray(layout.water_states(dy1)), np.asarray(water.ss_B) * dp,
                               rtol=1e-9, atol=1e-12 * float(jnp.max(jnp.abs(water.ss_B))))


def test_deck_pressure_load_is_the_rotated_body_force(hydroses_setup):
    """The wet deck's load (paper eq. 6, docs/design.md 3.1.1) against the exact rotation of the body-fixed
    force p_c A_c (0, 1) applied at the deck centroid (x_c, z_d): moment z F_x - x F_z about the origin
    (bow-down pitch positive: a body point (x, z) goes to (x + z eta5, z - x eta5) to first order). At
    eta5 = 1e-3 the linear load agrees to second order in eta5 (1e-6 relative); the moment
    -(x_c + z_d eta5) p_c A_c would be off by z_d eta5 / x_c = 1.5e-3."""
    v = hydroses_setup[0]
    p_c, th = 5000.0, 1e-3
    xc, zd, A_c = float(v.cushion_centroid), float(v.cushion.deck_height), float(v.cushion_area)
    c, s = np.cos(th), np.sin(th)
    x_e, z_e = xc * c + zd * s, -xc * s + zd * c          # the centroid, rotated bow down by th
    fx_e, fz_e = p_c * A_c * s, p_c * A_c * c             # the body normal (0, 1), rotated
    m_exact = z_e * fx_e - x_e * fz_e
    f_z, m_y, f_x = (float(a) for a in deck_pressure_load(v, p_c, th))
    assert abs(f_z - fz_e) < 1e-6 * abs(fz_e)
    assert abs(f_x - fx_e) < 1e-6 * abs(fx_e)
    assert abs(m_y - m_exact) < 2e-6 * abs(m_exact), (m_y, m_exact)


def test_damping_scale_leaves_the_forward_speed_restoring(hydroses_setup):
    """HYDROSES at 45 kn (forward-speed hull table, C55_inf ~ -3.3e9 N m/rad): with hulls.damping_scale
    = 0 the rate of the heave and pitch velocities still answers the C_inf integrator states x_I
    (eta - eta_0) with -(M + A_inf)^{-1} C_inf x_I (docs/design.md 3.1), and with s = 0.5 the kernel
    states' force is halved."""
    import equinox as eqx

    v, eq, f, layout, y0 = hydroses_setup
    rad = v.hulls.radiation
    assert rad.n_integrators == 2
    f_rhs = jax.jit(lambda vv, y: rhs(0.7, y, (vv, layout, f)))
    v0 = eqx.tree_at(lambda m: m.hulls.damping_scale, v, jnp.asarray(0.0))
    i_int = layout.i_rad + rad.n_states - 2
    dx = jnp.array([1e-3, 2e-4])
    rows = jnp.array([I_V3, I_V5])
    d_acc = f_rhs(v0, y0.at[i_int:i_int + 2].add(dx))[rows] - f_rhs(v0, y0)[rows]
    expect = -np.linalg.solve(np.asarray(mass_matrix(v)), np.asarray(rad.C_inf) @ np.asarray(dx))
    np.testing.assert_allclose(np.asarray(d_acc), expect, rtol=1e-6)
    # a kernel state: its force scales with s
    v5 = eqx.tree_at(lambda m: m.hulls.damping_scale, v, jnp.asarray(0.5))
    v1 = eqx.tree_at(lambda m: m.hulls.damping_scale, v, jnp.asarray(1.0))
    e = jnp.zeros(layout.size).at[layout.i_rad].set(1e-2)
    a5 = f_rhs(v5, y0 + e)[rows] - f_rhs(v5, y0)[rows]
    a1 = f_rhs(v1, y0 + e)[rows] - f_rhs(v1, y0)[rows]
    np.testing.assert_allclose(np.asarray(a5), 0.5 * np.asarray(a1), rtol=1e-6, atol=1e-12)


def test_experiment_modes():
    """One experiment-to-mode mapping (jaxses.dynamics.EXPERIMENT_MODES): make_forcing and the linear model's
    forcing give free -> "free", captive -> "captive" (held at the equilibrium); the forced experiments map
    to "forced" in make_forcing, and every wave-response path refuses them with a ValueError naming the
    experiment and the allowed values, before anything is solved or compiled."""
    import dataclasses
    import types

    from jaxses import sweep
    from jaxses.dynamics import EXPERIMENT_MODES, WAVE_EXPERIMENTS, experiment_mode, wave_response_mode
    from jaxses.linear import equilibrium_forcing
    from jaxses.vessel import EXPERIMENTS

    assert set(EXPERIMENT_MODES) == set(EXPERIMENTS) and WAVE_EXPERIMENTS == ("free", "captive")
    base = load_vessel("DUTSES")
    eq = types.SimpleNamespace(eta=jnp.array([0.01, 0.002]), p=None, bag_solution=None)
    for experiment, mode in (("free", "free"), ("captive", "captive"), ("forced_heave", "forced"),
                             ("forced_pitch", "forced")):
        v = dataclasses.replace(base, experiment=experiment)
        assert experiment_mode(experiment) == mode
        assert make_forcing(v, 2.0, 0.01).mode == mode
        if mode != "forced":
            assert wave_response_mode(v) == mode
            f = equilibrium_forcing(v, eq, 2.0, 0.01)
            assert f.mode == mode
            assert np.array_equal(np.asarray(f.hold), np.asarray(eq.eta) if mode == "captive" else np.zeros(2))
            continue
        calls = [lambda: wave_response_mode(v), lambda: equilibrium_forcing(v, eq, 2.0, 0.01),
                 lambda: sweep.response(v, 2.0, 0.01, eq=eq), lambda: sweep.raos(v, [2.0], steepness=0.05),
                 lambda: sweep.linear_raos(v, [2.0])]
        for call in calls:
            with pytest.raises(ValueError, match=rf"experiment = '{experiment}'.*'free' or 'captive'"):
                call()
    with pytest.raises(ValueError, match="experiment = 'towed' is unknown; allowed: free, captive, forced_heave"):
        experiment_mode("towed")


# ----------------------------------------------------------------------------------------------------
# The air cushion's resistance terms (docs/design.md 3.6; jaxses.dynamics.resistance_terms)


@pytest.fixture(scope="module")
def dutses_setup():
    """The shipped DUTSES (captive, dynamic water), its equilibrium and a jitted diagnostics of (t, y,
    hold, wave amplitude) at omega = 5 rad/s."""
    from jaxses.dynamics import diagnostics

    v = load_vessel("DUTSES")
    eq = jax.jit(equilibrium)(v)
    layout = layout_of(v)

    @jax.jit
    def diag(t, y, hold, amplitude):
        f = make_forcing(v, 5.0, amplitude, mode="captive", hold=hold, bag_guess=eq.bag_solution)
        return diagnostics(t, y, (v, layout, f))

    return v, eq, layout, diag


# (hold eta3 [m], eta5 [rad]), wave amplitude [m], (dp_c, dp_s) [Pa], time [s]: calm, both seals clear,
# the bow fingers in the water, the bag's aft lobe on the water (the last two with pitch and pressures off
# the equilibrium)
STATES = [((0.0, 0.0), 0.0, (0.0, 0.0), 0.0), ((0.0, 0.0), 0.01, (0.0, 0.0), 0.0),
          ((-0.006, 0.0), 0.01, (20.0, -10.0), 0.3), ((0.0, 0.004), 0.02, (-30.0, 40.0), 0.3),
          ((-0.01, -0.002), 0.02, (0.0, 0.0), 0.77), ((-0.012, 0.003), 0.02, (10.0, 25.0), 0.5)]


def test_resistance_decomposition_is_exact(dutses_setup):
    """Paper eq. 6 from the seal forces equals eq. 4 plus the named terms at any state (docs/design.md
    3.6): r_seals = r_cushion + r_gap + r_bag (the seals ride on eq. 4's water lines), the x-force balance of the uniform
    pressures on the model's cushion and bag boundaries. Within 1e-8 of p_c B_c z_d (the residue, 4e-10 N,
    is the bag model's 1e-10 p_ref tie-break bias on the front span's pressure jump); the states cover
    the bow fingers clear of and in the water and the bag clear of and on the water."""
    v, eq, layout, diag = dutses_setup
    scale = float(eq.p_c * v.cushion.beam * v.cushion.deck_height)
    seen = set()
    for hold, amp, dp, t in STATES:
        y = state_at_rest(v, jnp.asarray(hold), eq.p + jnp.asarray(dp), layout)
        d = diag(jnp.asarray(t), y, jnp.asarray(hold), jnp.asarray(amp))
        assert bool(d.bag_converged)
        total = d.r_cushion + d.r_gap + d.r_bag
        assert abs(float(d.r_seals - total)) < 1e-8 * scale, (hold, amp, float(d.r_seals), float(total))
        seen.add(("bow in water" if float(d.gap_bow) < 1e-3 else "bow clear",
                  "bag on water" if float(d.gap_stern) < 1e-9 else "bag clear"))
    assert {s[0] for s in seen} == {"bow in water", "bow clear"}
    assert {s[1] for s in seen} == {"bag on water", "bag clear"}


def test_seal_water_points(dutses_setup):
    """The points where the cushion air meets the water (jaxses.dynamics.bag_water_point, the bow plate's
    effective end): the bag's is the lowest point of its membrane polyline (jaxses.seals.stern_bag_shape,
    4 x 400 points) when clear of the water, and on the water line at the forward end of the aft flat in
    contact; the total elevation there is the seal's water line: the incident wave plus the water's own
    seal-line elevation (dynamic water), which the seals ride on."""
    from jaxses.cushion_water import water_edge_elevation
    from jaxses.dynamics import bag_water_point
    from jaxses.seals import stern_bag_shape

    v, eq, layout, diag = dutses_setup
    for hold, amp, dp, t in STATES[1:]:
        hold_a, t_a = jnp.asarray(hold), jnp.asarray(t)
        y = state_at_rest(v, hold_a, eq.p + jnp.asarray(dp), layout)
        f = make_forcing(v, 5.0, amp, mode="captive", hold=hold_a, bag_guess=eq.bag_solution)
        mem = water_line_memory(v, layout, y)
        bow, bag = seal_states(v, hold_a, y[jnp.array([I_PC, I_PS])], t_a, f.wave, eq.bag_solution, 20, mem)
        ze = water_edge_elevation(v.cushion.water, layout.water_states(y), y[I_PC])
        line_s = float(f.wave.elevation(v.stern_seal.x_front, t_a) + ze[1])
        assert abs(float(bag.water_height) - line_s) < 1e-12   # the bag rides on incident + own water
        x_l, z_l = (float(a) for a in bag_water_point(v, bag))
        height = z_l - float(bag.water_height + bag.water_slope * (x_l - bag.x_ref))
        shape = stern_bag_shape(v.stern_seal, bag, n=400)
        mem = np.asarray(shape["membrane"])
        h_mem = mem[:, 1] - np.asarray(bag.water_height + bag.water_slope * (mem[:, 0] - bag.x_ref))
        if float(bag.contact_length) > 0:
            assert abs(height) < 1e-9
            np.testing.assert_allclose([x_l, z_l], np.asarray(shape["aft1"])[-1], atol=1e-9)
        else:
            assert abs(height - float(bag.clearance)) < 1e-9
            assert abs(height - h_mem.min()) < 1e-7 and abs(x_l - mem[np.argmin(h_mem), 0]) < 2e-3
        d = diag(t_a, y, hold_a, jnp.asarray(amp))
        np.testing.assert_allclose(np.asarray(d.x_seal), [float(bow.x_end), x_l], atol=1e-12)
        line_b = f.wave.elevation(v.bow_seal.x_attach, t_a) + f.wave.slope(v.bow_seal.x_attach, t_a) * (
            bow.x_end - v.bow_seal.x_attach)
        np.testing.assert_allclose(np.asarray(d.zeta_seal), [float(line_b + ze[0]), z_l - height], atol=1e-12)
        np.testing.assert_allclose([float(d.gap_bow), float(d.gap_stern)],
                                   [float(smooth_gap(bow.clearance, v.leakage.gap_smoothing)),
                                    float(smooth_gap(bag.clearance, v.leakage.gap_smoothing))], atol=1e-15)


def test_calm_water_resistance_is_the_steady_cushion_wave(dutses_setup):
    """At rest in calm water with dynamic water, eq. 4 is the steady cushion wave's resistance
    p_c0^2 B_c (E_b(0) - E_s(0)) (docs/design.md 3.2.2, 3.6): the water states hold the steady wave, so
    R_add (in waves minus calm) leaves it out except through the mean p_c. With rigid water it is 0."""
    from jaxses.cushion_water import state_space_compliance

    v, eq, layout, diag = dutses_setup
    w = v.cushion.water
    y = state_at_rest(v, eq.eta, eq.p, layout)
    d = diag(jnp.asarray(0.0), y, eq.eta, jnp.asarray(0.0))
    e0 = [state_space_compliance(w.ss_A, w.ss_B, c, float(de), 0.0) for c, de in zip(w.edge_C, w.edge_instantaneous)]
    expect = float(eq.p_c) ** 2 * float(v.cushion.beam) * (e0[0] - e0[1]).real
    assert expect > 0
    assert abs(float(d.r_cushion) - expect) < 1e-9 * expect
    assert abs(float(d.r_cushion_water) - expect) < 1e-9 * expect


@pytest.mark.slow
def test_resistance_terms_in_a_captive_run(dutses_setup):
    """DUTSES captive in waves (A = 0.01 m, omega = 3 rad/s, dynamic water; docs/design.md 3.6): the
    means of a run obey the decomposition, added_resistance_seal_forces = added_resistance_pressure +
    terms[1] + terms[2] (within 1e-9 N: it holds at every sample), added_resistance =
    pressure + momentum; and the simulated seal-line elevation difference of the water's states,
    r_cushion_water / (p_c B_c), is the exact transfer function's response to the simulated p_c: first
    harmonic Delta E(omega_e) p_c_hat and mean Delta E(0) mean(p_c), within 2 % of max |E| times |p_c|
    (the states' fit error; the response of a linear system to a periodic input is exact whatever the
    harmonics of p_c). Slow: one compiled run, several minutes on two cores."""
    from jaxses.analysis import harmonics
    from jaxses.cushion_water import water_edge_transfer
    from jaxses.linear import equilibrium_forcing
    from jaxses.simulate import Settings, simulate
    from jaxses.sweep import analyse, calm_diagnostics

    v, eq, layout, _ = dutses_setup
    settings = Settings()
    forcing = equilibrium_forcing(v, eq, 3.0, 0.01)
    run = jax.jit(lambda f: simulate(v, f, eq, settings))(forcing)
    assert bool(run.solver_ok) and not bool(run.left_physics) and not bool(run.left_bag_model)
    r = analyse(run, forcing, eq, calm_diagnostics(v, eq), settings)
    terms = np.asarray(r.added_resistance_terms)
    assert abs(float(r.added_resistance_seal_forces) - (float(r.added_resistance_pressure) + terms[1]
                                                         + terms[2])) < 1e-9
    assert abs(float(r.added_resistance) - float(r.added_resistance_pressure + r.added_resistance_momentum)) < 1e-12
    d = run.d
    dz = d.r_cushion_water / (d.p[:, 0] * v.cushion.beam)
    m_p, h_p = harmonics(run.t, d.p[:, 0], run.omega_e, 1)
    m_z, h_z = harmonics(run.t, dz, run.omega_e, 1)
    e = water_edge_transfer(v.cushion.water, run.omega_e)
    e0 = water_edge_transfer(v.cushion.water, jnp.asarray(0.0))
    scale = float(jnp.max(jnp.abs(v.cushion.water.edge_table)))
    assert abs(complex(h_z[0]) - complex((e[0] - e[1]) * h_p[0])) < 0.02 * scale * abs(complex(h_p[0]))
    assert abs(float(m_z) - float((e0[0] - e0[1]).real * m_p)) < 0.02 * scale * float(m_p)
