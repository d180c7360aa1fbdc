"""Near-singular systems are detected and reported in words (issue 3, bad input)."""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxses.hydro as H
from jaxses.hydro import _solve
from jaxses.hydro._rankine import condition_estimate


def test_condition_estimate_bounds():
    rng = np.random.default_rng(0)
    U, _ = np.linalg.qr(rng.normal(size=(60, 60)))
    V, _ = np.linalg.qr(rng.normal(size=(60, 60)))
    A = (U * np.logspace(0, -9, 60)) @ V.T + 0j
    import jax.scipy.linalg as jsl
    est = float(condition_estimate(jnp.asarray(A), jsl.lu_factor(jnp.asarray(A))))
    true = np.linalg.cond(A, 1)
    assert true / 10 < est <= true * (1 + 1e-8)


def test_near_singular_warns(monkeypatch):
    monkeypatch.setattr(_solve, "COND_LIMIT", 1.0)
    m = H.barge(2.0, 1.0, 0.5, nx=4, ny=2, nz=1)
    fs = H.free_surface_grid(m, 4.0, panels_per_wavelength=4, n_wavelengths=1.0, beach_wavelengths=0.5,
                             min_extent=0.5)
    with pytest.warns(RuntimeWarning, match="near-singular"):
        ds = H.solve(m, [4.0], free_surface=fs, wave_directions=("head",))
    assert float(ds.condition_estimate[0]) > 1.0
