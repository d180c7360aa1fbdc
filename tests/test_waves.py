"""Waves: dispersion, encounter frequency, closed-form elevation integrals (docs/design.md 2, 3.2)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxses.waves import RegularWave, check_wave_inputs, encounter_frequency, wavenumber


@pytest.mark.parametrize("omega", [0.2, 1.0, 3.0, 7.0])
@pytest.mark.parametrize("depth", [0.5, 2.3, 30.0, math.inf])
def test_dispersion_residual(omega, depth):
    k = float(wavenumber(omega, depth))
    th = 1.0 if math.isinf(depth) else math.tanh(k * depth)
    assert abs(9.81 * k * th - omega**2) < 1e-12 * omega**2


def test_deep_and_shallow_limits():
    assert float(wavenumber(2.0, math.inf)) == pytest.approx(4.0 / 9.81, rel=1e-15)
    # shallow water: omega = k sqrt(g h) to first order in (kh)^2
    h, w = 0.01, 0.05
    k = float(wavenumber(w, h))
    assert k == pytest.approx(w / math.sqrt(9.81 * h), rel=1e-6)


@pytest.mark.parametrize("depth", [2.3, math.inf])
def test_wavenumber_gradient_matches_finite_difference(depth):
    g = jax.grad(lambda w: wavenumber(w, depth))(1.3)
    e = 1e-6
    fd = (wavenumber(1.3 + e, depth) - wavenumber(1.3 - e, depth)) / (2 * e)
    assert abs(g - fd) < 1e-7 * abs(fd)
    gh = jax.grad(lambda h: wavenumber(1.3, h))(2.3)
    fdh = (wavenumber(1.3, 2.3 + e) - wavenumber(1.3, 2.3 - e)) / (2 * e)
    assert abs(gh - fdh) < 1e-6 * abs(fdh)


def test_encounter_frequency():
    w, U = 0.8, 23.15
    k = w**2 / 9.81
    assert float(encounter_frequency(w, U, "head")) == pytest.approx(w + k * U)
    assert float(encounter_frequency(w, 3.0, "following")) == pytest.approx(w - k * 3.0)


@pytest.mark.parametrize("heading", ["head", "following"])
def test_volume_closed_form_against_quadrature(heading):
    wave = RegularWave(omega=jnp.asarray(1.1), amplitude=jnp.asarray(0.7), speed=jnp.asarray(5.0), heading=heading)
    xs, xb, B, t = -72.0, 72.0, 26.0, 3.3
    x = np.linspace(xs, xb, 200001)
    z = np.asarray(wave.elevation(jnp.asarray(x), t))
    quad = B * np.trapezoid(z, x)
    assert float(wave.volume_rectangle(xs, xb, B, t)) == pytest.approx(quad, rel=1e-8, abs=1e-6)
    quad1 = B * np.trapezoid(z * x, x)
    assert float(wave.first_moment_rectangle(xs, xb, B, t)) == pytest.approx(quad1, rel=1e-7, abs=1e-3)
    # time derivative of the volume against a central difference
    e = 1e-6
    fd = (wave.volume_rectangle(xs, xb, B, t + e) - wave.volume_rectangle(xs, xb, B, t - e)) / (2 * e)
    assert float(wave.volume_rate_rectangle(xs, xb, B, t)) == pytest.approx(float(fd), rel=1e-6)


def test_head_wave_travels_towards_minus_x():
    wave = RegularWave(omega=jnp.asarray(1.0), amplitude=jnp.asarray(1.0), speed=jnp.asarray(0.0))
    # crest at x = 0 for t = 0 moves to x = -omega t / k
    t = 0.3
    x_crest = -1.0 * t / float(wave.k)
    assert float(wave.elevation(x_crest, t)) == pytest.approx(1.0)
    # slope is the x derivative
    e = 1e-6
    fd = (wave.elevation(0.4 + e, t) - wave.elevation(0.4 - e, t)) / (2 * e)
    assert float(wave.slope(0.4, t)) == pytest.approx(float(fd), rel=1e-7)


def test_bad_wave_inputs():
    with pytest.raises(ValueError, match="omega"):
        check_wave_inputs([0.5, -1.0])
    with pytest.raises(ValueError, match="omega"):
        check_wave_inputs([float("nan")])
    with pytest.raises(ValueError, match="breaking limit"):
        check_wave_inputs([1.0], steepness=[0.5])
    with pytest.raises(ValueError, match="steepness"):
        check_wave_inputs([1.0], steepness=[0.0])
    with pytest.raises(ValueError, match="depth"):
        check_wave_inputs([1.0], depth=-1.0)
    with pytest.raises(ValueError, match="following seas"):
        check_wave_inputs([1.0], speed=20.0, heading="following")
    with pytest.raises(ValueError, match="heading"):
        check_wave_inputs([1.0], heading="beam")


@pytest.mark.parametrize("depth", [0.5, 2.3, 30.0, math.inf])
def test_panel_method_wavenumber_agrees(depth):
    """jaxses.hydro.wavenumber (the panel method's float Newton, jaxses/hydro/_freesurface.py) gives
    jaxses.waves.wavenumber to 1e-14 relative, from shallow to deep water (the two must not diverge)."""
    from jaxses.hydro import wavenumber as hydro_wavenumber

    omega = np.linspace(0.05, 15.0, 60)
    k = np.asarray(wavenumber(jnp.asarray(omega), depth))
    k_hydro = np.array([hydro_wavenumber(float(w), depth) for w in omega])
    np.testing.assert_allclose(k_hydro, k, rtol=1e-14)
