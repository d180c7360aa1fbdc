"""Air-flow components: lift fans and smoothed orifice leakage (docs/design.md 3.3).

All flows are volume flows [m^3/s] of air at ambient density; pressures are excess pressures over
ambient [Pa].
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp


class Fan(eqx.Module):
    """Linearised steady fan characteristic Q = flow0 + slope (p - pressure0) (docs/design.md 3.3).

    flow0 [m^3/s] is the flow at the operating pressure pressure0 [Pa]; slope dQ/dp [m^3/(s Pa)] < 0.
    lag [s] is the time constant of an optional first-order fan lag dq/dt = (Q_static(p) - q)/lag;
    `dynamic` (static flag) switches the lag state on. With dynamic = False the lag is unused.
    """

    flow0: jax.Array
    pressure0: jax.Array
    slope: jax.Array
    lag: jax.Array
    dynamic: bool = eqx.field(static=True, default=False)

    def static_flow(self, p):
        """Q_static(p) [m^3/s] for excess pressure p [Pa]."""
        return self.flow0 + self.slope * (p - self.pressure0)

    def lag_rate(self, q, p):
        """dq/dt [m^3/s^2] of the first-order fan lag."""
        return (self.static_flow(p) - q) / self.lag


class Leakage(eqx.Module):
    """Orifice leakage under the seals and from the bag into the cushion (docs/design.md 3.3).

    Q = c A sqrt(2 dp / rho_a),  A = B_c h_gap for the seals, A = bag_orifice_area for the bag feed.
    Fields: bow_coefficient, stern_coefficient, bag_orifice_coefficient [-] (discharge coefficients),
    bag_orifice_area [m^2] (total area of the holes from bag to cushion), gap_smoothing eps [m],
    pressure_smoothing delta [Pa] (widths of the smooth gap and of the smooth signed square root).
    """

    bow_coefficient: jax.Array
    stern_coefficient: jax.Array
    bag_orifice_coefficient: jax.Array
    bag_orifice_area: jax.Array
    gap_smoothing: jax.Array
    pressure_smoothing: jax.Array


# The integral P(x) of the C^5 smooth step S(x) = 462 x^6 - 1980 x^7 + 3465 x^8 - 3080 x^9 + 1386 x^10 - 252 x^11
# (S(0) = 0, S(1) = 1, its first five derivatives zero at both ends, S(x) + S(1 - x) = 1), P(1) = 1/2;
# coefficients of x^7 ... x^12.
_STEP_INTEGRAL = (66.0, -247.5, 385.0, -308.0, 126.0, -21.0)


def smooth_gap(clearance, eps):
    """h_gap [m]: max(h, 0) smoothed in the band |h| < eps only (docs/design.md 3.3.1).

    h_gap = 0 for h <= -eps (the seal in the water), h for h >= eps (clear of it), and between them
    2 eps P((h + eps)/(2 eps)) with P the integral of a C^5 smooth step S from 0 to 1: the slope of the gap
    rises from 0 to 1 across the band (h_gap' = S, convex, curvature at most 1.35/eps), the gap is C^6
    across both band edges and h_gap(0) = 0.113 eps. Outside the band the gap is exact, so a seal that
    stays more than eps clear of the water sees no smoothing at all (no tail: the means of a small-wave run
    are those of the unsmoothed model). Checked by tests/test_air.py.
    """
    h = jnp.asarray(clearance)
    x = jnp.clip((h + eps) / (2.0 * eps), 0.0, 1.0)
    band = 2.0 * eps * x**7 * jnp.polyval(jnp.asarray(_STEP_INTEGRAL[::-1]), x)
    return jnp.where(h >= eps, h, band)


def smooth_signed_sqrt(dp, delta):
    """dp / (dp^2 + delta^2)^(1/4) [Pa^(1/2)]: a smooth odd replacement of sign(dp) sqrt|dp| (docs/design.md 3.3).

    Relative error against sign(dp) sqrt|dp| is below delta^2 / (4 dp^2) for |dp| >> delta; the slope
    at dp = 0 is finite (1/sqrt(delta)), so the flow is differentiable through a zero pressure jump.
    """
    return dp / (dp**2 + delta**2) ** 0.25


def orifice_flow(coefficient, area, dp, rho_air, delta):
    """Q = c A sqrt(2 dp / rho_a) [m^3/s] with the smooth signed root (paper eq. (3), docs/design.md 3.3)."""
    return coefficient * area * jnp.sqrt(2.0 / rho_air) * smooth_signed_sqrt(dp, delta)
