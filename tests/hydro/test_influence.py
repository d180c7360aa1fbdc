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


# ------------------------------------------------------------- fast assembly (issue 3)

PANELS = np.array([
    [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]],        # square
    [[0, 0, 0], [1, 0, 0], [1.2, 0.8, 0], [0, 1, 0]],    # skewed quadrilateral
    [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0]],        # triangle (repeated corner)
    [[0, 0, 0], [3, 0, 0], [3, 1, 0], [0, 1, 0]],        # 3:1 rectangle (stretched free-surface panel)
], float)


def _far_errors(ratio, n_dir=200):
    """Max relative error of the 2x2 Gauss I and |grad I - exact| / |exact| over PANELS at
    field points ratio panel diameters from the centroid in n_dir random directions."""
    from jaxses.hydro._influence import pair_integrals, pair_table
    rng = np.random.default_rng(0)
    d = rng.normal(size=(n_dir, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    eI = eg = 0.0
    for p in PANELS:
        cen = p.mean(0)
        diam = 2 * np.max(np.linalg.norm(p - cen, axis=1))
        Ie, ge, _, Ig, gg = pair_integrals(jnp.asarray(cen + ratio * diam * d),
                                           pair_table(jnp.asarray(np.repeat(p[None], n_dir, 0))))
        ge, gg = np.stack(ge, 1), np.stack(gg, 1)
        eI = max(eI, float(np.max(np.abs(np.asarray(Ig) / np.asarray(Ie) - 1))))
        eg = max(eg, float(np.max(np.linalg.norm(gg - ge, axis=1) / np.linalg.norm(ge, axis=1))))
    return eI, eg


def test_far_field_error_bound():
    """The Gauss far field against the exact integrals (themselves checked against brute
    quadrature above), at 3, 4, 6 and 10 panel diameters. Measured max errors (I, grad I):
    3: 9.5e-5, 3.8e-4; 4 (FAR_RATIO): 4.0e-5, 1.6e-4; 6: 1.2e-5, 4.7e-5; 10: 2.5e-6, 1.0e-5
    (the triangle is the worst panel)."""
    from jaxses.hydro._influence import FAR_RATIO
    errs = {r: _far_errors(r) for r in (3.0, 4.0, 6.0, 10.0)}
    print(errs)
    assert FAR_RATIO == 4.0
    assert errs[4.0][0] < 6e-5 and errs[4.0][1] < 2.5e-4
    for k in (0, 1):
        assert errs[3.0][k] > errs[4.0][k] > errs[6.0][k] > errs[10.0][k]
        assert errs[3.0][k] / errs[10.0][k] > 20


def test_pair_integrals_match_panel_integrals():
    """The vectorised pair form equals `panel_integrals` (exact and Gauss branches)."""
    from jaxses.hydro._influence import pair_integrals, pair_table
    rng = np.random.default_rng(1)
    V = jnp.asarray(PANELS[[0, 1, 2, 3, 1]] + rng.normal(scale=0.1, size=(5, 1, 3)))
    P = jnp.asarray(rng.normal(size=(5, 3)) * 2)
    Ie, ge, om, Ig, gg = pair_integrals(P, pair_table(V))
    for m in range(5):
        I0, g0, o0 = panel_integrals(P[m], V[m:m + 1], far_ratio=None)
        I1, g1, _ = panel_integrals(P[m], V[m:m + 1], far_ratio=0.0)     # Gauss everywhere
        np.testing.assert_allclose(float(Ie[m]), float(I0[0]), rtol=1e-13)
        np.testing.assert_allclose([float(g[m]) for g in ge], np.asarray(g0[0]), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(float(om[m]), float(o0[0]), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(float(Ig[m]), float(I1[0]), rtol=1e-13)
        np.testing.assert_allclose([float(g[m]) for g in gg], np.asarray(g1[0]), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("kw", [dict(), pytest.param(dict(depth=3.0), marks=pytest.mark.slow),
                                pytest.param(dict(hull_lid=False), marks=pytest.mark.slow),
                                pytest.param(dict(desingularise=2.0), marks=pytest.mark.slow)])
def test_near_pair_assembly_equals_dense_selection(kw):
    """`influence` with the static near-pair lists (exact on near pairs, Gauss far field as
    point sources) gives the matrices of the dense exact-or-Gauss selection to rounding
    (measured max |difference| / max |entry| <= 1.3e-15 on all three matrices), which also
    checks that `near_pairs` selects the same pairs as the distance criterion."""
    import jax

    import jaxses.hydro as H
    from jaxses.hydro._solve import influence, influence_near
    m = H.hemisphere(1.0, 6, 16)
    half = m.half()
    fs = H.free_surface_grid(m, 3.0, panels_per_wavelength=5, n_wavelengths=1.5)
    near = influence_near(half.vertices, fs.vertices, **kw)
    a = jax.jit(lambda h, f: influence(h, f, **kw))(half.vertices, fs.vertices)
    b = jax.jit(lambda h, f, n: influence(h, f, near=n, **kw))(half.vertices, fs.vertices, near)
    for x, y in zip(a, b):
        assert float(jnp.max(jnp.abs(x - y)) / jnp.max(jnp.abs(x))) < 1e-13
