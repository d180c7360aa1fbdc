"""Source-panel influence: exact Hess-Smith/Newman integrals vs brute-force quadrature."""

import jax.numpy as jnp
import numpy as np
import pytest

from jaxses.hydro._influence import panel_integrals

QUAD = jnp.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.2, 0.8, 0.0], [0.0, 1.0, 0.0]]])


def brute(P, v, n=600):
    u = (np.arange(n) + 0.5) / n
    U, V = [a.ravel() for a in np.meshgrid(u, u)]
    v0, v1, v2, v3 = [np.asarray(v[0, i]) for i in range(4)]
    X = ((1 - U) * (1 - V))[:, None] * v0 + (U * (1 - V))[:, None] * v1 + (U * V)[:, None] * v2 + ((1 - U) * V)[:, None] * v3
    Xu = (1 - V)[:, None] * (v1 - v0) + V[:, None] * (v2 - v3)
    Xv = (1 - U)[:, None] * (v3 - v0) + U[:, None] * (v2 - v1)
    J = np.linalg.norm(np.cross(Xu, Xv), axis=1) / n**2
    D = P - X
    r = np.linalg.norm(D, axis=1)
    return (J / r).sum(), -(J[:, None] * D / r[:, None] ** 3).sum(0)


@pytest.mark.parametrize("P", [[0.3, 0.4, 0.5], [0.5, 0.4, -0.3], [2.0, 1.5, 0.7], [1.1, -0.2, 0.05]])
def test_exact_vs_quadrature(P):
    P = np.array(P)
    I, g, _ = panel_integrals(jnp.asarray(P), QUAD, far_ratio=None)
    Ib, gb = brute(P, QUAD)
    assert abs(float(I[0]) / Ib - 1) < 2e-6
    np.testing.assert_allclose(np.asarray(g[0]), gb, rtol=3e-5, atol=3e-6)


def test_far_field_switch_is_accurate():
    P = jnp.array([9.0, 5.0, 3.0])
    I, g, _ = panel_integrals(P, QUAD, far_ratio=1.0)
    Ie, ge, _ = panel_integrals(P, QUAD, far_ratio=None)
    assert abs(float(I[0] / Ie[0]) - 1) < 1e-5
    np.testing.assert_allclose(np.asarray(g), np.asarray(ge), rtol=1e-4)


def test_triangle_and_self_term():
    tri = jnp.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 0.0]]])
    P = np.array([0.2, 0.3, 0.4])
    I, g, om = panel_integrals(jnp.asarray(P), tri, far_ratio=None)
    Ib, gb = brute(P, tri, n=800)
    assert abs(float(I[0]) / Ib - 1) < 1e-4
    # solid angle -> 2 pi just above the panel, so d(phi)/dn -> sigma/2
    _, _, om = panel_integrals(jnp.array([0.2, 0.3, 1e-9]), tri, far_ratio=None)
    assert abs(float(om[0]) - 2 * np.pi) < 1e-6
