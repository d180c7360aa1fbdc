"""Regular incident waves in the ship-fixed, forward-moving frame (docs/design.md sections 2 and 3.2).

Conventions: the frame moves ahead at speed U (m/s). Head seas travel towards -x and in the ship frame
    zeta(x, t) = A cos(omega_e t + k x),   omega_e = omega + k U;
following seas travel towards +x,
    zeta(x, t) = A cos(omega_e t - k x),   omega_e = omega - k U.
Both are written zeta = A cos(omega_e t + s k x) with s = +1 (head) or -1 (following).
Dispersion: omega^2 = g k tanh(k h); deep water is h = inf. Units: m, s, rad/s, rad/m.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

HEADINGS = {"head": 1.0, "following": -1.0}

# Breaking limit of regular waves (Miche): H/lambda <= 0.142 tanh(k h), i.e. kA <= 0.142 pi tanh(k h).
MICHE_COEFFICIENT = 0.142


@jax.custom_jvp
def wavenumber(omega, depth, g=9.81):
    """Wavenumber k [rad/m] solving omega^2 = g k tanh(k h) (docs/design.md 2).

    omega [rad/s] > 0; depth h [m] > 0 or inf. Newton iterations from Eckart's approximation run a fixed
    number of times (quadratic convergence to machine precision in < 8 steps for all kh); the
    derivative is given implicitly by the dispersion relation (custom_jvp), never by the iterations.
    """
    omega = jnp.asarray(omega, dtype=float)
    depth = jnp.asarray(depth, dtype=float)
    k_deep = omega**2 / g
    finite = jnp.isfinite(depth)
    h = jnp.where(finite, depth, 1.0)
    # Eckart (1952): k0 h ~ x / sqrt(tanh(x)), x = omega^2 h / g.
    x = k_deep * h
    k = jnp.where(finite, x / jnp.sqrt(jnp.tanh(x)) / h, k_deep)

    def newton(k, _):
        t = jnp.tanh(k * h)
        f = g * k * t - omega**2
        df = g * t + g * k * h * (1.0 - t**2)
        return jnp.where(finite, k - f / df, k_deep), None

    k, _ = jax.lax.scan(newton, k, None, length=12)
    return k


@wavenumber.defjvp
def _wavenumber_jvp(primals, tangents):
    omega, depth, g = primals
    d_omega, d_depth, d_g = tangents
    k = wavenumber(omega, depth, g)
    depth = jnp.asarray(depth, dtype=float)
    finite = jnp.isfinite(depth)
    h = jnp.where(finite, depth, 1.0)
    t = jnp.where(finite, jnp.tanh(k * h), 1.0)
    sech2 = jnp.where(finite, 1.0 - t**2, 0.0)
    # F(k, omega, h, g) = g k tanh(kh) - omega^2 = 0  ->  dk = -(F_w dw + F_h dh + F_g dg) / F_k
    f_k = g * t + g * k * h * sech2
    f_w = -2.0 * omega
    f_h = jnp.where(finite, g * k**2 * sech2, 0.0)
    f_g = k * t
    d_depth = jnp.where(finite, d_depth, 0.0)
    dk = -(f_w * d_omega + f_h * d_depth + f_g * d_g) / f_k
    return k, dk


def encounter_frequency(omega, speed, heading="head", depth=math.inf, g=9.81):
    """omega_e = omega + s k U [rad/s] (docs/design.md 2), s = +1 head seas, -1 following seas."""
    s = HEADINGS[heading]
    return omega + s * wavenumber(omega, depth, g) * speed


class RegularWave(eqx.Module):
    """A regular incident wave seen from the ship frame (docs/design.md 2).

    Fields: omega wave frequency [rad/s], amplitude A [m], speed U [m/s] of the frame, depth [m] (inf
    for deep water; static), heading "head" or "following" (static), g [m/s^2].
    Derived: k [rad/m], omega_e [rad/s]. Elevation zeta = A cos(omega_e t + s k x).
    """

    omega: jax.Array
    amplitude: jax.Array
    speed: jax.Array
    depth: float = eqx.field(static=True, default=math.inf)
    heading: str = eqx.field(static=True, default="head")
    g: float = eqx.field(static=True, default=9.81)

    @property
    def sign(self) -> float:
        return HEADINGS[self.heading]

    @property
    def k(self):
        return wavenumber(self.omega, self.depth, self.g)

    @property
    def omega_e(self):
        return self.omega + self.sign * self.k * self.speed

    @property
    def steepness(self):
        return self.k * self.amplitude

    def phase(self, x, t):
        return self.omega_e * t + self.sign * self.k * x

    def elevation(self, x, t):
        """zeta(x, t) [m]."""
        return self.amplitude * jnp.cos(self.phase(x, t))

    def slope(self, x, t):
        """d zeta / dx [-]."""
        return -self.sign * self.k * self.amplitude * jnp.sin(self.phase(x, t))

    def elevation_rate(self, x, t):
        """d zeta / dt in the ship frame [m/s]."""
        return -self.omega_e * self.amplitude * jnp.sin(self.phase(x, t))

    def mean_elevation(self, x_aft, x_fore, t):
        """(1/(x_f - x_a)) int_{x_a}^{x_f} zeta dx [m] (closed form)."""
        sk = self.sign * self.k
        return self.amplitude * (jnp.sin(self.phase(x_fore, t)) - jnp.sin(self.phase(x_aft, t))) / (
            sk * (x_fore - x_aft)
        )

    def volume_rectangle(self, x_aft, x_fore, beam, t):
        """Incident-wave volume int_{x_a}^{x_f} int_{-B/2}^{B/2} zeta dy dx [m^3] (docs/design.md 3.2, closed form).

        = B A [sin(omega_e t + s k x_f) - sin(omega_e t + s k x_a)] / (s k).
        """
        return beam * (x_fore - x_aft) * self.mean_elevation(x_aft, x_fore, t)

    def volume_rate_rectangle(self, x_aft, x_fore, beam, t):
        """d/dt of volume_rectangle [m^3/s]."""
        sk = self.sign * self.k
        return (
            beam
            * self.amplitude
            * self.omega_e
            * (jnp.cos(self.phase(x_fore, t)) - jnp.cos(self.phase(x_aft, t)))
            / sk
        )

    def first_moment_rectangle(self, x_aft, x_fore, beam, t):
        """int int x zeta dy dx [m^4] over the rectangle (closed form, integration by parts)."""
        sk = self.sign * self.k
        a = self.amplitude

        def antiderivative(x):
            ph = self.phase(x, t)
            return a * (x * jnp.sin(ph) / sk + jnp.cos(ph) / sk**2)

        return beam * (antiderivative(x_fore) - antiderivative(x_aft))


def breaking_steepness(k, depth=math.inf):
    """Largest admissible steepness kA = 0.142 pi tanh(k h) (Miche's limit)."""
    kh = np.inf if not np.isfinite(depth) else np.asarray(k) * depth
    return MICHE_COEFFICIENT * np.pi * np.tanh(kh)


def check_wave_inputs(omega, steepness=None, amplitude=None, depth=math.inf, speed=0.0, heading="head", g=9.81):
    """Python-side validation before any compilation; raises ValueError naming the field and range."""
    if heading not in HEADINGS:
        raise ValueError(f"heading must be one of {sorted(HEADINGS)}, got {heading!r}")
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    if not np.all(np.isfinite(omega)) or np.any(omega <= 0):
        raise ValueError(f"omega (wave frequency, rad/s) must be finite and > 0; got {omega[~(omega > 0)][:3]}")
    if not (depth > 0):
        raise ValueError(f"depth (water depth, m) must be > 0 or inf; got {depth}")
    k = np.asarray(jax.device_get(wavenumber(jnp.asarray(omega), depth, g)))
    if steepness is not None:
        s = np.atleast_1d(np.asarray(steepness, dtype=float))
        if not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise ValueError(f"steepness kA must be finite and > 0; got {s}")
        limit = breaking_steepness(k, depth).min()
        if np.any(s > limit):
            raise ValueError(
                f"steepness kA = {s.max():.3g} exceeds the breaking limit 0.142*pi*tanh(kh) = {limit:.3g} "
                "(Miche); allowed range is 0 < kA <= that limit"
            )
    if amplitude is not None:
        a = np.atleast_1d(np.asarray(amplitude, dtype=float))
        if not np.all(np.isfinite(a)) or np.any(a <= 0):
            raise ValueError(f"amplitude (m) must be finite and > 0; got {a}")
        limit = breaking_steepness(k, depth)
        if np.any(np.outer(a, k) > limit[None, :]):
            raise ValueError(
                "amplitude too large: k*A exceeds the breaking limit 0.142*pi*tanh(kh) at some frequency "
                f"(max kA = {np.max(np.outer(a, k)):.3g}, limit {limit.min():.3g})"
            )
    if heading == "following":
        we = omega - k * speed
        if np.any(we <= 0):
            raise ValueError(
                "following seas: encounter frequency omega - k U must be > 0; "
                f"omega <= g/U = {g / max(speed, 1e-12):.3g} rad/s is required, got up to {omega.max():.3g}"
            )
    return omega, k
