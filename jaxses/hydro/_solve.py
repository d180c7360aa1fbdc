"""Frequency-domain radiation, diffraction and cushion-pressure problems (docs/design.md 3.5).

`solve` is the public entry; `hydro_core` is the pure, differentiable kernel (jax.grad with
respect to omega, speed and hull vertices works through it; the linear solve is
differentiated implicitly by lax.custom_linear_solve).

Conventions (docs/design.md 2): e^{+i omega t}; omega is the encounter frequency [rad/s];
heave up +, pitch bow-down + (n5 = z n_x - x n_z); forces on the body per unit motion
amplitude F_kj = omega^2 A_kj - i omega B_kj [N/m, N/rad, N m/m, N m/rad]; excitation per unit
wave amplitude [N/m, N m/m] with the incident wave zeta = A cos(omega t + k x) in head seas
(wave_direction = pi) and A cos(omega t - k x) in following seas (wave_direction = 0).
Capytaine's e^{-i omega t} results are the complex conjugates of these.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from ._freesurface import FreeSurface, check_encloses, free_surface_grid
from ._mesh import Mesh
from ._rankine import (
    FAR_RATIO,
    apply_dx,
    assemble,
    assemble_points,
    central_dx,
    condition_estimate,
    dispersion_k,
    lu_solve_implicit,
    near_pairs,
    upwind_dx,
)

_DOFS = ("heave", "pitch")
# A condition estimate above COND_LIMIT warns: LU with partial pivoting then bounds the solution's
# relative error by about cond x 2.2e-16 = 2e-6. Grids fine along the hulls reach 1e7-2e8 with results that
# converge between grids (docs/design.md 3.5): the discrete free-surface operator's own growth, not a
# singularity.
COND_LIMIT = 1e10


def _gen_normals(c, n, dofs):
    """Generalised normals n_j (docs/design.md 2): heave n_z; pitch (r x n)_y = z n_x - x n_z."""
    out = []
    for d in dofs:
        if d == "heave":
            out.append(n[:, 2])
        elif d == "pitch":
            out.append(c[:, 2] * n[:, 0] - c[:, 0] * n[:, 2])
        else:
            raise ValueError(f"unknown dof {d!r}; supported: heave, pitch")
    return jnp.stack(out, axis=1)


def _m_terms(n, dofs):
    """Uniform-stream m-terms (Ogilvie & Tuck 1969): m3 = 0, m5 = n_z (W = -U x)."""
    return jnp.stack([jnp.zeros_like(n[:, 2]) if d == "heave" else n[:, 2] for d in dofs], axis=1)


def omega0_from_encounter(omega_e, speed, depth, g, heading):
    """Absolute wave frequency omega_0 [rad/s] giving encounter omega_e (docs/design.md 2):
    head seas omega_e = omega_0 + k U, following omega_e = omega_0 - k U (the root with
    omega_0 < g/(2U) in deep water; NaN where none exists, tau = U omega_e/g > 1/4)."""
    s = 1.0 if heading == "head" else -1.0
    if isinstance(speed, (int, float)) and speed == 0.0:
        return omega_e
    if depth is None or math.isinf(depth):
        # omega_0 = 2 omega_e / (1 + sqrt(1 + 4 s U omega_e / g)): regular at U = 0
        disc = 1.0 + 4.0 * s * speed * omega_e / g
        return 2.0 * omega_e / (1.0 + jnp.sqrt(jnp.where(disc >= 0, disc, jnp.nan)))
    w = omega_e
    for _ in range(40):
        f = lambda w_: w_ + s * dispersion_k(w_, depth, g) * speed - omega_e
        fw, dfw = jax.jvp(f, (w,), (jnp.ones_like(w),))
        w = w - fw / dfw
    return w


def _collocation(hull_v, fs_v):
    """Collocation points (panel centroids, hull first), their normals and sides (`assemble`)."""
    hull = Mesh(hull_v)
    fsm = Mesh(fs_v)
    nf = fs_v.shape[0]
    col = jnp.concatenate([hull.centers, fsm.centers], axis=0)
    cn = jnp.concatenate([hull.normals, jnp.tile(jnp.array([0.0, 0.0, 1.0]), (nf, 1))], axis=0)
    side = jnp.concatenate([jnp.ones(hull_v.shape[0]), -jnp.ones(nf)])
    return col, cn, side


def _centroids_np(v):
    """`Mesh.centers` in NumPy (area-weighted centroid of the triangles 012 and 023) [m]."""
    a1 = 0.5 * np.linalg.norm(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]), axis=-1)
    a2 = 0.5 * np.linalg.norm(np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 0]), axis=-1)
    c1 = (v[:, 0] + v[:, 1] + v[:, 2]) / 3.0
    c2 = (v[:, 0] + v[:, 2] + v[:, 3]) / 3.0
    w = a1 + a2
    return (a1[:, None] * c1 + a2[:, None] * c2) / np.where(w > 0, w, 1.0)[:, None]


def influence_near(hull_v, fs_v, depth=math.inf, desingularise=0.0, hull_lid=True, far_ratio=FAR_RATIO):
    """The static near-pair lists (`near_pairs`) that `influence` (``near=``) and `hydro_core`
    use for the fast assembly, from concrete hull and free-surface vertices (NumPy; call it
    outside jit). Under jax.grad w.r.t. the geometry, pass the lists of the undisturbed
    geometry: the selection of exact vs Gauss pairs is then held fixed."""
    hull_v, fs_v = np.asarray(hull_v, dtype=float), np.asarray(fs_v, dtype=float)
    col = np.concatenate([_centroids_np(hull_v), _centroids_np(fs_v)], axis=0)
    if desingularise == 0 and not hull_lid:
        return (near_pairs(col, np.concatenate([hull_v, fs_v], axis=0), depth, far_ratio=far_ratio),)
    nh = near_pairs(col, hull_v, depth, lid=hull_lid, far_ratio=far_ratio)
    if desingularise > 0:
        return (nh,)
    return (nh, near_pairs(col, fs_v, depth, far_ratio=far_ratio))


def influence(hull_v, fs_v, depth=math.inf, desingularise=0.0, hull_lid=True, near=None):
    """Influence matrices of the hull and free-surface sources on the hull and free-surface
    collocation points (panel centroids; hull first): S [m] potential, Dn [-] derivative
    along the collocation normal (hull: into the water; free surface: +z), Dx [-] the
    x-derivative, each (nb + nf, nb + nf) per unit source strength [m/s].

    * Hull: constant-strength flat source panels (`assemble`), with the port/starboard
      images and, when ``hull_lid``, their mirror images above the calm-water plane
      (z -> -z). A source and its mirror give d phi/dz = 0 on z = 0, so the hull sheet no
      longer ends at the waterline: a sheet that ends induces a logarithmically singular
      velocity along itself at its edge, i.e. a singular d phi/dz at the free-surface
      collocation points next to the hull, which the free-surface sources cannot cancel.
      The images lie outside the fluid, so the representation stays complete. Measured on
      the 8x4x3 barge at omega = 3 rad/s vs Capytaine: B55 error +11.1% without, 0.0% with
      the lid images (tests/hydro/test_capytaine.py).
    * Free surface, ``desingularise`` = 0: constant-strength source panels on z = 0 (Hess &
      Smith 1964 self term -sigma/2). ``desingularise`` = alpha > 0: point sources raised
      alpha sqrt(A_j) above the panel centroids, A_j the panel area as weight
      (desingularised method of Cao, Schultz & Beck 1991, Raven 1996); no self term, and
      phi_z/phi of a wave is no longer set by the panel's own strength alone, which removes
      most of the discrete-dispersion error of the constant panels (measured with a source
      under the free surface against the exact wave Green function, K = 3, 10 panels per
      wavelength: wave amplitude error -4% with panels, <1% with alpha = 2;
      tests/hydro/test_freesurface.py).

    ``near``: None evaluates the exact panel integrals and the Gauss far field for every pair
    and selects (works for any traced geometry); `influence_near` of concrete vertices gives
    the same matrices to rounding with the exact integrals on the near pairs only (`assemble`;
    measured speed-up in benchmarks/bench_hydro.py).
    """
    fsm = Mesh(fs_v)
    nb = hull_v.shape[0]
    cf, af = fsm.centers, fsm.areas
    col, cn, side = _collocation(hull_v, fs_v)
    nr = (None, None) if near is None else tuple(near) + (None,)
    if desingularise == 0 and not hull_lid:
        return assemble(col, cn, side, jnp.concatenate([hull_v, fs_v], axis=0), depth, near=nr[0])
    Sh, Dnh, Dxh = assemble(col, cn, side, hull_v, depth, lid=hull_lid, near=nr[0])
    if desingularise > 0:
        q = cf.at[:, 2].set(desingularise * jnp.sqrt(af))
        Sq, Dnq, Dxq = assemble_points(col, cn, q, af, depth)
    else:
        Sq, Dnq, Dxq = assemble(col, cn, side, fs_v, depth, self_offset=nb, near=nr[1])
    return (jnp.concatenate([Sh, Sq], axis=1), jnp.concatenate([Dnh, Dnq], axis=1),
            jnp.concatenate([Dxh, Dxq], axis=1))


def incident_wave(ch, nh, omega, speed, depth, g, headings):
    """Incident regular wave of unit amplitude at encounter frequency omega [rad/s] on the panel centres
    ch (n, 3) with normals nh: per heading (phi_I, d phi_I/dx, d phi_I/dn), phi_I = (i g / w_0) f(z) e^{i k x}
    (head seas; e^{-i k x} following), f = e^{k z} (deep) or cosh k(z + h) / cosh k h, w_0 the wave
    frequency of that encounter frequency (docs/design.md 2, 3.5)."""
    inc = []
    for hd in headings:
        w0 = omega0_from_encounter(omega, speed, depth, g, hd)
        kk = dispersion_k(w0, depth, g)
        kx = 1.0 if hd == "head" else -1.0          # e^{i kx k x}
        if depth is None or math.isinf(depth):
            fz = jnp.exp(kk * ch[:, 2])
            dfz = kk * fz
        else:
            fz = jnp.cosh(kk * (ch[:, 2] + depth)) / jnp.cosh(kk * depth)
            dfz = kk * jnp.sinh(kk * (ch[:, 2] + depth)) / jnp.cosh(kk * depth)
        e = jnp.exp(1j * kx * kk * ch[:, 0])
        phiI = 1j * g / w0 * fz * e
        gradI = jnp.stack([1j * kx * kk * phiI, jnp.zeros_like(phiI), 1j * g / w0 * dfz * e], axis=1)
        inc.append((phiI, gradI[:, 0], jnp.sum(gradI * nh, axis=1)))
    return inc


def froude_krylov(mesh: Mesh, omega, speed=0.0, depth=math.inf, rho=1025.0, g=9.81, dofs=_DOFS,
                  headings=("head",)):
    """Froude-Krylov force (n_head, ndof) per unit wave amplitude [N/m, N m/m] on ``mesh`` (the whole hull,
    e^{+i omega t}): the direct integral -int p_I n_k dS, p_I = -rho (i omega - U d/dx) phi_I, exactly what
    `hydro_core` returns as FK (no linear solve)."""
    ch, nh, ah = mesh.centers, mesh.normals, mesh.areas
    nj = _gen_normals(ch, nh, dofs)
    return jnp.stack([_direct_force(phi, phix, ah, nj, omega, speed, rho)
                      for phi, phix, _ in incident_wave(ch, nh, omega, speed, depth, g, headings)])


def _direct_force(phi, phix, area, nj, omega, speed, rho):
    """F_k = -int p n_k dS with the linear pressure p = -rho (i omega - U d/dx) phi (panel sums)."""
    return rho * jnp.sum(((1j * omega * phi - speed * phix) * area)[:, None] * nj, axis=0)


def _free_surface_rows(Sf, Dnf, cols, coef, beach, omega, U, g, beach_strength, beach_form):
    """The free-surface condition's rows of the panel system (docs/design.md 3.5), acting on the
    source strengths: Sf, Dnf (nf, ns) potential and d/dz influence on the free-surface
    collocation points, d/dx the sparse row differences (cols, coef); damping nu = beta omega w_beach.
    "kinematic" (Newtonian cooling of zeta only; the real wavenumber is unchanged):
        (i w - U d/dx)^2 phi + i w nu phi + g phi_z
    "rayleigh" (Rayleigh damping in both conditions): (i w + nu - U d/dx)^2 phi + g phi_z."""
    iw = 1j * omega
    nu = beach_strength * omega * beach
    DxS = apply_dx(cols, coef, Sf)
    DxxS = apply_dx(cols, coef, DxS)
    if beach_form == "rayleigh":
        a = (iw + nu)[:, None]
        return a**2 * Sf + g * Dnf - 2.0 * U * a * DxS + U**2 * DxxS
    return (iw**2 + iw * nu[:, None]) * Sf + g * Dnf - 2.0 * U * iw * DxS + U**2 * DxxS


def patch_core(fs_v, beach, cushion, cols, coef, omega, speed=0.0, depth=math.inf, rho=1025.0, g=9.81,
               beach_strength=1.0, beach_form="kinematic", near=None):
    """The cushion-pressure problem of a pressure patch alone on open water (no hull; pure function,
    docs/design.md 3.5): constant-strength source panels on the half free-surface grid fs_v (nf, 4, 3)
    [m] (port/starboard and, at finite depth, bottom images), the Kelvin condition with the pressure
    term on every panel,

        (i w - U d/dx)^2 phi + i w nu phi + g phi_z = -(i w - U d/dx) p_c H / rho       (z = 0),

    H = ``cushion`` (nf,) the patch indicator, nu the damping zone (`_free_surface_rows`), and the
    elevation zeta = -[(i w - U d/dx) phi + p_c H / rho] / g per unit p_c [m/Pa], d/dx in both the
    grid differences (cols, coef), so that zeta is the elevation on which the discrete kinematic
    condition (i w - U d/dx) zeta = phi_z acts (with the analytic x-derivative of the panel
    potential instead, the volume of the 10 x 4 m patch at tau = 2 came out 17 % off at 12 panels
    along the patch, 5.7 % at 40, against 4.1 % and 0.6 %; tests/hydro/test_cushion_patch_panel.py).
    ``near``: `near_pairs` of the concrete grid (the fast assembly) or None. Returns dict(zeta (1, nf) [m/Pa],
    cond). Checked against the Fourier-integral solution in tests/hydro/test_cushion_patch_panel.py."""
    fsm = Mesh(fs_v)
    nf = fs_v.shape[0]
    col = fsm.centers
    cn = jnp.tile(jnp.array([0.0, 0.0, 1.0]), (nf, 1))
    S, Dn, _ = assemble(col, cn, -jnp.ones(nf), fs_v, depth, near=near)
    A = _free_surface_rows(S, Dn, cols, coef, beach, omega, speed, g, beach_strength, beach_form)
    iw = 1j * omega
    rhs = -(iw * cushion - speed * apply_dx(cols, coef, cushion)) / rho
    sig, lu = lu_solve_implicit(A, rhs[:, None].astype(A.dtype))
    cond = condition_estimate(A, lu)
    phi = (S @ sig)[:, 0]
    zeta = -(iw * phi - speed * apply_dx(cols, coef, phi)) / g - cushion / (rho * g)
    return dict(zeta=zeta[None, :], cond=cond)


_patch_core_jit = jax.jit(patch_core, static_argnames=("depth", "rho", "g", "beach_form"))


def hydro_core(hull_v, fs_v, beach, cushion, cols, coef, omega, speed=0.0, depth=math.inf,
               rho=1025.0, g=9.81, dofs=_DOFS, beach_strength=1.0, headings=("head", "following"),
               force_form="tuck", beach_form="kinematic", desingularise=0.0, hull_lid=True, near=None):
    """All problems at one encounter frequency on fixed meshes (pure function).

    hull_v (nb,4,3) half hull y>0 [m]; fs_v (nf,4,3) half free-surface grid [m]; beach (nf,)
    damping-zone weight; cushion (nf,) indicator H. Returns a dict of complex arrays:
    F_rad (ndof, ndof) [radiating, influenced] force per unit motion; X, FK (nhead, ndof)
    per unit wave amplitude; F_cush (ndof,) hull force per unit cushion pressure [N/Pa, N m/Pa];
    zeta (ndof+1, nf) free-surface elevation per unit mode (last: cushion) [m per unit];
    zeta_D (nhead, nf) diffracted elevation per unit wave amplitude; cond (condition estimate).
    ``near``: optional `influence_near(hull_v, fs_v, depth, desingularise, hull_lid)` of concrete
    vertices (the fast assembly, `influence`); None works for any traced geometry.
    """
    nb, nf = hull_v.shape[0], fs_v.shape[0]
    hull = Mesh(hull_v)
    fsm = Mesh(fs_v)
    ch, nh, ah = hull.centers, hull.normals, hull.areas
    af = fsm.areas
    S, Dn, Dx = influence(hull_v, fs_v, depth, desingularise, hull_lid, near)
    iw = 1j * omega
    U = speed
    rows_f = _free_surface_rows(S[nb:], Dn[nb:], cols, coef, beach, omega, U, g, beach_strength, beach_form)
    A = jnp.concatenate([Dn[:nb].astype(rows_f.dtype), rows_f], axis=0)

    ndof = len(dofs)
    nj = _gen_normals(ch, nh, dofs)               # (nb, ndof)
    mj = _m_terms(nh, dofs)
    rhs = [jnp.concatenate([iw * nj[:, j] + U * mj[:, j], jnp.zeros(nf)]) for j in range(ndof)]
    dxH = apply_dx(cols, coef, cushion)
    rhs.append(jnp.concatenate([jnp.zeros(nb, complex), -(iw * cushion - U * dxH) / rho]))
    inc = incident_wave(ch, nh, omega, U, depth, g, headings)
    for _, _, dndI in inc:
        rhs.append(jnp.concatenate([-dndI, jnp.zeros(nf, complex)]))
    B = jnp.stack(rhs, axis=1)
    sig, lu = lu_solve_implicit(A, B)
    cond = condition_estimate(A, lu)
    phi_h = S[:nb] @ sig
    phix_h = Dx[:nb] @ sig
    phi_f = S[nb:] @ sig

    def force(phi, phix):
        # factor 2: both halves
        return 2.0 * _direct_force(phi, phix, ah, nj, omega, U, rho)

    def force_tuck(phi):
        # Tuck's theorem form (Ogilvie & Tuck 1969): F_k = rho int phi (i w n_k - U m_k) dS
        return 2.0 * rho * jnp.sum((phi * ah)[:, None] * (iw * nj - U * mj), axis=0)

    if force_form == "tuck":
        F_rad = jnp.stack([force_tuck(phi_h[:, j]) for j in range(ndof)], axis=0)
    else:
        F_rad = jnp.stack([force(phi_h[:, j], phix_h[:, j]) for j in range(ndof)], axis=0)
    if force_form == "tuck":
        F_cush = force_tuck(phi_h[:, ndof])
    else:
        F_cush = force(phi_h[:, ndof], phix_h[:, ndof])
    X, FK = [], []
    for h, (phiI, phixI, _) in enumerate(inc):
        jcol = ndof + 1 + h
        # Froude-Krylov: always the direct integral of the incident-wave pressure, -rho (i w_e - U d/dx)
        # phi_I = -rho i w_0 phi_I, i.e. the zero-speed force of the same wave. Tuck's theorem does not
        # apply to phi_I (it does not decay along the hull ends: the waterline and end terms the theorem
        # drops are not small); with it the FK pitch moment of HYDROSES at omega_e = 0.3 rad/s came out
        # 22 times too large. The diffraction force follows force_form (Salvesen, Tuck & Faltinsen 1970
        # use the same split: FK from the incident pressure, diffraction by Tuck's theorem).
        FK.append(force(phiI, phixI))
        if force_form == "tuck":
            X.append(FK[-1] + force_tuck(phi_h[:, jcol]))
        else:
            X.append(FK[-1] + force(phi_h[:, jcol], phix_h[:, jcol]))
    X = jnp.stack(X)
    FK = jnp.stack(FK)
    # free-surface elevation zeta = -[(i w - U d/dx) phi + p H / rho] / g (docs/design.md 3.5), d/dx the
    # grid differences of the free-surface condition (the zeta on which its discrete kinematic condition
    # acts; `patch_core`)
    zeta = -(iw * phi_f - U * apply_dx(cols, coef, phi_f)) / g
    zeta = zeta.at[:, ndof].add(-cushion / (rho * g))
    return dict(F_rad=F_rad, X=X, FK=FK, F_cush=F_cush, zeta=zeta[:, :ndof + 1].T,
                zeta_D=zeta[:, ndof + 1:].T, cond=cond, cushion_area=af)


# one jit wrapper for all `solve` calls: repeated calls with the same shapes reuse the compiled kernel
_hydro_core_jit = jax.jit(hydro_core, static_argnames=("depth", "rho", "g", "dofs", "headings", "force_form",
                                                       "beach_form", "desingularise", "hull_lid"))


def _check_symmetric(mesh: Mesh):
    c = np.asarray(mesh.centers)
    key = lambda a: np.round(a * 1e7).astype(np.int64)
    A = {tuple(r) for r in key(c)}
    Bm = {tuple(r) for r in key(c * np.array([1, -1, 1]))}
    if A != Bm:
        raise ValueError("the hull mesh must be symmetric about y = 0 (port/starboard); the solver"
                         " uses that symmetry for heave, pitch and head/following seas")
    if np.any(np.abs(c[:, 1]) < 1e-12):
        raise ValueError("a hull panel straddles y = 0; use an even number of panels across the beam")


def _grid_rows(row_next):
    """The rows of a strip free-surface grid as lists of panel indices ordered along +x (chains of
    ``row_next[:, 0]``)."""
    nxt = np.asarray(row_next)[:, 0]
    has_prev = np.zeros(nxt.size, bool)
    has_prev[nxt[nxt >= 0]] = True
    rows = []
    for i0 in np.nonzero(~has_prev)[0]:
        row, i = [], int(i0)
        while i >= 0:
            row.append(i)
            i = int(nxt[i])
        rows.append(row)
    return rows


def seal_line_elevation(fs: FreeSurface, zeta, x_seal):
    """Beam-averaged free-surface elevation along the lines x = x_seal [m] across the cushion
    (m, ...) per unit mode, from the panel values zeta (nf, m) [m per unit].

    On each grid row that crosses x_seal with a cushion panel (H = 1) on one side of it, zeta is
    interpolated linearly in x between the centroids on either side; the rows are averaged with the
    weights of their y widths there (the y >= 0 half; the whole beam by symmetry). At U = 0 the
    linear dynamic condition makes zeta jump by p_c/(rho g) across the patch edge and this is the
    mean of the two sides (what the Fourier integral gives there); at U > 0 zeta is continuous
    (docs/design.md 3.2.2). NaN where no row crosses x_seal. Checked in
    tests/hydro/test_cushion_patch_panel.py."""
    v = np.asarray(fs.vertices)
    xc = _centroids_np(v)[:, 0]
    wy = v[:, :, 1].max(axis=1) - v[:, :, 1].min(axis=1)
    H = np.asarray(fs.cushion) > 0
    z = np.asarray(zeta)
    out = []
    for xs in np.atleast_1d(x_seal):
        num = np.zeros(z.shape[1:], complex)
        den = 0.0
        for row in _grid_rows(fs.row_next):
            r = np.asarray(row)
            j = np.nonzero((xc[r[:-1]] <= xs) & (xc[r[1:]] > xs))[0]
            if j.size == 0:
                continue
            a, b = r[j[0]], r[j[0] + 1]
            if not (H[a] or H[b]):
                continue
            t = (xs - xc[a]) / (xc[b] - xc[a])
            w = 0.5 * (wy[a] + wy[b])
            num = num + w * ((1.0 - t) * z[a] + t * z[b])
            den += w
        out.append(num / den if den > 0 else np.full(z.shape[1:], np.nan + 0j))
    return np.stack(out)


def _solve_patch(om, speed, depth, rho, g, free_surface, panels_per_wavelength, n_wavelengths,
                 beach_wavelengths, beach_strength, cushion, fs_scheme, first_spacing, beach_form,
                 far_ratio, patch_panels, patch_edge_refinement):
    """`solve` for a pressure patch alone (``mesh`` None): per frequency the grid (`free_surface_grid`
    with hull None), `patch_core`, and the volume and seal-line elevations of that grid."""
    from ._freesurface import check_patch_box

    xa, xf, yb = check_patch_box(cushion, "cushion (with no hull)")
    res = []
    for w in om:
        fs = free_surface
        if fs is None:
            fs = free_surface_grid(None, float(w), depth=depth, g=g, panels_per_wavelength=panels_per_wavelength,
                                   n_wavelengths=n_wavelengths, beach_wavelengths=beach_wavelengths,
                                   cushion=(xa, xf, yb), first_spacing=first_spacing, speed=float(speed),
                                   patch_panels=patch_panels, patch_edge_refinement=patch_edge_refinement)
        Hc = np.asarray(fs.cushion)
        if not np.any(Hc > 0):
            raise ValueError("the free-surface grid has no cushion panels (FreeSurface.cushion all 0);"
                             " build it with free_surface_grid(None, omega, cushion=(x_aft, x_fwd, half_beam))")
        # "auto": upwind at any speed > 0 (at tau <= 1/4 too, where the central differences with the
        # damping zone gave volumes 13-195 % off on two-scale grids; docs/design.md 3.5), central at U = 0
        scheme = fs_scheme if fs_scheme != "auto" else ("upwind" if speed > 0 else "central")
        cols, coef = (upwind_dx(fs.vertices, fs.row_next, +1) if scheme == "upwind"
                      else central_dx(fs.vertices, fs.row_next))
        fv = np.asarray(fs.vertices)
        near = near_pairs(_centroids_np(fv), fv, float(depth), far_ratio=float(far_ratio))
        out = _patch_core_jit(fs.vertices, fs.beach, fs.cushion, cols, coef, float(w), float(speed),
                              depth=float(depth), rho=rho, g=g, beach_strength=beach_strength,
                              beach_form=beach_form, near=near)
        out = jax.tree_util.tree_map(np.asarray, out)
        res.append(_cushion_outputs(fs, out["zeta"].T, (xf, xa)) | dict(cond=float(out["cond"])))
        c = res[-1]["cond"]
        if c > COND_LIMIT or not np.isfinite(c):
            warnings.warn(f"omega = {w:.4g} rad/s: the patch's panel system is near-singular (condition"
                          f" estimate {c:.3g}); results there are unreliable", RuntimeWarning, stacklevel=3)
    ds = xr.Dataset(coords=dict(omega=("omega", om, {"units": "rad/s", "long_name": "encounter frequency"})))
    ds["condition_estimate"] = (("omega",), np.array([r["cond"] for r in res]),
                                {"units": "1", "long_name": "1-norm condition estimate of the panel system"})
    ds = _cushion_dataset(ds, res, ["cushion"], (xf, xa))
    ds.attrs.update(forward_speed=float(speed), water_depth=float(depth), rho=float(rho), g=float(g),
                    cushion_patch=np.array([xa, xf, yb]),
                    convention="x forward, y port, z up; e^{+i omega t}",
                    solver="jaxses.hydro Rankine panel method, pressure patch alone")
    return ds


def _cushion_outputs(fs, zeta, x_seals):
    """Per frequency: the cushion panels' elevations, areas and centroids, the cushion volume
    2 sum_H zeta dA per mode (both halves) and the seal-line elevations (`seal_line_elevation`)."""
    Hc = np.asarray(fs.cushion)
    idx = np.nonzero(Hc > 0)[0]
    areas = np.asarray(Mesh(fs.vertices).areas)[idx]
    cen = _centroids_np(np.asarray(fs.vertices))[idx]
    z = np.asarray(zeta)                                  # (nf, modes)
    out = dict(H=Hc, idx=idx, areas=areas, cen=cen, zc=z[idx].T, V=2.0 * np.sum(z[idx] * areas[:, None], axis=0),
               seal=seal_line_elevation(fs, z, x_seals) if x_seals is not None else None)
    return out


def _cushion_dataset(ds, res, modes, x_seals):
    """Add cushion_volume, cushion_seal_elevation (when the grids give the seal lines) and, when all
    frequencies share one cushion panel set, cushion_elevation with its panel coordinates."""
    ds = ds.assign_coords(cushion_mode=("cushion_mode", list(modes)))
    ds["cushion_volume"] = (("omega", "cushion_mode"), np.stack([r["V"] for r in res]),
                            {"units": "m^3/m (heave), m^3/rad (pitch), m^3/Pa (cushion)",
                             "long_name": "integral of the elevation over the whole cushion per unit mode"})
    if x_seals is not None and all(r["seal"] is not None for r in res):
        ds = ds.assign_coords(seal_line=("seal_line", ["bow", "stern"]),
                              seal_x=("seal_line", np.asarray(x_seals, float), {"units": "m"}))
        ds["cushion_seal_elevation"] = (
            ("omega", "seal_line", "cushion_mode"), np.stack([r["seal"] for r in res]),
            {"units": "m/m (heave), m/rad (pitch), m/Pa (cushion)",
             "long_name": "beam-averaged free-surface elevation along the seal line x = seal_x per unit mode"
                          " (U = 0: the mean of the two sides of the pressure jump)"})
    c0 = res[-1]["cen"]
    if all(r["cen"].shape == c0.shape and np.allclose(r["cen"], c0, rtol=0, atol=1e-9) for r in res):
        ds = ds.assign_coords(cushion_panel=("cushion_panel", np.arange(c0.shape[0])),
                              cushion_x=("cushion_panel", c0[:, 0], {"units": "m"}),
                              cushion_y=("cushion_panel", c0[:, 1], {"units": "m"}),
                              cushion_area=("cushion_panel", res[-1]["areas"], {"units": "m^2"}))
        ds["cushion_elevation"] = (("omega", "cushion_mode", "cushion_panel"), np.stack([r["zc"] for r in res]),
                                   {"units": "m/m (heave), m/rad (pitch), m/Pa (cushion)",
                                    "long_name": "free-surface elevation per unit mode, y >= 0 half"})
    return ds


def solve(mesh: Mesh | None, omega, speed: float = 0.0, depth: float = math.inf,
          dofs: Sequence[str] = _DOFS, *, rho: float = 1025.0, g: float = 9.81,
          free_surface: FreeSurface | None = None, panels_per_wavelength: float = 10.0,
          n_wavelengths: float = 3.0, beach_wavelengths: float = 1.5, beach_strength: float = 1.0,
          cushion=None, wave_directions=("head", "following"), fs_scheme: str = "auto", first_spacing: float = 1.0, force_form: str = "tuck", beach_form: str = "kinematic",
          desingularise: float = 0.0, hull_lid: bool = True, far_ratio: float = FAR_RATIO,
          patch_panels: int = 24, patch_edge_refinement: float = 1.0, hull_subdivision: int = 1) -> xr.Dataset:
    """Radiation, diffraction and (when the grid has a cushion patch) cushion-pressure
    problems of ``mesh`` at encounter frequencies ``omega`` [rad/s], speed [m/s], depth [m].

    Builds a free-surface grid per frequency (``free_surface_grid`` sized as at U = 0, the waterline taken
    from the mesh, ``cushion`` passed on: None, (x_stern, x_bow, y_half) [m] or "between") unless
    ``free_surface`` is given (at U > 0 give `free_surface_grid(..., speed=U)`, sized by the waves
    trailing the hull instead of the zero-speed wave); ``hull_subdivision`` splits the hull's station
    intervals on that grid (`free_surface_grid`; docs/design.md 3.5: along the hulls its x spacing is the
    stations' otherwise, whatever ``panels_per_wavelength``). ``fs_scheme``: free-surface x-derivative, "upwind" (Dawson
    1977), "central", or "auto" (upwind where tau = U omega/g > 1/4, central with the damping zone
    otherwise).
    ``force_form``: "tuck" (default) integrates F_k = rho int phi (i omega n_k - U m_k) dS,
    the form obtained with Tuck's theorem (Ogilvie & Tuck 1969) for which the Timman-Newman
    relations A_jk(U) = A_kj(-U) hold; "direct" integrates the linear pressure
    -rho (i omega - U d/dx) phi (identical at U = 0; differs at U > 0 because the uniform
    stream is not tangent to the hull). force_form applies to the radiation and diffraction
    potentials; the Froude-Krylov force is always the direct integral of the incident-wave
    pressure (exactly the zero-speed force of the same wave).
    ``desingularise``: 0 puts the free-surface sources on z = 0 as constant-strength panels
    (valid at any speed); alpha > 0 raises them alpha sqrt(panel area) above the surface
    (see `influence`), more accurate at U = 0 (hemisphere vs Hulme 1982 within 2% for
    K = 0.1..3 with alpha = 2, where the panels miss it at K = 2) but only verified at U = 0:
    with the centred free-surface differences it gives erratic forward-speed coefficients
    (Wigley hull, U = 0.3 m/s: B33 from 15 to 100 kg/s depending on alpha and grid), so
    speed > 0 with alpha > 0 is refused. ``hull_lid``: the hull sources' mirror images above
    z = 0 (see `influence`; on by default). ``far_ratio``: the exact panel integrals within
    this many panel diameters of a panel, its 2x2 Gauss rule beyond (`influence_near`).
    Returns an xarray Dataset (Capytaine-like names, docs/design.md 3.5) with units
    attributes; complex values in the e^{+i omega t} convention.

    ``mesh`` = None: the cushion problem of a pressure patch alone on open water, ``cushion`` =
    (x_aft, x_fwd, half_beam) [m] required (`patch_core`; the grid of `free_surface_grid` with hull
    None, ``patch_panels`` the least number of panels along the patch, ``patch_edge_refinement``
    their grading towards the seal lines: `patch_waterplane`). The Dataset then has omega,
    condition_estimate, cushion_volume over cushion_mode = ["cushion"] [m^3/Pa] (the integral of the
    elevation over the patch per unit p_c, -A_c/(rho g) in the static limit) and
    cushion_seal_elevation over seal_line = ["bow", "stern"] (x = x_fwd, x_aft) [m/Pa]
    (`seal_line_elevation`), and cushion_elevation per panel when every frequency has the same
    patch panels (a given ``free_surface``). Checked against the Fourier-integral solution of the
    same problem in tests/hydro/test_cushion_patch_panel.py (docs/design.md 3.5).
    """
    om = np.atleast_1d(np.asarray(omega, dtype=float))
    if np.any(~np.isfinite(om)) or np.any(om <= 0):
        raise ValueError(f"omega must be finite and > 0 rad/s; got {om[~(om > 0)][:3]}")
    if mesh is None:
        if not (np.isfinite(speed) and speed >= 0):
            raise ValueError(f"speed must be finite and >= 0 m/s (U > 0 ahead); got {speed}")
        if not depth > 0:
            raise ValueError(f"depth must be > 0 m (math.inf for deep water); got {depth}")
        if not (far_ratio >= 0 and np.isfinite(far_ratio)):
            raise ValueError(f"far_ratio must be finite and >= 0 (panel diameters); got {far_ratio}")
        if desingularise != 0:
            raise ValueError("desingularise must be 0 for a pressure patch alone (mesh=None)")
        return _solve_patch(om, float(speed), float(depth), rho, g, free_surface, panels_per_wavelength,
                            n_wavelengths, beach_wavelengths, beach_strength, cushion, fs_scheme, first_spacing,
                            beach_form, far_ratio, patch_panels, patch_edge_refinement)
    hv = np.asarray(mesh.vertices)
    draft = -hv[:, :, 2].min()
    if not (depth > draft):
        raise ValueError(f"depth ({depth} m) must exceed the draft ({draft:.4g} m)")
    if not np.isfinite(speed):
        raise ValueError("speed must be finite")
    if speed < 0:
        raise ValueError("speed must be >= 0 (U > 0 ahead); for astern motion mirror the hull in x")
    if desingularise < 0 or not np.isfinite(desingularise):
        raise ValueError(f"desingularise must be >= 0 (a multiple of the panel size); got {desingularise}")
    if not (far_ratio >= 0 and np.isfinite(far_ratio)):
        raise ValueError(f"far_ratio must be finite and >= 0 (panel diameters); got {far_ratio}")
    if desingularise > 0 and speed > 0:
        raise ValueError("desingularise > 0 (free-surface sources raised above the surface) is verified"
                         " at speed = 0 only; at forward speed use desingularise=0 (panels on the surface)")
    for d in dofs:
        if d not in _DOFS:
            raise ValueError(f"unknown dof {d!r}; supported: heave, pitch")
    _check_symmetric(mesh)
    half = mesh.half()
    dofs = tuple(dofs)
    headings = tuple(wave_directions)
    core = _hydro_core_jit
    res = []
    fs_used = None
    for w in om:
        if speed > 0 and "following" in headings and speed * w / g > 0.25:
            warnings.warn(f"omega = {w:.4g} rad/s, U = {speed} m/s: tau = U omega/g > 1/4, no following-sea"
                          " wave has this encounter frequency; following-sea excitation is NaN",
                          RuntimeWarning, stacklevel=2)
        fs = free_surface
        if fs is None:
            fs = free_surface_grid(mesh, float(w), depth=depth, g=g,
                                   panels_per_wavelength=panels_per_wavelength,
                                   n_wavelengths=n_wavelengths, beach_wavelengths=beach_wavelengths,
                                   cushion=cushion, first_spacing=first_spacing, hull_subdivision=hull_subdivision)
        check_encloses(mesh, fs)
        tau = speed * w / g
        scheme = fs_scheme if fs_scheme != "auto" else ("upwind" if tau > 0.25 else "central")
        if scheme == "upwind":
            cols, coef = upwind_dx(fs.vertices, fs.row_next, +1)
        else:
            cols, coef = central_dx(fs.vertices, fs.row_next)
        near = influence_near(half.vertices, fs.vertices, float(depth), float(desingularise), bool(hull_lid),
                              float(far_ratio))
        out = core(half.vertices, fs.vertices, fs.beach, fs.cushion, cols, coef, float(w),
                   float(speed), depth=float(depth), rho=rho, g=g, dofs=dofs,
                   beach_strength=beach_strength, headings=headings, force_form=force_form,
                   beach_form=beach_form, desingularise=float(desingularise), hull_lid=bool(hull_lid),
                   near=near)
        out = jax.tree_util.tree_map(np.asarray, out)
        out["H"] = np.asarray(fs.cushion)
        if np.any(out["H"] > 0) and fs.row_next.shape[0] == out["H"].shape[0]:
            # the seal lines: the cushion panels' fore and aft x extent
            cx = np.asarray(fs.vertices)[out["H"] > 0][:, :, 0]
            out["x_seals"] = (float(cx.max()), float(cx.min()))
            out["seal"] = seal_line_elevation(fs, out["zeta"].T, out["x_seals"])
            out["seal_D"] = seal_line_elevation(fs, out["zeta_D"].T, out["x_seals"])
        res.append(out)
        fs_used = fs
        c = float(out["cond"])
        if c > COND_LIMIT or not np.isfinite(c):
            warnings.warn(
                f"omega = {w:.4g} rad/s: the panel system is near-singular (condition estimate"
                f" {c:.3g} > {COND_LIMIT:.0e}: the solution may have lost 10 of its 16 digits or more); results"
                " there are unreliable", RuntimeWarning, stacklevel=2)
    return _to_dataset(om, res, dofs, headings, speed, depth, rho, g, fs_used)


def _to_dataset(om, res, dofs, headings, speed, depth, rho, g, fs):
    F = np.stack([r["F_rad"] for r in res])          # (nw, rad, inf)
    w = om[:, None, None]
    A = F.real / w**2
    Bd = -F.imag / w
    X = np.stack([r["X"] for r in res])              # (nw, head, dof)
    FK = np.stack([r["FK"] for r in res])
    dirs = np.array([math.pi if h == "head" else 0.0 for h in headings])
    ds = xr.Dataset(
        coords=dict(omega=("omega", om, {"units": "rad/s", "long_name": "encounter frequency"}),
                    radiating_dof=("radiating_dof", list(dofs)),
                    influenced_dof=("influenced_dof", list(dofs)),
                    wave_direction=("wave_direction", dirs,
                                    {"units": "rad", "long_name": "pi = head seas (waves toward -x)"}),
                    wave_heading=("wave_direction", list(headings))))
    ds["added_mass"] = (("omega", "radiating_dof", "influenced_dof"), A,
                        {"units": "kg, kg m, kg m^2 (heave-heave, heave-pitch, pitch-pitch)"})
    ds["radiation_damping"] = (("omega", "radiating_dof", "influenced_dof"), Bd,
                               {"units": "kg/s, kg m/s, kg m^2/s"})
    ds["excitation_force"] = (("omega", "wave_direction", "influenced_dof"), X,
                              {"units": "N/m (heave), N m/m (pitch) per unit wave amplitude",
                               "convention": "e^{+i omega t}, zeta = A cos(omega t + k x) head seas"})
    ds["Froude_Krylov_force"] = (("omega", "wave_direction", "influenced_dof"), FK,
                                 {"units": ds["excitation_force"].attrs["units"]})
    ds["diffraction_force"] = (("omega", "wave_direction", "influenced_dof"), X - FK,
                               {"units": ds["excitation_force"].attrs["units"]})
    ds["condition_estimate"] = (("omega",), np.array([float(r["cond"]) for r in res]),
                                {"units": "1", "long_name": "1-norm condition estimate of the panel system"})
    H = res[-1]["H"]
    if np.any(H > 0) and all(r["H"].shape == H.shape for r in res):
        idx = np.nonzero(H > 0)[0]
        Fc = np.stack([r["F_cush"] for r in res])
        ds["cushion_force"] = (("omega", "influenced_dof"), Fc,
                               {"units": "N/Pa (heave), N m/Pa (pitch) per unit cushion pressure",
                                "convention": "e^{+i omega t}"})
        modes = list(dofs) + ["cushion"]
        zc = np.stack([r["zeta"][:, idx] for r in res])              # (nw, mode, panel)
        areas = np.asarray(Mesh(fs.vertices).areas)[idx]
        cen = np.asarray(Mesh(fs.vertices).centers)[idx]
        ds = ds.assign_coords(cushion_mode=("cushion_mode", modes),
                              cushion_panel=("cushion_panel", np.arange(idx.size)),
                              cushion_x=("cushion_panel", cen[:, 0], {"units": "m"}),
                              cushion_y=("cushion_panel", cen[:, 1], {"units": "m"}),
                              cushion_area=("cushion_panel", areas, {"units": "m^2"}))
        ds["cushion_elevation"] = (("omega", "cushion_mode", "cushion_panel"), zc,
                                   {"units": "m/m (heave), m/rad (pitch), m/Pa (cushion)",
                                    "long_name": "free-surface elevation per unit mode, y >= 0 half"})
        ds["cushion_volume"] = (("omega", "cushion_mode"), 2.0 * np.sum(zc * areas, axis=-1),
                                {"units": "m^3/m, m^3/rad, m^3/Pa",
                                 "long_name": "integral of the elevation over the whole cushion"})
        zd = np.stack([r["zeta_D"][:, idx] for r in res])
        ds["cushion_volume_diffraction"] = (("omega", "wave_direction"), 2.0 * np.sum(zd * areas, axis=-1),
                                            {"units": "m^3/m", "long_name": "diffracted-wave volume per unit wave amplitude"})
        if all("seal" in r for r in res) and all(np.allclose(r["x_seals"], res[-1]["x_seals"]) for r in res):
            ds = ds.assign_coords(seal_line=("seal_line", ["bow", "stern"]),
                                  seal_x=("seal_line", np.asarray(res[-1]["x_seals"]), {"units": "m"}))
            ds["cushion_seal_elevation"] = (
                ("omega", "seal_line", "cushion_mode"), np.stack([r["seal"] for r in res]),
                {"units": "m/m (heave), m/rad (pitch), m/Pa (cushion)",
                 "long_name": "beam-averaged free-surface elevation along the seal line x = seal_x per unit mode"
                              " (U = 0: the mean of the two sides of the pressure jump; seal_line_elevation)"})
            ds["cushion_seal_elevation_diffraction"] = (
                ("omega", "seal_line", "wave_direction"), np.stack([r["seal_D"] for r in res]),
                {"units": "m/m", "long_name": "beam-averaged diffracted-wave elevation along the seal line per"
                                              " unit wave amplitude"})
    ds.attrs.update(forward_speed=float(speed), water_depth=float(depth), rho=float(rho), g=float(g),
                    convention="x forward, y port, z up; e^{+i omega t}; pitch bow-down positive",
                    solver="jaxses.hydro Rankine panel method")
    return ds
