"""Linear frequency-domain model (issue 2 item 11): long-wave limits, state-space == exact radiation,
and jax.grad == central differences for every calibratable parameter (issue 2 item 12)."""

import jax
import jax.numpy as jnp
import pytest

from jaxses.dynamics import layout_of, make_forcing
from jaxses.equilibrium import equilibrium
from jaxses.linear import calm_jacobian, linear_diagnostics
from jaxses.simulate import state_scale
from jaxses.vessel import calibratable_parameters, get_parameter, set_parameters
from jaxses.vessel_io import load_vessel


@pytest.fixture(scope="module")
def hydroses():
    return load_vessel("HYDROSES")


@pytest.fixture(scope="module")
def hydroses_linear(hydroses):
    """omega -> (exact, state-space, k): the linear model with the exact frequency-domain radiation and water
    memory (forward-mode Jacobian, as the calibration uses it) and with their state-space realisations (the
    state amplitude by central differences of the right-hand side, equal to the forward-mode one within
    1e-7 relative, test_difference_warm_start_equals_forward_mode, slow: it spares this graph a second
    forward-mode Jacobian)."""
    eq = jax.jit(equilibrium)(hydroses)
    scale = state_scale(hydroses, layout_of(hydroses))

    @jax.jit
    def f(w, radiation_exact):
        fo = make_forcing(hydroses, w, 1.0, bag_guess=eq.bag_solution)
        return (linear_diagnostics(hydroses, fo, eq, radiation="exact")[1],
                linear_diagnostics(hydroses, fo, eq, radiation="state_space", difference_scale=scale)[1],
                fo.wave.k)

    return f


def _zero_speed_hydroses():
    from jaxses.vessel_io import read_vessel_dict, vessel_from_dict

    d = read_vessel_dict("HYDROSES")
    d["vessel"]["hydro"] = "hydroses_hulls.nc"          # the shipped zero-speed Capytaine table
    d["cushion"].pop("hull_coupling")                   # solved with the forward-speed hulls
    return vessel_from_dict(d)


def test_long_waves_heave_rao_tends_to_one(hydroses_linear):
    """In waves much longer than the ship the SES follows the surface: RAOs -> 1 (docs/design.md 5.5).

    The shipped forward-speed table starts at omega_e = 0.2 rad/s (omega = 0.148 rad/s, lambda = 2.8 km vs
    L = 153 m; below it tau = U omega_e / g approaches the 1/4 singularity). Measured there: heave 0.991
    without the hull-cushion coupling, the same with it (pitch: the next test). The tighter check at
    omega = 0.1 rad/s with the zero-speed table is `test_long_waves_zero_speed_table` (slow)."""
    exact, _, k = hydroses_linear(0.148, True)
    print("forward-speed table, omega = 0.148 rad/s: heave, pitch RAO", abs(exact.eta[0]), abs(exact.eta[1]) / float(k))
    assert abs(exact.eta[0]) == pytest.approx(1.0, abs=0.05)


@pytest.mark.xfail(strict=True, reason="pitch RAO 1.105 at omega = 0.148 rad/s with the hull-cushion coupling "
                                       "(1.079 without)")
def test_long_waves_pitch_rao_tends_to_one(hydroses_linear):
    """The pitch RAO at the table's lowest frequency (as above) within 10 % of 1: 1.079 without the
    hull-cushion coupling (docs/design.md 3.2.3), 1.105 with it. At omega_e = 0.2 rad/s, tau = U omega_e/g =
    0.47, the waves the hulls' pitch makes in the cushion are not quasi-static (V_5 = -15 400 + 3200i m^3/rad
    there, the table's first point): the long-wave limit holds only below the 1/4 singularity, which the
    forward-speed table cannot reach. A known figure, not a bound moved."""
    exact, _, k = hydroses_linear(0.148, True)
    assert abs(exact.eta[1]) / float(k) == pytest.approx(1.0, abs=0.1)


