"""Fans and smoothed leakage (docs/design.md 3.3)."""

import math

import jax
import jax.numpy as jnp
import pytest

from jaxses.air import Fan, orifice_flow, smooth_gap, smooth_signed_sqrt


def test_orifice_flow_closed_form():
    # Q = c A sqrt(2 dp / rho): 0.6 * 0.01 m^2 * sqrt(2*300/1.225) = 0.132787... m^3/s
    q = float(orifice_flow(0.6, 0.01, 300.0, 1.225, 1e-6))
    assert q == pytest.approx(0.6 * 0.01 * math.sqrt(600 / 1.225), rel=1e-12)
    # reversed pressure gives the opposite flow (odd)
    assert float(orifice_flow(0.6, 0.01, -300.0, 1.225, 1e-6)) == pytest.approx(-q, rel=1e-12)


@pytest.mark.parametrize("eps", [1e-2, 1e-3, 1e-4])
def test_smooth_gap_is_exact_outside_its_band(eps):
    """max(h, 0) exactly for |h| >= eps (no tail), the worst error inside the band at h = 0: 2 eps P(1/2) =
    (231/2048) eps = 0.1128 eps (P the step's integral, in closed form), increasing, convex."""
    h = jnp.linspace(-3 * eps, 3 * eps, 6001)
    g = smooth_gap(h, eps)
    out = jnp.abs(h) >= eps
    assert bool(jnp.all(jnp.where(out, g == jnp.maximum(h, 0.0), True)))
    err = jnp.abs(g - jnp.maximum(h, 0.0))
    assert float(err.max()) == pytest.approx(231 / 2048 * eps, rel=1e-12)
    assert float(h[jnp.argmax(err)]) == pytest.approx(0.0, abs=1e-12)
    assert bool(jnp.all(jnp.diff(g) >= 0)) and bool(jnp.all(jnp.diff(g, 2) >= -1e-12 * eps))


def test_smooth_gap_is_smooth_across_the_band_edges():
    """The slope rises from 0 to 1 across the band and every derivative up to the sixth is continuous at
    h = -eps and h = +eps (checked by jax.grad just inside and outside; the seventh jumps); the curvature
    peaks at h = 0 with S'(1/2)/(2 eps) = 1.3535/eps."""
    eps = 1e-3
    f = lambda x: smooth_gap(x, eps)  # noqa: E731
    for k in range(1, 7):
        d = f
        for _ in range(k):
            d = jax.grad(d)
        for edge in (-eps, eps):
            # just inside the band and just outside it (1e-15 m, 1e-12 eps, either side of the edge)
            inside, outside = float(d(edge - math.copysign(1e-15, edge))), float(d(edge + math.copysign(1e-15, edge)))
            assert abs(inside - outside) <= 1e-6 * eps ** (1 - k), (k, edge, inside, outside)
    assert float(jax.grad(f)(0.0)) == pytest.approx(0.5, abs=1e-15)
    assert float(jax.grad(jax.grad(f))(0.0)) * eps == pytest.approx(693 / 512, rel=1e-12)


def test_smooth_sqrt_converges_and_is_differentiable():
    dp = jnp.array([50.0, 300.0, 1000.0])
    for delta in [10.0, 1.0, 0.1]:
        err = jnp.max(jnp.abs(smooth_signed_sqrt(dp, delta) / jnp.sqrt(dp) - 1.0))
        assert float(err) <= delta**2 / (4 * 50.0**2) * 1.01
    g = jax.grad(smooth_signed_sqrt)(0.0, 1.0)
    assert math.isfinite(float(g)) and float(g) == pytest.approx(1.0)


def test_fan_characteristic_and_lag():
    fan = Fan(flow0=jnp.asarray(10.0), pressure0=jnp.asarray(300.0), slope=jnp.asarray(-0.02),
              lag=jnp.asarray(0.5), dynamic=True)
    assert float(fan.static_flow(300.0)) == 10.0
    assert float(fan.static_flow(350.0)) == pytest.approx(9.0)
    assert float(fan.lag_rate(9.0, 300.0)) == pytest.approx(2.0)
