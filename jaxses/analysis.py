"""Harmonic analysis over whole encounter periods (docs/design.md 2 and 3.6).

A signal s(t) sampled uniformly over an integer number of periods T = 2 pi / omega_e, N samples per
period, t_j = t0 + j T / N, is decomposed as
    s(t) = c_0 + sum_n Re{c_n exp(i n omega_e t)},
    c_0 = mean(s),  c_n = (2 / N_tot) sum_j s(t_j) exp(-i n omega_e t_j)   (n >= 1),
which is exact for band-limited periodic signals (discrete orthogonality of the complex exponentials
over whole periods). Phases are referenced to t = 0, i.e. to the incident-wave crest at x = 0.
"""

from __future__ import annotations

import jax.numpy as jnp


def harmonics(t, s, omega_e, n_harmonics=3):
    """(c_0, c_1..c_n) of signal s (..., n_t) sampled at t (n_t,) over whole periods of omega_e.

    Returns mean [unit of s] and complex amplitudes (..., n_harmonics) [unit of s].
    """
    s = jnp.asarray(s)
    n_t = t.shape[-1]
    n = jnp.arange(1, n_harmonics + 1)
    basis = jnp.exp(-1j * n[:, None] * omega_e * t[None, :])  # (n_h, n_t)
    mean = jnp.mean(s, axis=-1)
    amps = (2.0 / n_t) * jnp.einsum("...t,ht->...h", s, basis)
    return mean, amps


def first_harmonic(t, s, omega_e):
    """Complex first-harmonic amplitude of s: s ~ mean + Re{a exp(i omega_e t)}."""
    _, amps = harmonics(t, s, omega_e, 1)
    return amps[..., 0]


def period_to_period_change(t, s, omega_e, samples_per_period):
    """Relative change of the first-harmonic amplitude between the first and last analysed period:
    a measure of how close the run is to its periodic steady state [-]."""
    n = samples_per_period
    a0 = first_harmonic(t[..., :n], s[..., :n], omega_e)
    a1 = first_harmonic(t[..., -n:], s[..., -n:], omega_e)
    scale = jnp.maximum(jnp.abs(a1), 1e-300)
    return jnp.abs(a1 - a0) / scale
