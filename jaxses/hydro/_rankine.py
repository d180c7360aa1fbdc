"""Rankine source panel method in the frequency domain (docs/design.md 3.5).

Conventions (docs/design.md 2): x forward, y port, z up, origin on the calm water plane;
modes heave (eta3, up +) and pitch (eta5, bow down +, right-handed about +y); complex
amplitudes a(t) = Re{a e^{+i omega t}} with omega the encounter frequency [rad/s]; the ship
advances at U [m/s] along +x, so in the ship frame the water streams at -U x.

Unknowns: constant source strengths sigma [m/s] on the half hull (y > 0) and the half
free-surface grid; the port/starboard images, and for finite depth h the bottom images
(z -> -2h - z), are added to every influence coefficient.

* Hull (Neumann, with the uniform-stream m-terms of Ogilvie & Tuck / Newman 1978):
      d phi_j / dn = i omega n_j + U m_j,   n3 = n_z,  n5 = z n_x - x n_z,  m3 = 0,  m5 = n_z
  (m5 from -n.(W.grad)alpha with W = -U x and alpha = eta5 (z, 0, -x)).
* Free surface z = 0 (Kelvin condition with cushion term, docs/design.md 3.5), in the damping zone
  with the Rayleigh beach coefficient nu (Nakos 1990 style numerical beach):
      (i omega + nu - U d/dx)^2 phi + g d phi/dz = -(i omega - U d/dx) p_c H / rho
  d/dx by the upwind (upstream = +x) Lagrange differences of Dawson (1977) along grid rows.
* Pressure p = -rho (i omega - U d/dx) phi; force on the body F_k = -int p n_k dS, by default
  in the Tuck-theorem form F_k = rho int phi (i omega n_k - U m_k) dS (see `solve`)
  (n into the fluid); radiation F_kj = (omega^2 A_kj - i omega B_kj) eta_j.
* Incident wave (head seas, beta = pi): zeta = A cos(omega_e t + k x); potential
  phi_I = (i g A / omega_0) cosh k(z+h)/cosh kh e^{i k x}; omega_e = omega_0 + k U.
  Following seas (beta = 0): zeta = A cos(omega_e t - k x), omega_e = omega_0 - k U.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
from jax import lax

from ._influence import FAR_RATIO, gauss_points, pair_integrals, pair_table, panel_geometry, panel_integrals_pre

_INV4PI = 1.0 / (4.0 * math.pi)


def _images(verts, depth, lid=False, xp=jnp):
    """Source panel images: identity, port/starboard mirror, with ``lid`` the mirror images
    above the calm-water plane (z -> -z) of both, and for finite depth the bottom images of
    all of them (Newman 1986 for the panels; the image z -> -2h - z gives dphi/dz = 0 at
    z = -h). ``xp``: jax.numpy, or numpy for concrete arrays (`near_pairs`)."""
    my = xp.array([1.0, -1.0, 1.0])
    out = [verts, verts * my]
    if lid:
        out += [v * xp.array([1.0, 1.0, -1.0]) for v in out]
    if depth is not None and not math.isinf(depth):
        bz = xp.array([0.0, 0.0, -2.0 * depth])
        out += [v * xp.array([1.0, 1.0, -1.0]) + bz for v in out]
    return out


def near_pairs(col_pts, src_verts, depth=math.inf, lid=False, far_ratio=FAR_RATIO, chunk=2048):
    """Static near-pair list for `assemble`, from concrete geometry (NumPy, before tracing).

    The (collocation point i, source panel q) pairs with |P_i - c_q| <= far_ratio d_q, over
    the source images of `_images` (q = k ns + j for panel j of image k; c_q the mean of the
    corners, d_q twice the largest centroid-corner distance, as in `panel_integrals`): the
    pairs where `assemble` evaluates the exact integrals; all others get the 2x2 Gauss
    rule. Returns (rows (m,), q (m,), valid (m,)), m padded to a multiple of ``chunk``
    (padding repeats the first pair with valid = 0), so the shapes depend on the count only
    through m. The list is a discrete choice made once: jax.grad through `assemble` with it
    differentiates both formulas with the selection held fixed (as `jnp.where` does).
    """
    from scipy.spatial import cKDTree

    P = np.asarray(col_pts, dtype=float)
    V = np.concatenate(_images(np.asarray(src_verts, dtype=float), depth, lid, xp=np), axis=0)
    cen = V.mean(axis=1)
    rad = far_ratio * 2.0 * np.max(np.linalg.norm(V - cen[:, None, :], axis=-1), axis=1)
    # k-d tree ball query (Bentley 1975): for each source panel q the points within rad_q
    hits = cKDTree(P).query_ball_point(cen, r=rad, return_sorted=False)
    cnt = np.fromiter((len(h) for h in hits), int, len(hits))
    q = np.repeat(np.arange(len(hits)), cnt)
    rows = np.concatenate([np.asarray(h, int) for h in hits]) if cnt.sum() else np.zeros(0, int)
    order = np.lexsort((q, rows))                    # row-major: contiguous scatter targets
    rows, q = rows[order].astype(np.int32), q[order].astype(np.int32)
    m = rows.size
    mp = max(1, -(-m // chunk)) * chunk
    r0, q0 = (rows[0], q[0]) if m else (0, 0)
    valid = np.zeros(mp)
    valid[:m] = 1.0
    return (np.concatenate([rows, np.full(mp - m, r0, np.int32)]),
            np.concatenate([q, np.full(mp - m, q0, np.int32)]), valid)


def assemble(col_pts, col_nrm, side, src_verts, depth=math.inf, want_x=None, batch_size=32,
             lid=False, self_offset=0, near=None, chunk=2048):
    """Influence matrices of unit sources on collocation points.

    col_pts (Nc,3) [m], col_nrm (Nc,3) direction of the derivative, side (Nc,) +1 when the
    point is approached from the side its own panel normal points to (hull), -1 from the
    opposite side (free surface seen from the water); the first Nc source panels are the
    collocation panels themselves (self terms). Returns S (Nc,Ns) [m] potential per unit
    sigma, Dn (Nc,Ns) [-] derivative along col_nrm, and Dx (Nc,Ns) [-] the x-derivative.
    Self term: +-1/2 from the solid angle +-2 pi (Hess & Smith 1964).

    Exact panel integrals within `FAR_RATIO` panel diameters, the 2x2 Gauss rule beyond
    (`_influence`). ``near`` = None evaluates both for every pair and selects (any traced
    geometry); ``near`` = `near_pairs(col_pts, src_verts, depth, lid)` (concrete geometry;
    the list must match src_verts, depth and lid)
    evaluates the Gauss rule for every pair as N x 4 point sources and the exact integrals
    only on the listed pairs, added as (exact - Gauss) corrections: the same values to
    rounding (tests/hydro/test_influence.py), 6-8x faster (benchmarks/bench_hydro.py,
    hemisphere + free surface: N = 1024 / 2096 / 4336 in 0.18 / 0.64 / 3.64 s vs 1.13 / 5.07 /
    25.3 s on a shared 2-core machine).
    """
    imgs = _images(src_verts, depth, lid)
    if near is not None:
        if len(near) != 3:
            raise ValueError("near must be near_pairs(col_pts, src_verts, depth, lid): (rows, q, valid)")
        return _assemble_near(col_pts, col_nrm, side, imgs, near, self_offset, batch_size, chunk)
    geoms = [panel_geometry(V) for V in imgs]
    ns = src_verts.shape[0]
    # own-panel normals for the self term
    d1 = src_verts[:, 2] - src_verts[:, 0]
    d2 = src_verts[:, 3] - src_verts[:, 1]
    nrm = jnp.cross(d1, d2)
    nrm = nrm / jnp.linalg.norm(nrm, axis=-1, keepdims=True)
    jidx = jnp.arange(ns) + self_offset

    def row(args):
        P, nP, i, sd = args
        S = jnp.zeros(ns)
        G = jnp.zeros((ns, 3))
        for k, (V, geo) in enumerate(zip(imgs, geoms)):
            I, g, om = panel_integrals_pre(P, V, geo)
            if k == 0:
                om_fix = jnp.where(jidx == i, 2.0 * jnp.pi * sd, om)
                g = g + ((om - om_fix) * (jidx == i))[:, None] * nrm
            S = S - _INV4PI * I
            G = G - _INV4PI * g
        return S, G @ nP, G[:, 0]

    nc = col_pts.shape[0]
    idx = jnp.arange(nc)
    S, Dn, Dx = lax.map(row, (col_pts, col_nrm, idx, side), batch_size=batch_size)
    return S, Dn, Dx


def _assemble_near(col_pts, col_nrm, side, imgs, near, self_offset, batch_size, chunk):
    """`assemble` with a static near-pair list: Gauss far field for all pairs, exact near."""
    rows, q, valid = (jnp.asarray(a) for a in near)
    ns = imgs[0].shape[0]
    XW = [gauss_points(V) for V in imgs]
    Q = jnp.concatenate([X.transpose(1, 0, 2) for X, _ in XW], axis=0)      # (4 nimg, ns, 3)
    W = jnp.concatenate([w.T for _, w in XW], axis=0)                       # (4 nimg, ns)
    Qx, Qy, Qz = Q[..., 0], Q[..., 1], Q[..., 2]

    def row(args):
        # point sources W/|P - Q|: S = -(1/4pi) sum W/r, grad = (1/4pi) sum W (P - Q)/r^3
        P, nP = args
        dx, dy, dz = P[0] - Qx, P[1] - Qy, P[2] - Qz
        ir = lax.rsqrt(dx * dx + dy * dy + dz * dz)
        wir = W * ir
        wir3 = wir * ir * ir
        return (-_INV4PI * jnp.sum(wir, axis=0),
                _INV4PI * jnp.sum(wir3 * (dx * nP[0] + dy * nP[1] + dz * nP[2]), axis=0),
                _INV4PI * jnp.sum(wir3 * dx, axis=0))

    S, Dn, Dx = lax.map(row, (col_pts, col_nrm), batch_size=batch_size)
    T = jnp.concatenate([pair_table(V) for V in imgs], axis=0)             # (nimg ns, 47)

    def pairs(args):
        r, qq, val = args
        Tq = T[qq]
        Ie, ge, om, Ig, gg = pair_integrals(col_pts[r], Tq)
        # self term (image 0 only): solid angle 2 pi on the side the point is approached from
        me = ((qq < ns) & (qq + self_offset == r)) * (om - 2.0 * jnp.pi * side[r])
        dG = [ge[a] - gg[a] + me * Tq[:, 12 + a] for a in range(3)]
        nP = col_nrm[r]
        w = -_INV4PI * val
        return (w * (Ie - Ig), w * (dG[0] * nP[:, 0] + dG[1] * nP[:, 1] + dG[2] * nP[:, 2]), w * dG[0])

    c = min(chunk, rows.shape[0])
    if rows.shape[0] % c:
        raise ValueError("near list length must be a multiple of chunk; build it with near_pairs")
    dS, dDn, dDx = lax.map(pairs, (rows.reshape(-1, c), q.reshape(-1, c), valid.reshape(-1, c)))
    j = q % ns
    S = S.at[rows, j].add(dS.ravel())
    Dn = Dn.at[rows, j].add(dDn.ravel())
    Dx = Dx.at[rows, j].add(dDx.ravel())
    return S, Dn, Dx


def _point_images(pts, depth):
    """Images of point sources: identity, port/starboard mirror, and for finite depth the
    bottom images z -> -2h - z of both (as `_images`)."""
    my = jnp.array([1.0, -1.0, 1.0])
    out = [pts, pts * my]
    if depth is not None and not math.isinf(depth):
        out += [q.at[:, 2].set(-2.0 * depth - q[:, 2]) for q in (pts, pts * my)]
    return out


def assemble_points(col_pts, col_nrm, src_pts, weights, depth=math.inf, batch_size=256):
    """Influence matrices of desingularised point sources on collocation points.

    A point source at Q_j with weight w_j [m^2] (its panel's area) and strength sigma_j [m/s]
    induces phi(P) = -(1/4 pi) w_j sigma_j / |P - Q_j| (the convention of `_influence`),
    grad phi = (1/4 pi) w_j sigma_j (P - Q_j) / |P - Q_j|^3. The sources lie above the free
    surface (Cao, Schultz & Beck 1991; Raven 1996), so no term is singular and no self term
    exists. col_pts (Nc,3) [m], col_nrm (Nc,3), src_pts (Nq,3) [m], weights (Nq,) [m^2].
    Returns S (Nc,Nq) [m], Dn (Nc,Nq) [-] along col_nrm, Dx (Nc,Nq) [-].
    """
    imgs = _point_images(src_pts, depth)

    def row(args):
        P, nP = args
        S = jnp.zeros(src_pts.shape[0])
        G = jnp.zeros(src_pts.shape)
        for Q in imgs:
            D = P[None, :] - Q
            r2 = jnp.sum(D * D, axis=-1)
            ir = 1.0 / jnp.sqrt(r2)
            S = S - _INV4PI * weights * ir
            G = G + (_INV4PI * weights * ir**3)[:, None] * D
        return S, G @ nP, G[:, 0]

    return lax.map(row, (col_pts, col_nrm), batch_size=batch_size)


def dispersion_k(omega, depth, g):
    """Wavenumber [1/m] from omega^2 = g k tanh(k h) (docs/design.md 2): Newton iterations without
    gradient, then one differentiable Newton step, which gives the exact implicit derivative."""
    if depth is None or math.isinf(depth):
        return omega**2 / g
    w0 = lax.stop_gradient(omega)
    k = jnp.maximum(w0**2 / g, w0 / jnp.sqrt(g * depth))

    def body(_, k):
        t = jnp.tanh(k * depth)
        return k - (g * k * t - w0**2) / (g * t + g * k * depth * (1 - t * t))

    k = lax.fori_loop(0, 60, body, k)
    k = lax.stop_gradient(k)
    t = jnp.tanh(k * depth)
    return k - (g * k * t - omega**2) / (g * t + g * k * depth * (1 - t * t))


def upwind_dx(fs_vertices, row_next, sign):
    """Sparse upwind x-derivative on free-surface rows (Dawson 1977): for a stream at -U x
    (sign = +1, U > 0) the upstream neighbours are ahead (+x). Returns (cols (m,3), coef (m,4))
    with d/dx f_i = coef[:,0] f_i + sum_s coef[:,s+1] f_{cols[:,s]}; second-order Lagrange on
    (i, i+1, i+2), first order at the row ends, zero at the last panel. [1/m]
    """
    xc = np.asarray(fs_vertices)[:, :, 0].mean(axis=1)
    m = xc.shape[0]
    nxt = np.asarray(row_next)
    cols = np.where(nxt >= 0, nxt, 0)
    coef = np.zeros((m, 4))
    have2 = (nxt[:, 0] >= 0) & (nxt[:, 1] >= 0)
    have1 = (nxt[:, 0] >= 0) & ~have2
    x0 = xc
    x1 = xc[cols[:, 0]]
    x2 = xc[cols[:, 1]]
    h1 = x1 - x0
    h2 = x2 - x0
    with np.errstate(divide="ignore", invalid="ignore"):
        c0 = -(h1 + h2) / (h1 * h2)
        c1 = h2 / (h1 * (h2 - h1))
        c2 = -h1 / (h2 * (h2 - h1))
    coef[have2, 0] = c0[have2]; coef[have2, 1] = c1[have2]; coef[have2, 2] = c2[have2]
    coef[have1, 0] = -1.0 / h1[have1]; coef[have1, 1] = 1.0 / h1[have1]
    if sign < 0:
        raise NotImplementedError("negative speed: mirror the hull in x instead")
    return jnp.asarray(cols), jnp.asarray(coef)


def central_dx(fs_vertices, row_next):
    """Centred second-order x-derivative along free-surface rows (non-uniform Lagrange on
    (i-1, i, i+1)); one-sided first order at the row ends. Same (cols, coef) format as
    `upwind_dx`. Used where tau = U omega/g < 1/4 (the damping zone provides the radiation
    condition there, docs/design.md 3.5). [1/m]"""
    xc = np.asarray(fs_vertices)[:, :, 0].mean(axis=1)
    m = xc.shape[0]
    nxt = np.asarray(row_next)[:, 0]
    prv = -np.ones(m, int)
    ok = nxt >= 0
    prv[nxt[ok]] = np.nonzero(ok)[0]
    cols = np.zeros((m, 3), int)
    coef = np.zeros((m, 4))
    both = (nxt >= 0) & (prv >= 0)
    onlyn = (nxt >= 0) & (prv < 0)
    onlyp = (nxt < 0) & (prv >= 0)
    cols[:, 0] = np.where(prv >= 0, prv, 0)
    cols[:, 1] = np.where(nxt >= 0, nxt, 0)
    hm = xc - xc[cols[:, 0]]
    hp = xc[cols[:, 1]] - xc
    with np.errstate(divide="ignore", invalid="ignore"):
        cm = -hp / (hm * (hm + hp))
        cp = hm / (hp * (hm + hp))
        c0 = (hp - hm) / (hm * hp)
    coef[both, 0] = c0[both]; coef[both, 1] = cm[both]; coef[both, 2] = cp[both]
    coef[onlyn, 0] = -1.0 / hp[onlyn]; coef[onlyn, 2] = 1.0 / hp[onlyn]
    coef[onlyp, 0] = 1.0 / hm[onlyp]; coef[onlyp, 1] = -1.0 / hm[onlyp]
    return jnp.asarray(cols), jnp.asarray(coef)


def apply_dx(cols, coef, F):
    """Apply the sparse upwind derivative to F (m, ...)."""
    out = coef[:, 0].reshape((-1,) + (1,) * (F.ndim - 1)) * F
    for s in range(3):
        out = out + coef[:, s + 1].reshape((-1,) + (1,) * (F.ndim - 1)) * F[cols[:, s]]
    return out


def lu_solve_implicit(A, B):
    """Solve A X = B with an LU factorisation, differentiated implicitly through
    lax.custom_linear_solve (the factorisation itself carries no gradient)."""
    lu, piv = jax.scipy.linalg.lu_factor(lax.stop_gradient(A))

    def mv(x):
        return A @ x

    def solve(_, b):
        return jax.scipy.linalg.lu_solve((lu, piv), b)

    def tsolve(_, b):
        return jax.scipy.linalg.lu_solve((lu, piv), b, trans=1)

    X = lax.custom_linear_solve(mv, B, solve=solve, transpose_solve=tsolve)
    return X, (lu, piv)


def condition_estimate(A, lu_piv, iters=4):
    """Lower-bound estimate of the 1-norm condition number ||A||_1 ||A^-1||_1
    (Hager 1984 / Higham 1988 power-type estimator using the LU factors)."""
    A = lax.stop_gradient(A)
    n = A.shape[0]
    lu, piv = lax.stop_gradient(lu_piv[0]), lax.stop_gradient(lu_piv[1])
    x = jnp.ones(n, A.dtype) / n
    est = jnp.array(0.0)
    for _ in range(iters):
        y = jax.scipy.linalg.lu_solve((lu, piv), x)
        est = jnp.maximum(est, jnp.sum(jnp.abs(y)))
        xi = jnp.where(jnp.abs(y) > 0, y / jnp.where(jnp.abs(y) > 0, jnp.abs(y), 1.0), 1.0)
        z = jax.scipy.linalg.lu_solve((lu, piv), xi, trans=2)
        j = jnp.argmax(jnp.abs(z))
        x = jnp.zeros(n, A.dtype).at[j].set(1.0)
    return est * jnp.max(jnp.sum(jnp.abs(A), axis=0))
