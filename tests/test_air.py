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
def test_smooth_gap_converges_to_kink(eps):
    h = jnp.linspace(-0.1, 0.1, 2001)
    err = jnp.max(jnp.abs(smooth_gap(h, eps) - jnp.maximum(h, 0.0)))
    assert float(err) == pytest.approx(eps * math.log(2.0), rel=1e-9)  # worst at h = 0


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
