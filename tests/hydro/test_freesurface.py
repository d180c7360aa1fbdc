"""The free-surface discretisation alone: a pulsating point source under the free surface
(U = 0, deep water) against the exact wave Green function (docs/design.md 3.5, 5.1).

A source of unit strength at (0, 0, -c), phi_s = -1/(4 pi r), with the free-surface sources
solving the Kelvin condition -omega^2 phi + g phi_z = 0 (with the damping zone) for the
total potential. The exact potential on z = 0 (Wehausen & Laitone 1960, deep water, e^{+i
omega t}, outgoing waves) is

    phi = -(1/4 pi) [2/r1 + 2K PV int_0^inf e^{-k c} J0(k R)/(k - K) dk - 2 pi i K e^{-K c} J0(K R)],

r1 = sqrt(R^2 + c^2), K = omega^2/g. The grid is the polar grid around a vanishing waterline
circle (radius 0.02 m), so no hull takes part.
"""

import math

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import j0

import jaxses.hydro as H
from jaxses.hydro._rankine import assemble, assemble_points

G = 9.81
K, C = 3.0, 0.5


def _exact(R):
    pv = quad(lambda k: math.exp(-k * C) * j0(k * R), 0.0, K + 60.0 / C, weight="cauchy", wvar=K,
              limit=400)[0]
    return -(2.0 / math.hypot(R, C) + 2 * K * pv - 2j * math.pi * K * math.exp(-K * C) * j0(K * R)) / (4 * math.pi)


def _ratio(alpha, ppw):
    """Computed / exact potential on the free surface at the collocation points of one
    azimuth sector, outside the damping zone; returns (R, ratio)."""
    w = math.sqrt(K * G)
    fs = H.free_surface_grid(H.hemisphere(0.02, 2, 32), w, panels_per_wavelength=ppw, n_wavelengths=3.0,
                             beach_wavelengths=1.5, min_extent=0.0)
    P = np.asarray(fs.mesh.centers)
    nf = P.shape[0]
    ez = jnp.tile(jnp.array([0.0, 0.0, 1.0]), (nf, 1))
    if alpha > 0:
        area = fs.mesh.areas
        q = jnp.asarray(P).at[:, 2].set(alpha * jnp.sqrt(area))
        S, Dz, _ = assemble_points(jnp.asarray(P), ez, q, area)
    else:
        S, Dz, _ = assemble(jnp.asarray(P), ez, -jnp.ones(nf), fs.vertices)
    S, Dz = np.asarray(S), np.asarray(Dz)
    nu = w * np.asarray(fs.beach)
    d = P - np.array([0.0, 0.0, -C])
    r = np.linalg.norm(d, axis=1)
    phis, phisz = -1 / (4 * np.pi * r), d[:, 2] / (4 * np.pi * r**3)
    a = -w**2 + 1j * w * nu
    sig = np.linalg.solve(a[:, None] * S + G * Dz, -(a * phis + G * phisz))
    phi = S @ sig + phis
    R = np.hypot(P[:, 0], P[:, 1])
    sel = np.nonzero((np.abs(np.arctan2(P[:, 1], P[:, 0]) - np.pi / 2) < 0.1) & (np.asarray(fs.beach) == 0)
                     & (R > 0.1))[0]
    sel = sel[np.argsort(R[sel])][::3]
    return R[sel], np.array([phi[i] / _exact(R[i]) for i in sel])


def test_desingularised_point_source():
    """Free-surface sources raised 2 sqrt(A) (the solver's desingularise=2): measured at
    8 panels per wavelength, |phi|/|phi_exact| - 1 within 1.0% and the phase within 0.02 rad
    over the undamped 1.5 wavelengths."""
    R, q = _ratio(2.0, 8)
    print("R:", np.round(R, 2), "\n|ratio|-1:", np.round(np.abs(q) - 1, 4), "\nphase:", np.round(np.angle(q), 4))
    assert R.max() > 1.3 * (2 * np.pi / K)
    assert np.max(np.abs(np.abs(q) - 1)) < 0.015
    assert np.max(np.abs(np.angle(q))) < 0.03


@pytest.mark.slow
def test_surface_panels_point_source():
    """Constant-strength panels on z = 0 (desingularise=0), 10 panels per wavelength: the
    discrete dispersion error. Measured: amplitude -4.4% and phase drift up to 0.12 rad at
    1.5 wavelengths."""
    R, q = _ratio(0.0, 10)
    print("R:", np.round(R, 2), "\n|ratio|-1:", np.round(np.abs(q) - 1, 4), "\nphase:", np.round(np.angle(q), 4))
    assert np.max(np.abs(np.abs(q) - 1)) < 0.06
    assert np.max(np.abs(np.angle(q))) < 0.16


def test_desingularised_refused_at_forward_speed():
    with pytest.raises(ValueError, match="speed = 0 only"):
        H.solve(H.barge(2.0, 1.0, 0.5, nx=4, ny=2, nz=1), [3.0], speed=0.5, desingularise=2.0)
    with pytest.raises(ValueError, match=">= 0"):
        H.solve(H.barge(2.0, 1.0, 0.5, nx=4, ny=2, nz=1), [3.0], desingularise=-1.0)
