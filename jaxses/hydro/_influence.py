"""Influence coefficients of constant-strength flat source panels (DESIGN section 3.5).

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

Far field: beyond ``far_ratio`` panel diameters the exact formulas are replaced by a 2x2
Gauss quadrature of 1/r (error O((d/R)^4)), which is smooth and cheaper to differentiate.

Units: lengths in m; I in m; grad I dimensionless; Omega in sr.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

_EPS = 1e-14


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
    """Exact I, grad I, Omega for one point P (3,) and panels (n,...)."""
    R = verts - P[None, None, :]                     # (n,4,3) vectors P -> V_k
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
    """2x2 Gauss quadrature of 1/r over bilinear quadrilaterals (far field)."""
    u = jnp.array([_GP[0], _GP[1], _GP[0], _GP[1]])
    v = jnp.array([_GP[0], _GP[0], _GP[1], _GP[1]])
    v0, v1, v2, v3 = verts[:, 0], verts[:, 1], verts[:, 2], verts[:, 3]
    # bilinear map X(u,v) and its Jacobian
    X = ((1 - u)[None, :, None] * (1 - v)[None, :, None] * v0[:, None] + u[None, :, None] * (1 - v)[None, :, None] * v1[:, None]
         + u[None, :, None] * v[None, :, None] * v2[:, None] + (1 - u)[None, :, None] * v[None, :, None] * v3[:, None])
    Xu = (1 - v)[None, :, None] * (v1 - v0)[:, None] + v[None, :, None] * (v2 - v3)[:, None]
    Xv = (1 - u)[None, :, None] * (v3 - v0)[:, None] + u[None, :, None] * (v2 - v1)[:, None]
    J = jnp.linalg.norm(jnp.cross(Xu, Xv), axis=-1) * 0.25      # weight 1/4 each
    D = P[None, None, :] - X
    rr = jnp.linalg.norm(D, axis=-1)
    I = jnp.sum(J / rr, axis=1)
    gradI = -jnp.sum((J / rr**3)[..., None] * D, axis=1)
    return I, gradI


def panel_geometry(verts):
    """Per-panel data reused for every field point: (normal, edge normals, edge lengths,
    centroid, diameter) [-, -, m, m, m]."""
    nrm, nu, dk = _panel_geometry(verts)
    cen = jnp.mean(verts, axis=1)
    diam = jnp.max(jnp.linalg.norm(verts - cen[:, None, :], axis=-1), axis=1) * 2.0
    return nrm, nu, dk, cen, diam


def panel_integrals_pre(P, verts, geom, far_ratio=6.0):
    """`panel_integrals` with the panel geometry precomputed by `panel_geometry`."""
    nrm, nu, dk, cen, diam = geom
    Ie, ge, om = _exact(P, verts, nrm, nu, dk)
    if far_ratio is None:
        return Ie, ge, om
    dist = jnp.linalg.norm(P[None, :] - cen, axis=-1)
    far = dist > far_ratio * diam
    Pf = jnp.where(far[:, None], P[None, :], P[None, :] + 10.0 * diam[:, None] + 1.0)
    Ig, gg = _gauss_many(Pf, verts)
    return jnp.where(far, Ig, Ie), jnp.where(far[:, None], gg, ge), om


def _gauss_many(Pf, verts):
    """2x2 Gauss quadrature of 1/r for panel j seen from its own point Pf[j]."""
    u = jnp.array([_GP[0], _GP[1], _GP[0], _GP[1]])
    v = jnp.array([_GP[0], _GP[0], _GP[1], _GP[1]])
    v0, v1, v2, v3 = verts[:, 0], verts[:, 1], verts[:, 2], verts[:, 3]
    uu, vv = u[None, :, None], v[None, :, None]
    X = ((1 - uu) * (1 - vv) * v0[:, None] + uu * (1 - vv) * v1[:, None]
         + uu * vv * v2[:, None] + (1 - uu) * vv * v3[:, None])
    Xu = (1 - vv) * (v1 - v0)[:, None] + vv * (v2 - v3)[:, None]
    Xv = (1 - uu) * (v3 - v0)[:, None] + uu * (v2 - v1)[:, None]
    J = jnp.linalg.norm(jnp.cross(Xu, Xv), axis=-1) * 0.25
    D = Pf[:, None, :] - X
    rr = jnp.linalg.norm(D, axis=-1)
    return jnp.sum(J / rr, axis=1), -jnp.sum((J / rr**3)[..., None] * D, axis=1)


def panel_integrals(P, verts, far_ratio=6.0):
    """I(P), grad I(P) and the solid angle for one field point P and all panels.

    P: (3,) [m]; verts: (n,4,3) [m]. Returns I (n,) [m], gradI (n,3) [-], Omega (n,) [sr].
    Exact (Hess & Smith 1964 / Newman 1986) within ``far_ratio`` panel diameters, 2x2 Gauss
    beyond. Both branches are evaluated and selected with jnp.where (no Python control flow
    on traced values); the far branch is finite everywhere away from its own points.
    """
    nrm, nu, dk = _panel_geometry(verts)
    Ie, ge, om = _exact(P, verts, nrm, nu, dk)
    if far_ratio is None:
        return Ie, ge, om
    cen = jnp.mean(verts, axis=1)
    diam = jnp.max(jnp.linalg.norm(verts - cen[:, None, :], axis=-1), axis=1) * 2.0
    dist = jnp.linalg.norm(P[None, :] - cen, axis=-1)
    far = dist > far_ratio * diam
    # keep the far branch finite where unused (P may coincide with a Gauss point)
    Pf = jnp.where(far[:, None], P[None, :], P[None, :] + 10.0 * diam[:, None] + 1.0)
    Ig, gg = jax.vmap(lambda p, v: _gauss(p, v[None]))(Pf, verts)
    Ig, gg = Ig[:, 0], gg[:, 0]
    I = jnp.where(far, Ig, Ie)
    g = jnp.where(far[:, None], gg, ge)
    return I, g, om
