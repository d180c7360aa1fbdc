"""Influence coefficients of constant-strength flat source panels (docs/design.md 3.5).

Convention: a source sheet of strength sigma [m/s] on panel S induces the potential

    phi(P) = -(1/4 pi) * integral_S sigma / |P - xi| dS        [m^2/s]

so that a positive source pushes fluid away from the panel; approaching the panel
from the side its normal points to, d(phi)/dn -> +sigma/2 (the self term).

The integral I(P) = integral_S dS/|P - xi| of a planar polygon is evaluated exactly
(Hess & Smith 1964; Newman 1986, "Distributions of sources and normal dipoles over a
quadrilateral panel", J. Eng. Math. 20):

    I = sum_k q_k L_k - z * Omega
    grad I = -sum_k nu_k L_k - Omega * n

with, for edge k from vertex V_k to V_{k+1} (length d_k, in-plane outward normal nu_k),
q_k = (V_k - P).nu_k, L_k = ln[(r_k + r_{k+1} + d_k) / (r_k + r_{k+1} - d_k)],
z = (P - V_0).n the signed distance to the panel plane and Omega the signed solid angle
the panel subtends at P (positive on the side n points to), computed for each of the two
triangles of the quadrilateral by the Van Oosterom & Strackee (1983) formula. The dipole
(normal doublet) potential of unit strength is Omega/(4 pi) (Newman 1986), returned as well.

Far field: beyond ``far_ratio`` panel diameters (default `FAR_RATIO` = 4) the exact formulas
are replaced by a 2x2 Gauss quadrature of 1/r, which is smooth and cheaper to evaluate.
Measured against the exact integrals (tests/hydro/test_influence.py, square, skewed,
triangular and 3:1 panels, 200 directions): max relative error of I / grad I 9.5e-5 / 3.8e-4
at 3 diameters, 4.0e-5 / 1.6e-4 at 4, 1.2e-5 / 4.7e-5 at 6, 2.5e-6 / 1.0e-5 at 10 (the
triangle is the worst panel). The fast assembly (`jaxses.hydro._rankine.assemble` with a
near-pair list) evaluates the Gauss rule for all pairs as point sources and the exact
integrals only on the near pairs (`pair_integrals`).

Units: lengths in m; I in m; grad I dimensionless; Omega in sr.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax import lax

_EPS = 1e-14
FAR_RATIO = 4.0   # exact integrals within this many panel diameters, 2x2 Gauss beyond


def _panel_geometry(verts):
    """Centroid-independent geometric data of quadrilateral panels.

    verts: (n, 4, 3) corners [m], ordered counter-clockwise seen from the side the normal
    points to. Returns normal (n,3), edge outward normals nu (n,4,3), edge lengths (n,4).
    """
    d1 = verts[:, 2] - verts[:, 0]
    d2 = verts[:, 3] - verts[:, 1]
    nrm = jnp.cross(d1, d2)
    nrm = nrm / jnp.linalg.norm(nrm, axis=-1, keepdims=True)
    edges = jnp.roll(verts, -1, axis=1) - verts
    dk = jnp.linalg.norm(edges, axis=-1)
    safe = jnp.where(dk > _EPS, dk, 1.0)
    nu = jnp.cross(edges, nrm[:, None, :]) / safe[..., None]
    nu = jnp.where((dk > _EPS)[..., None], nu, 0.0)
    return nrm, nu, dk


def _solid_angle_tri(a, b, c):
    """Signed solid angle of triangle (a, b, c) (vectors from P to the corners) [sr].

    Van Oosterom & Strackee (1983): tan(Omega/2) = a.(b x c) / D. Positive when the
    corners are counter-clockwise seen from P's side opposite the normal, i.e. when P lies
    on the side the right-hand normal (b-a)x(c-a) points to.
    """
    la = jnp.linalg.norm(a, axis=-1)
    lb = jnp.linalg.norm(b, axis=-1)
    lc = jnp.linalg.norm(c, axis=-1)
    num = jnp.sum(a * jnp.cross(b, c), axis=-1)
    den = (la * lb * lc + jnp.sum(a * b, axis=-1) * lc + jnp.sum(a * c, axis=-1) * lb
           + jnp.sum(b * c, axis=-1) * la)
    # P on the far side of the normal gives num<0; the formula's orientation is such that
    # for a triangle seen counter-clockwise from +n a point above (+n side) has num<0.
    return -2.0 * jnp.arctan2(num, den)


def _exact(P, verts, nrm, nu, dk):
    """Exact I, grad I, Omega for one point P (3,) and panels (n,...), or for pairs: P (n,3)
    with panel n seen from P[n]."""
    R = verts - (P[None, None, :] if P.ndim == 1 else P[:, None, :])   # (n,4,3) P -> V_k
    r = jnp.linalg.norm(R, axis=-1)                  # (n,4)
    r1 = jnp.roll(r, -1, axis=1)
    s = r + r1
    L = jnp.log((s + dk + _EPS) / jnp.maximum(s - dk, _EPS))
    L = jnp.where(dk > _EPS, L, 0.0)
    q = jnp.sum(R * nu, axis=-1)                      # (V_k - P).nu_k
    z = -jnp.sum(R[:, 0] * nrm, axis=-1)              # (P - V0).n
    om = (_solid_angle_tri(R[:, 0], R[:, 1], R[:, 2])
          + _solid_angle_tri(R[:, 0], R[:, 2], R[:, 3]))
    I = jnp.sum(q * L, axis=-1) - z * om
    gradI = -jnp.sum(nu * L[..., None], axis=1) - om[:, None] * nrm
    return I, gradI, om


_GP = 0.5 * (1.0 + jnp.array([-1.0, 1.0]) / jnp.sqrt(3.0))


def _gauss(P, verts):
    """2x2 Gauss quadrature of 1/r over bilinear quadrilaterals (far field): I (n,) and grad I
    (n,3) for one field point P (3,), or for pairs with panel n seen from P[n] (P (n,3));
    nodes and weights from `gauss_points`."""
    X, J = gauss_points(verts)
    D = (P[None, None, :] if P.ndim == 1 else P[:, None, :]) - X
    rr = jnp.linalg.norm(D, axis=-1)
    I = jnp.sum(J / rr, axis=1)
    gradI = -jnp.sum((J / rr**3)[..., None] * D, axis=1)
    return I, gradI


def gauss_points(verts):
    """Nodes (n,4,3) [m] and weights (n,4) [m^2] of the 2x2 Gauss-Legendre product rule on
    the bilinear map X(u,v) of each quadrilateral, u, v in [0,1] (Abramowitz & Stegun 1964,
    25.4.29; weight |X_u x X_v|/4 per node). Independent of the field point, so the far
    field of N panels is N x 4 point sources."""
    u = jnp.array([_GP[0], _GP[1], _GP[0], _GP[1]])[None, :, None]
    v = jnp.array([_GP[0], _GP[0], _GP[1], _GP[1]])[None, :, None]
    v0, v1, v2, v3 = (verts[:, k][:, None] for k in range(4))
    X = (1 - u) * (1 - v) * v0 + u * (1 - v) * v1 + u * v * v2 + (1 - u) * v * v3
    Xu = (1 - v) * (v1 - v0) + v * (v2 - v3)
    Xv = (1 - u) * (v3 - v0) + u * (v2 - v1)
    return X, jnp.linalg.norm(jnp.cross(Xu, Xv), axis=-1) * 0.25


def pair_table(verts):
    """Per-panel data for `pair_integrals`, packed as rows (n, 47): corners (12), unit normal
    (3), edge outward normals (12), edge lengths (4), `gauss_points` nodes (12) and weights
    (4). One row gather per pair fetches everything."""
    n = verts.shape[0]
    nrm, nu, dk = _panel_geometry(verts)
    X, W = gauss_points(verts)
    return jnp.concatenate([verts.reshape(n, 12), nrm, nu.reshape(n, 12), dk, X.reshape(n, 12), W],
                           axis=1)


def _tri_soa(a, b, c):
    """`_solid_angle_tri` with coordinates as tuples of arrays (x, y, z)."""
    dot = lambda u, v: u[0] * v[0] + u[1] * v[1] + u[2] * v[2]
    nrm = lambda u: jnp.sqrt(dot(u, u))
    la, lb, lc = nrm(a), nrm(b), nrm(c)
    bxc = (b[1] * c[2] - b[2] * c[1], b[2] * c[0] - b[0] * c[2], b[0] * c[1] - b[1] * c[0])
    den = la * lb * lc + dot(a, b) * lc + dot(a, c) * lb + dot(b, c) * la
    return -2.0 * jnp.arctan2(dot(a, bxc), den)


def pair_integrals(P, T):
    """Exact and 2x2-Gauss integrals for pairs: field point P[m] (m,3) and the panel whose
    `pair_table` row is T[m] (m,47). Same formulas as `_exact` and `gauss_points`, written
    on coordinate arrays (x, y, z separately, pairs along the last axis) so that XLA
    vectorises them. Returns I_exact (m,), grad I_exact (3 arrays (m,)), Omega (m,),
    I_gauss (m,), grad I_gauss (3 arrays (m,)). Used for the near pairs of the fast
    assembly (`jaxses.hydro._rankine.assemble`), where (exact - Gauss) corrects the Gauss
    far field."""
    t = T.T
    m = t.shape[1]
    V = t[0:12].reshape(4, 3, m)
    n = t[12:15]
    nu = t[15:27].reshape(4, 3, m)
    dk = t[27:31]
    X = t[31:43].reshape(4, 3, m)
    W = t[43:47]
    p = P.T
    R = [V[:, c] - p[c][None] for c in range(3)]                    # (4, m) each: P -> V_k
    r = jnp.sqrt(R[0] ** 2 + R[1] ** 2 + R[2] ** 2)
    s = r + jnp.roll(r, -1, axis=0)
    L = jnp.log((s + dk + _EPS) / jnp.maximum(s - dk, _EPS))
    L = jnp.where(dk > _EPS, L, 0.0)
    q = R[0] * nu[:, 0] + R[1] * nu[:, 1] + R[2] * nu[:, 2]
    z = -(R[0][0] * n[0] + R[1][0] * n[1] + R[2][0] * n[2])
    corner = lambda k: (R[0][k], R[1][k], R[2][k])
    om = _tri_soa(corner(0), corner(1), corner(2)) + _tri_soa(corner(0), corner(2), corner(3))
    Ie = jnp.sum(q * L, axis=0) - z * om
    ge = tuple(-jnp.sum(nu[:, c] * L, axis=0) - om * n[c] for c in range(3))
    D = [p[c][None] - X[:, c] for c in range(3)]
    ir = lax.rsqrt(D[0] ** 2 + D[1] ** 2 + D[2] ** 2)
    wir = W * ir
    wir3 = wir * ir * ir
    Ig = jnp.sum(wir, axis=0)
    gg = tuple(-jnp.sum(wir3 * D[c], axis=0) for c in range(3))
    return Ie, ge, om, Ig, gg


def panel_geometry(verts):
    """Per-panel data reused for every field point: (normal, edge normals, edge lengths,
    centroid, diameter) [-, -, m, m, m]."""
    nrm, nu, dk = _panel_geometry(verts)
    cen = jnp.mean(verts, axis=1)
    diam = jnp.max(jnp.linalg.norm(verts - cen[:, None, :], axis=-1), axis=1) * 2.0
    return nrm, nu, dk, cen, diam


def panel_integrals_pre(P, verts, geom, far_ratio=FAR_RATIO):
    """`panel_integrals` with the panel geometry precomputed by `panel_geometry`."""
    nrm, nu, dk, cen, diam = geom
    Ie, ge, om = _exact(P, verts, nrm, nu, dk)
    if far_ratio is None:
        return Ie, ge, om
    dist = jnp.linalg.norm(P[None, :] - cen, axis=-1)
    far = dist > far_ratio * diam
    Pf = jnp.where(far[:, None], P[None, :], P[None, :] + 10.0 * diam[:, None] + 1.0)
    Ig, gg = _gauss(Pf, verts)
    return jnp.where(far, Ig, Ie), jnp.where(far[:, None], gg, ge), om


def panel_integrals(P, verts, far_ratio=FAR_RATIO):
    """I(P), grad I(P) and the solid angle for one field point P and all panels.

    P: (3,) [m]; verts: (n,4,3) [m]. Returns I (n,) [m], gradI (n,3) [-], Omega (n,) [sr].
    Exact (Hess & Smith 1964 / Newman 1986) within ``far_ratio`` panel diameters, 2x2 Gauss
    beyond. Both branches are evaluated and selected with jnp.where (no Python control flow
    on traced values); the far branch is finite everywhere away from its own points.
    """
    return panel_integrals_pre(P, verts, panel_geometry(verts), far_ratio)