@pytest.mark.slow
def test_long_waves_zero_speed_table():
    """RAOs -> 1 at omega = 0.1 rad/s (lambda = 6.2 km) with the zero-speed hull table, whose excitation is
    looked up at the wave frequency (slow: a second vessel with an 800 s kernel, about 60 s)."""
    v0 = _zero_speed_hydroses()

    @jax.jit
    def zero_speed(w):
        eq = equilibrium(v0)
        fo = make_forcing(v0, w, 1.0, bag_guess=eq.bag_solution)
        return linear_diagnostics(v0, fo, eq, radiation="exact")[1], fo.wave.k

    exact, k = zero_speed(0.1)
    assert abs(exact.eta[0]) == pytest.approx(1.0, abs=0.03)
    assert abs(exact.eta[1]) / float(k) == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("omega", [
    0.3,
    # Known discrepancy, measured 2026-12-15 with the forward-speed table: at omega = 0.5 rad/s (omega_e =
    # 1.09 rad/s, the pitch peak) heave differs by 1.2 %, pitch by 2.7 %, p_c by 0.9 %. The time-domain
    # radiation model represents A(w) as A_inf - C_inf/w^2 - (1/w) int K sin, which fits the Rankine A55 only
    # to 19 % at the table's low end (w^2 A against the largest impedance: 1.7 %); the frequency-domain
    # "exact" model uses the table itself. (With the zero-speed table it was 8 % in heave at the gap resonance.)
    pytest.param(0.5, marks=pytest.mark.xfail(strict=True, reason="1.3% heave, 2.7% pitch difference at the pitch peak")),
    0.7,
    0.85,
    # omega = 1.0 rad/s (omega_e = 3.36 rad/s): pitch 1.04 % (heave 0.06 %, p_c 0.11 %), where the pitch RAO is
    # small (|eta_5|/(kA) = 0.0035); 1.05 % with the coupling states fitted with 24 pole pairs instead of 16, so
    # the hull radiation's state-space fit to the table, whose A55, B55 the split free surface moved by <= 1 %
    pytest.param(1.0, marks=pytest.mark.xfail(strict=True, reason="1.04 % in pitch, where |eta_5|/(kA) = 0.0035")),
])  # omega_e inside the table
def test_state_space_radiation_matches_exact_frequency_domain(hydroses_linear, omega):
    """HYDROSES free (dynamic water, the shipped default): the state-space radiation and water states and
    the exact frequency-domain memory and compliance give the same heave, pitch and p_c within 1 %
    (measured 0.04-0.31 % at 0.7 and 0.85 rad/s). With the water's states removed instead of frozen, the air
    volume lost the steady depression and the two differed by 17 % at omega = 1.0 rad/s."""
    exact, ss, _ = hydroses_linear(omega, True)
    for a, b in [(exact.eta[0], ss.eta[0]), (exact.eta[1], ss.eta[1]), (exact.p[0], ss.p[0])]:
        assert abs(a - b) < 0.01 * abs(a), (omega, a, b)


@pytest.mark.slow
def test_every_calibratable_parameter_has_an_exact_gradient():
    """d|p_c|/dtheta of the DUTSES captive linear model: jax.grad vs central differences, all parameters."""
    vessel = load_vessel("DUTSES")
    names = calibratable_parameters(vessel)
    x0 = {n: get_parameter(vessel, n) for n in names}

    @jax.jit
    def amp(x):
        v = set_parameters(vessel, x)
        eq = equilibrium(v)
        fo = make_forcing(v, 4.0, 0.01, mode="captive", hold=eq.eta, bag_guess=eq.bag_solution)
        d = linear_diagnostics(v, fo, eq)[1]
        return jnp.abs(d.p[0]) + 1e-3 * jnp.abs(d.force_z)

    g = jax.jit(jax.grad(amp))(x0)
    bad = []
    for n in names:
        x = float(x0[n])
        h = 1e-5 * max(abs(x), 1e-3)
        xp = dict(x0, **{n: jnp.asarray(x + h)})
        xm = dict(x0, **{n: jnp.asarray(x - h)})
        fd = (float(amp(xp)) - float(amp(xm))) / (2 * h)
        scale = max(abs(fd), 1e-6 * float(amp(x0)) / max(abs(x), 1e-3))
        if abs(float(g[n]) - fd) > 1e-5 * scale:
            bad.append((n, float(g[n]), fd))
    assert not bad, bad


@pytest.mark.slow
def test_state_matrix_is_frequency_free_and_reusable(hydroses):
    """J = df/dy at the calm equilibrium (calm_jacobian) is the same for any forcing frequency (wave
    amplitude zeroed), and passing it to linear_diagnostics gives the same amplitudes as computing it there
    (HYDROSES free, exact radiation: the frequency-dependent memory enters after J)."""
    import numpy as np

    eq = jax.jit(equilibrium)(hydroses)

    @jax.jit
    def jac(w):
        return calm_jacobian(hydroses, make_forcing(hydroses, w, 1.0, bag_guess=eq.bag_solution), eq,
                             radiation="exact")

    @jax.jit
    def amplitudes(w, j):
        fo = make_forcing(hydroses, w, 1.0, bag_guess=eq.bag_solution)
        given = linear_diagnostics(hydroses, fo, eq, radiation="exact", jacobian=j)[1]
        own = linear_diagnostics(hydroses, fo, eq, radiation="exact")[1]
        return jnp.concatenate([given.eta, given.p]), jnp.concatenate([own.eta, own.p])

    j1, j2 = np.asarray(jac(0.3)), np.asarray(jac(1.2))
    assert np.max(np.abs(j1 - j2)) <= 1e-12 * np.max(np.abs(j1))
    given, own = map(np.asarray, amplitudes(0.5, j1))
    assert np.max(np.abs(given - own)) <= 1e-12 * np.max(np.abs(own))


def _with_water(name, free_surface, **vessel_fields):
    """A shipped vessel with cushion.free_surface set (and [vessel] fields such as speed overridden)."""
    from jaxses.vessel_io import read_vessel_dict, vessel_from_dict

    d = read_vessel_dict(name)
    d["cushion"]["free_surface"] = free_surface
    for key, value in vessel_fields.items():
        d["vessel"][key] = {**d["vessel"][key], "value": value}
    return vessel_from_dict(d, where=f"{name} ({free_surface} water)")


