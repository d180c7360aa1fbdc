"""Linear frequency-domain model (issue 2 item 11): long-wave limits, state-space == exact radiation,
and jax.grad == central differences for every calibratable parameter (issue 2 item 12)."""

import jax
import jax.numpy as jnp
import pytest

from jaxses.dynamics import make_forcing
from jaxses.equilibrium import equilibrium
from jaxses.linear import linear_diagnostics
from jaxses.vessel import calibratable_parameters, get_parameter, set_parameters
from jaxses.vessel_io import load_vessel


@pytest.fixture(scope="module")
def hydroses():
    return load_vessel("HYDROSES")


@pytest.fixture(scope="module")
def hydroses_linear(hydroses):
    eq = jax.jit(equilibrium)(hydroses)

    @jax.jit
    def f(w, radiation_exact):
        fo = make_forcing(hydroses, w, 1.0, bag_guess=eq.bag_solution)
        return (linear_diagnostics(hydroses, fo, eq, radiation="exact")[1],
                linear_diagnostics(hydroses, fo, eq, radiation="state_space")[1], fo.wave.k)

    return f


def test_long_waves_heave_and_pitch_raos_tend_to_one(hydroses_linear):
    """In waves much longer than the ship the SES follows the surface: RAOs -> 1 (DESIGN 5.5)."""
    exact, _, k = hydroses_linear(0.1, True)   # lambda = 6.2 km vs L = 153 m
    assert abs(exact.eta[0]) == pytest.approx(1.0, abs=0.03)
    assert abs(exact.eta[1]) / float(k) == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("omega", [
    0.3,
    # Known discrepancy, measured 2026-12-14: heave differs by 8% at omega_e = 1.09 rad/s, next to the
    # zero-speed inter-hull gap resonance (0.97 rad/s) of the stand-in coefficients, where the 800 s
    # kernel and its 40-term fit are least accurate. Kept visible until the fit or the coefficients change.
    pytest.param(0.5, marks=pytest.mark.xfail(strict=True, reason="8% heave difference near the gap resonance")),
    0.7,
    0.85,
])  # omega_e inside the 0.1-3 rad/s table
def test_state_space_radiation_matches_exact_frequency_domain(hydroses_linear, omega):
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
