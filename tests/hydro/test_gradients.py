"""jax.grad of coefficients vs central finite differences (docs/design.md 5.4; issue 3 item 5).

The free-surface grid is held fixed (built once) so the discrete problem is a smooth
function of omega, speed and draft; the linear solve is differentiated implicitly. Both
assemblies are checked: near=None (exact-or-Gauss selection per pair) and the near-pair
lists that `solve` uses (`influence_near` of the undisturbed hull, held fixed).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxses.hydro as H
from jaxses.hydro._rankine import upwind_dx
from jaxses.hydro._solve import influence_near

L, B = 2.0, 1.0


def _setup():
    m0 = H.barge(L, B, 0.5, nx=4, ny=2, nz=2)
    idx = np.nonzero(np.asarray(m0.centers)[:, 1] > 0)[0]
    fs = H.free_surface_grid(m0, 3.0, panels_per_wavelength=4, n_wavelengths=1.2, beach_wavelengths=1.0,
                             min_extent=1.0)
    cols, coef = upwind_dx(fs.vertices, fs.row_next, +1)
    return idx, fs, cols, coef


def _near(idx, fs):
    """The fast assembly's near-pair lists of the undisturbed hull (draft 0.5 m), held fixed."""
    return influence_near(H.barge(L, B, 0.5, nx=4, ny=2, nz=2).vertices[idx], fs.vertices)


def _a33(draft, omega, speed, idx, fs, cols, coef, part="A", near=None):
    hv = H.barge(L, B, draft, nx=4, ny=2, nz=2).vertices[idx]
    out = H.hydro_core(hv, fs.vertices, fs.beach, fs.cushion, cols, coef, omega, speed,
                       dofs=("heave", "pitch"), headings=("head",), near=near)
    F = out["F_rad"]
    if part == "A":
        return jnp.real(F[0, 0]) / omega**2
    if part == "B":
        return -jnp.imag(F[1, 1]) / omega
    return jnp.abs(out["X"][0, 0])


def _check(f, x, h):
    f = jax.jit(f)
    g = jax.jit(jax.grad(f))(x)
    fd = (f(x + h) - f(x - h)) / (2 * h)
    print("grad", float(g), "fd", float(fd), "rel", abs(float(g) / float(fd) - 1))
    assert abs(float(g) / float(fd) - 1) <= 1e-5, (float(g), float(fd))
    return float(g), float(fd)


def test_grad_omega():
    # measured rel. error 8.2e-8 (A33 w.r.t. omega)
    idx, fs, cols, coef = _setup()
    _check(lambda w: _a33(0.5, w, 0.0, idx, fs, cols, coef, "A"), 3.0, 1e-4)


@pytest.mark.slow
def test_grad_draft():
    # near=None (the default selection is the near-pair version below); measured rel. error 3.5e-13 (|X3| w.r.t. draft)
    idx, fs, cols, coef = _setup()
    _check(lambda d: _a33(d, 3.0, 0.0, idx, fs, cols, coef, "X"), 0.5, 1e-5)


def test_grad_draft_near_pairs():
    # the fast assembly of `solve`; measured rel. error 5.4e-11 (|X3| w.r.t. draft)
    idx, fs, cols, coef = _setup()
    near = _near(idx, fs)
    _check(lambda d: _a33(d, 3.0, 0.0, idx, fs, cols, coef, "X", near), 0.5, 1e-5)


@pytest.mark.slow
def test_grad_omega_speed_near_pairs():
    # measured rel. errors 8.2e-8 (A33 w.r.t. omega), 3.3e-10 (B55 w.r.t. U at 0.5 m/s)
    idx, fs, cols, coef = _setup()
    near = _near(idx, fs)
    _check(lambda w: _a33(0.5, w, 0.0, idx, fs, cols, coef, "A", near), 3.0, 1e-4)
    _check(lambda u: _a33(0.5, 3.0, u, idx, fs, cols, coef, "B", near), 0.5, 1e-5)


@pytest.mark.slow
def test_grad_draft_added_mass():
    # measured rel. error 4.5e-10
    idx, fs, cols, coef = _setup()
    _check(lambda d: _a33(d, 3.0, 0.0, idx, fs, cols, coef, "A"), 0.5, 1e-5)


@pytest.mark.slow
def test_grad_speed():
    # measured rel. error 1.0e-10 (B55 w.r.t. U at U = 0.5 m/s)
    idx, fs, cols, coef = _setup()
    _check(lambda u: _a33(0.5, 3.0, u, idx, fs, cols, coef, "B"), 0.5, 1e-5)