def _captive_pressure_raos(vessel, omegas):
    eq = equilibrium(vessel)

    @jax.jit
    def f(w):
        fo = make_forcing(vessel, w, 1.0, mode="captive", hold=eq.eta, bag_guess=eq.bag_solution)
        return (linear_diagnostics(vessel, fo, eq, radiation="exact")[1],
                linear_diagnostics(vessel, fo, eq, radiation="state_space")[1])

    return [f(w) for w in omegas]


@pytest.mark.slow
def test_dynamic_water_state_space_matches_exact_compliance():
    """DUTSES captive with dynamic water (docs/design.md 3.2.1): the water's state-space states and the exact
    compliance C(omega_e) in the plenum equation give the same cushion pressure and heave force within 1 %
    (measured 0.19 % at omega = 2 rad/s, 0.2 % at 6 rad/s): the exact term and the states are one model.
    Slow: both linear models compiled for a new vessel (about 5 min on 2 loaded cores)."""
    dynamic = _with_water("DUTSES", "dynamic")
    for w, (exact, ss) in zip((2.0, 4.0, 6.0), _captive_pressure_raos(dynamic, (2.0, 4.0, 6.0))):
        for a, b in [(exact.p[0], ss.p[0]), (exact.force_z, ss.force_z), (exact.p[1], ss.p[1])]:
            assert abs(a - b) < 0.01 * abs(a), (w, a, b)


@pytest.mark.slow
def test_dynamic_water_at_zero_speed_and_low_frequency_is_the_static_depression():
    """omega -> 0 at U = 0 the water's compliance tends to A_c/(rho g), the "static" model: DUTSES captive at
    zero speed, omega = 0.2 rad/s (omega sqrt(L/g) = 0.11). The water's effect on the cushion pressure,
    p_c(dynamic) - p_c(rigid), equals p_c(static) - p_c(rigid) within 5 % of itself (measured: p_c 49302 and
    49308 Pa/m, rigid 49973 Pa/m; the effect is 1.3 % of p_c at this frequency, where the leakage and
    fan conductance, not the compliance, hold the pressure). Slow: three vessels compiled (about 6 min)."""
    omegas = (0.2,)
    static = _captive_pressure_raos(_with_water("DUTSES", "static", speed=0.0), omegas)[0][0]
    dynamic = _captive_pressure_raos(_with_water("DUTSES", "dynamic", speed=0.0), omegas)[0][0]
    rigid = _captive_pressure_raos(_with_water("DUTSES", "rigid", speed=0.0), omegas)[0][0]
    print("p_c amplitude per m: static", abs(static.p[0]), "dynamic", abs(dynamic.p[0]), "rigid", abs(rigid.p[0]))
    effect_static = complex(static.p[0] - rigid.p[0])
    effect_dynamic = complex(dynamic.p[0] - rigid.p[0])
    assert abs(effect_static) > 0.005 * abs(complex(static.p[0]))
    assert abs(effect_dynamic - effect_static) < 0.05 * abs(effect_static)


@pytest.mark.slow
@pytest.mark.parametrize("name, mode, omegas", [
    ("DUTSES", "captive", (3.0, 6.0)),
    ("HYDROSES", "free", (0.5, 1.0)),
])
def test_difference_warm_start_equals_forward_mode(name, mode, omegas):
    """The simulator's warm start: linear_state with difference_scale (J and F_hat by central differences
    of the right-hand side, jaxses.linear.FD_STEP) equals the forward-mode linear state, DUTSES captive
    (state-space water) and HYDROSES free (hull memory, water states), at two frequencies each, on
    every state component larger than 1e-3 of the largest (in units of the state scale). Measured: DUTSES
    6e-8, HYDROSES 6e-9 relative; the test allows 1e-4 (a warm start needs far less)."""
    import numpy as np

    from jaxses.dynamics import layout_of
    from jaxses.linear import linear_state
    from jaxses.simulate import state_scale

    worst = 0.0
    vessel = load_vessel(name)
    eq = equilibrium(vessel)
    scale = state_scale(vessel, layout_of(vessel))

    @jax.jit
    def both(w):
        fo = make_forcing(vessel, w, 1.0, mode=mode, hold=eq.eta if mode == "captive" else None,
                          bag_guess=eq.bag_solution)
        return (linear_state(vessel, fo, eq)[1], linear_state(vessel, fo, eq, difference_scale=scale)[1])

    for w in omegas:
        ad, fd = map(np.asarray, both(w))
        err = np.abs(fd - ad) / (np.abs(ad) + 1e-300)
        big = np.abs(ad) >= 1e-3 * np.max(np.abs(ad) / np.asarray(scale)) * np.asarray(scale)
        print(f"{name} omega {w}: max relative difference {err[big].max():.2e} over {big.sum()} states")
        worst = max(worst, err[big].max())
    assert worst <= 1e-4
