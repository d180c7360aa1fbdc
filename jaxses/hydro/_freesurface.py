"""Free-surface panel grids around hulls (docs/design.md 3.5).

The grid covers the half plane y >= 0 (the solver uses port/starboard symmetry), lies on
z = 0 with normals +z, conforms to the hull waterline (its inner edges run along the
hull's waterline edges, taken from the hull mesh by `jaxses.hydro.waterline_loops`; where
several hulls or a transom add nodes, hull edges carry hanging grid nodes) and extends
``n_wavelengths`` wavelengths beyond the hull, the outer ``beach_wavelengths`` being the
damping zone ("numerical beach"; Nakos 1990).
Panels are ordered in rows along x so that upwind (Dawson 1977) differences can be formed:
``upstream[i] = (i+1, i+2, i+3)`` are the neighbours ahead (larger x) in the same row, -1
where absent.

Lengths in m, frequencies in rad/s.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._mesh import Mesh, Waterplane
from ._waterline import waterline_loops, waterplane_from_waterline


class FreeSurface(eqx.Module):
    """A free-surface grid: panel corners (m, 4, 3) [m]; ``beach`` (m,) damping-zone weight
    in [0, 1] (0 outside the zone, 1 at the outer edge); ``cushion`` (m,) 1.0 inside the
    cushion footprint else 0.0; ``row_next`` (m, 3) int indices of the next panels
    downstream-of-flow i.e. ahead in +x in the same row (-1 if none); ``dx`` (m,) panel
    length along x [m]."""

    vertices: jax.Array
    beach: jax.Array
    cushion: jax.Array
    row_next: np.ndarray = eqx.field(static=False)
    reach: float = eqx.field(static=True, default=0.0)

    @property
    def mesh(self) -> Mesh:
        return Mesh(self.vertices)

    @property
    def n_panels(self) -> int:
        return self.vertices.shape[0]


def wavenumber_np(omega: float, depth: float, g: float = 9.81) -> float:
    """Wavenumber k [1/m] of omega^2 = g k tanh(k h) (docs/design.md 2), Newton in float64."""
    k = omega**2 / g
    if math.isinf(depth):
        return k
    k = max(k, omega / math.sqrt(g * depth))
    for _ in range(100):
        t = math.tanh(k * depth)
        f = g * k * t - omega**2
        df = g * t + g * k * depth * (1 - t * t)
        dk = f / df
        k -= dk
        if abs(dk) < 1e-15 * k:
            break
    return k


def _stretched(length: float, h0: float, hmax: float, q: float = 1.15) -> np.ndarray:
    """Nodes 0..length, first spacing h0, growing by q up to hmax, then uniform."""
    h0 = min(h0, hmax)
    nodes = [0.0]
    h = h0
    while nodes[-1] + h < length - 0.5 * h:
        nodes.append(nodes[-1] + h)
        h = min(h * q, hmax)
    nodes.append(length)
    return np.asarray(nodes)


def _two_scale(h0: float, h1: float, len1: float, h2: float, length: float, q: float = 1.15) -> np.ndarray:
    """Nodes 0..length: from spacing h0 growing by q to at most h1 over the first len1, then growing
    by q to at most h2 (`_stretched` twice) [m]."""
    n1 = _stretched(len1, h0, h1, q)
    if length <= n1[-1]:
        return n1
    return np.concatenate([n1, n1[-1] + _stretched(length - n1[-1], n1[-1] - n1[-2], h2, q)[1:]])


def _graded(length: float, h: float, h_edge: float, q: float = 1.15) -> np.ndarray:
    """Nodes 0..length symmetric about length/2: spacing h_edge at both ends growing by q up to
    at most h in the middle (uniform h when h_edge = h) [m]."""
    half = _stretched(0.5 * length, h_edge, h, q)
    if h_edge < h:
        return np.concatenate([half, length - half[-2::-1]])
    n = max(1, int(math.ceil(length / h - 1e-9)))
    return np.linspace(0.0, length, n + 1)


def _beach_weight(d_edge, beach_len):
    w = np.clip((beach_len - d_edge) / beach_len, 0.0, 1.0)
    return w**2


def check_patch_box(cushion, where="cushion") -> tuple[float, float, float]:
    """The pressure patch (x_aft, x_fwd, half_beam) [m] as floats; ValueError naming the field
    and its allowed range (finite, x_fwd > x_aft, half_beam > 0). Tested in
    tests/hydro/test_cushion_patch_panel.py."""
    if cushion is None or isinstance(cushion, str) or len(cushion) != 3:
        raise ValueError(f"{where} must be (x_aft, x_fwd, half_beam) in m for a pressure patch alone;"
                         f" got {cushion!r}")
    xa, xf, yb = (float(c) for c in cushion)
    if not all(math.isfinite(c) for c in (xa, xf, yb)):
        raise ValueError(f"{where}: x_aft, x_fwd and half_beam must be finite (m); got {cushion!r}")
    if not xf > xa:
        raise ValueError(f"{where}: x_fwd must be > x_aft (the patch's bow and stern seal lines, m);"
                         f" got x_aft = {xa}, x_fwd = {xf}")
    if not yb > 0:
        raise ValueError(f"{where}: half_beam must be > 0 m; got {yb}")
    return xa, xf, yb


def patch_waterplane(cushion, omega: float, *, depth: float = math.inf, g: float = 9.81,
                     panels_per_wavelength: float = 10.0, speed: float = 0.0,
                     patch_panels: int = 24, edge_refinement: float = 1.0) -> Waterplane:
    """The strip description (`Waterplane` "strips") of the open water around a pressure patch
    (x_aft, x_fwd, half_beam) [m] alone, no hull: one strip of water 0 < y < half_beam and the
    outer strip. The patch's x nodes have the spacing h = min(lambda_x / panels_per_wavelength,
    L / patch_panels), L the patch length, lambda_x the shortest wave along x of `free_surface_grid`
    (2 pi / k(omega) at speed 0; at speed > 0 the shorter of that and the deep-water trailing wave
    2 pi / k_2); uniform, or with ``edge_refinement`` > 1 graded from h / edge_refinement at both
    seal lines by the ratio 1.15. The grid then has nodes on the seal lines x = x_aft, x_fwd and on
    y = half_beam, so no panel straddles the patch edge (tests/hydro/test_cushion_patch_panel.py)."""
    if not (int(patch_panels) == patch_panels and patch_panels >= 1):
        raise ValueError(f"patch_panels must be an integer >= 1; got {patch_panels!r}")
    if not (math.isfinite(edge_refinement) and edge_refinement >= 1):
        raise ValueError(f"patch_edge_refinement must be finite and >= 1; got {edge_refinement!r}")
    xa, xf, yb = check_patch_box(cushion)
    L = xf - xa
    k = wavenumber_np(float(omega), depth, g)
    if speed > 0:
        tau = speed * float(omega) / g
        k = max(k, g * (1.0 + 2.0 * tau + math.sqrt(1.0 + 4.0 * tau)) / (2.0 * speed**2))
    h = min(2 * math.pi / k / panels_per_wavelength, L / int(patch_panels))
    x = xa + _graded(L, h, h / edge_refinement)
    return Waterplane("strips", x_hull=tuple(x), curves=(tuple(np.full(x.size, yb)),), solid=(False,),
                      y_nodes=(None,), x_ranges=(), cushion=(xa, xf, yb), length=L)


def free_surface_grid(hull: Mesh | None, omega: float, *, depth: float = math.inf, g: float = 9.81,
                      panels_per_wavelength: float = 10.0, n_wavelengths: float = 3.0,
                      beach_wavelengths: float = 1.5, min_extent: float = 2.0,
                      growth: float = 1.15, cushion=None, first_spacing: float = 1.0,
                      speed: float = 0.0, lateral_extent: float | None = None,
                      waterline: str = "mesh", grid: str = "auto", patch_panels: int = 24,
                      patch_edge_refinement: float = 1.0, hull_subdivision: int = 1) -> FreeSurface:
    """Build a conforming free-surface grid for ``hull`` at frequency ``omega`` [rad/s].

    ``hull`` = None: the open water around a pressure patch alone, ``cushion`` = (x_aft, x_fwd,
    half_beam) [m] (required), described by `patch_waterplane` (``patch_panels`` the least number
    of panels along the patch, ``patch_edge_refinement`` their grading towards the seal lines) and
    gridded by the same strip rules as below (extent, beach,
    stretching, speed > 0 anisotropy, with the patch length in place of the hull length and at
    least 8 panels across the half beam at speed > 0); its first panels outside the patch have
    the patch's x spacing.

    The waterline: ``waterline`` = "mesh" (default) takes it from the hull's panels
    (`waterline_loops`, `waterplane_from_waterline`; any hull mesh in z <= 0, one or several
    hulls side by side); "parametric" uses the description a parametric shape carries
    (``hull.waterplane``; the same grid for those shapes, tests/test_hydro_fsgrid.py). A
    single circular waterline gets the polar grid at speed = 0 when ``grid`` = "auto", every
    other (and every one with ``grid`` = "strips") the strip (H-) grid.

    The extent beyond the waterline is max(n_wavelengths * lambda, min_extent * hull length);
    the spacing grows geometrically (ratio ``growth``) from the hull waterline spacing up to
    lambda / panels_per_wavelength (``first_spacing`` scales the first spacing).

    ``cushion``: the cushion patch H (panels flagged 1): None takes the parametric shape's
    own (catamarans: the strip between the hulls) or none; (x_stern, x_bow, y_half) [m]
    flags the panels with centroid x_stern < x < x_bow, y < y_half; "between" flags the
    strip between the centreline and the innermost hull within that hull's length (a
    catamaran's inner strip).

    ``speed`` > 0 [m/s] (strip grids only) sizes the grid anisotropically for a forward-speed
    problem at encounter frequency omega, tau = U omega / g: along x by the shortest wave on
    the track, lambda_x = 2 pi / k_2 with k_2 = g (1 + 2 tau + sqrt(1 + 4 tau)) / (2 U^2)
    (the larger deep-water root of (omega - U k)^2 = g k, the waves trailing the hull; Newman
    1977, section 6.19), across by the shorter of lambda_x and the lateral wave
    lambda_y = 2 pi / k(omega); the beach lengths
    follow (beach_wavelengths * lambda_x at the x ends, * lambda_y at the outer y edge), the
    lateral extent is max(n_wavelengths * lambda_y, lateral_extent * hull length) (default
    ``lateral_extent`` = ``min_extent``), and the strip between the hulls gets at least 8
    panels across, none wider than the y spacing. Waves shorter than these (the divergent
    Kelvin waves) are not resolved, as in any Rankine grid. speed = 0 gives the isotropic
    grid above unchanged.

    ``hull_subdivision`` (strip grids): each interval between the waterline's stations is split into
    this many free-surface intervals (default 1: the free surface's x nodes along the hull are the
    hull's stations), the waterline taken linearly between the stations, so the waves inside a cushion
    can be resolved finer than the hull's geometry needs (tests/test_hydro_fsgrid.py).
    """
    if not omega > 0:
        raise ValueError(f"omega must be > 0 rad/s, got {omega}")
    if not (math.isfinite(speed) and speed >= 0):
        raise ValueError(f"speed must be finite and >= 0 m/s, got {speed}")
    if waterline not in ("mesh", "parametric"):
        raise ValueError(f"waterline must be 'mesh' or 'parametric', got {waterline!r}")
    if grid not in ("auto", "strips"):
        raise ValueError(f"grid must be 'auto' or 'strips', got {grid!r}")
    if isinstance(hull_subdivision, bool) or not isinstance(hull_subdivision, int | np.integer) or hull_subdivision < 1:
        raise ValueError(f"hull_subdivision must be an integer >= 1, got {hull_subdivision!r}")
    if hull is None:
        check_patch_box(cushion, "cushion (with no hull)")
    if isinstance(cushion, str) and cushion != "between" or (
            cushion is not None and not isinstance(cushion, str)
            and not (len(cushion) == 3 and cushion[0] < cushion[1] and cushion[2] > 0)):
        raise ValueError("cushion must be None, (x_stern, x_bow, y_half) in m with x_stern < x_bow and"
                         f" y_half > 0, or 'between'; got {cushion!r}")
    wp_param = None if hull is None else hull.waterplane
    if hull is None:
        wp = patch_waterplane(cushion, omega, depth=depth, g=g, panels_per_wavelength=panels_per_wavelength,
                              speed=speed, patch_panels=patch_panels, edge_refinement=patch_edge_refinement)
        cushion = wp.cushion
    elif waterline == "parametric":
        if wp_param is None:
            raise ValueError("waterline='parametric': this hull has no parametric waterplane description"
                             " (a mesh made by Mesh.from_panels or read from a file); use waterline='mesh'")
        wp = wp_param
    else:
        wl = waterline_loops(np.asarray(hull.vertices))
        wp = waterplane_from_waterline(wl, polar=(speed == 0 and grid == "auto"))
    if cushion is None and wp_param is not None:
        cushion = wp_param.cushion
    k = wavenumber_np(float(omega), depth, g)
    lam = 2 * math.pi / k
    hmax = lam / panels_per_wavelength
    if speed > 0 and wp.kind == "polar":
        raise ValueError("speed > 0: the anisotropic forward-speed grid is built for strip (H-) grids only")
    if wp.kind == "polar":
        R = wp.radius
        phi = np.asarray(wp.phi)
        h0 = first_spacing * R * (phi[1] - phi[0])
        ext = max(n_wavelengths * lam, min_extent * 2 * R)
        r = R + _stretched(ext, h0, hmax, growth)
        v, rc = _polar_rings(r, phi, max(R * float(np.max(np.diff(phi))), hmax))
        v[:, :, 0] += wp.x_centre
        beach = _beach_weight(r[-1] - rc, beach_wavelengths * lam)
        nxt = -np.ones((v.shape[0], 3), int)
        cush = np.zeros(v.shape[0])
        return FreeSurface(jnp.asarray(v), jnp.asarray(beach), jnp.asarray(cush), nxt, float(r[-1]))
    # ---- strips (H-grid)
    xh = np.asarray(wp.x_hull)
    curves = [np.asarray(c) for c in wp.curves]
    Lh = xh[-1] - xh[0]
    ext = max(n_wavelengths * lam, min_extent * Lh)
    lam_x = lam_y = lam
    ext_x = ext_y = ext
    hmax_x = hmax_y = hmax
    if speed > 0:
        tau = speed * float(omega) / g
        k2 = g * (1.0 + 2.0 * tau + math.sqrt(1.0 + 4.0 * tau)) / (2.0 * speed**2)
        lam_x = 2 * math.pi / k2
        hmax_x = lam_x / panels_per_wavelength
        hmax_y = min(lam_x, lam) / panels_per_wavelength
        lat = min_extent if lateral_extent is None else lateral_extent
        ext_x = max(n_wavelengths * lam_x, min_extent * Lh)
        ext_y = max(n_wavelengths * lam, lat * Lh)
    # along the hull (strip grids): each waterline station interval split into hull_subdivision equal
    # free-surface intervals, the waterline curves taken linearly between the stations (the hull's own
    # waterline polygon), so the free surface's x spacing there can be finer than the hull's stations
    if hull_subdivision > 1:
        sub = int(hull_subdivision)
        t = np.arange(sub) / sub
        xh_fine = np.concatenate([xh[:-1, None] + t[None, :] * np.diff(xh)[:, None], xh[-1:, None]], axis=None)
        curves = [np.interp(xh_fine, xh, c) for c in curves]
        wp_ranges = tuple(None if r is None else (r[0] * sub, r[1] * sub) for r in wp.x_ranges)
        xh = xh_fine
    else:
        wp_ranges = tuple(wp.x_ranges)
    hx_b = first_spacing * (xh[-1] - xh[-2])
    hx_s = first_spacing * (xh[1] - xh[0])
    hy0 = min(hx_b, hx_s)
    y_tail = None
    if hull is None and speed > 0 and tau <= 0.25:
        # a patch alone at 0 < tau <= 1/4: two scales. The trailing waves (lambda_x) are resolved behind
        # and beside the patch over n_wavelengths lambda_x; beyond, and ahead, the spacing grows to
        # lambda_l / panels_per_wavelength, lambda_l = 2 pi / k_1 the longest wave on the track (the
        # smaller deep-water root of (omega - U k)^2 = g k, ahead of the patch), out to
        # max(n_wavelengths lambda_l, min_extent L), with the beach beach_wavelengths lambda_l wide
        k1 = g * (1.0 + 2.0 * tau - math.sqrt(1.0 + 4.0 * tau)) / (2.0 * speed**2)
        lam_x = lam_y = 2 * math.pi / k1
        ext_l = max(n_wavelengths * lam_x, min_extent * Lh)
        fine = n_wavelengths * 2 * math.pi / k2
        xf = xh[-1] + _stretched(ext_l, hx_b, lam_x / panels_per_wavelength, growth)[1:]
        xa = xh[0] - _two_scale(hx_s, hmax_x, fine, lam_x / panels_per_wavelength, ext_l, growth)[1:][::-1]
        y_tail = _two_scale(hy0, hmax_x, fine, lam_x / panels_per_wavelength, ext_l, growth)
        ext_y = ext_l
    else:
        xf = xh[-1] + _stretched(ext_x, hx_b, hmax_x, growth)[1:]
        xa = xh[0] - _stretched(ext_x, hx_s, hmax_x, growth)[1:][::-1]
    X = np.concatenate([xa, xh, xf])
    ia, ib = len(xa), len(xa) + len(xh) - 1          # hull range X[ia..ib]
    inside = np.zeros(len(X), bool)
    inside[ia:ib + 1] = True
    ranges = wp_ranges + (None,) * (len(curves) + 1 - len(wp_ranges))

    def inside_of(m):
        """X nodes within the x range of the hull bounding strip m (all hulls' range when the
        description gives none)."""
        if not wp_ranges or ranges[m] is None:
            return inside
        out = np.zeros(len(X), bool)
        out[ia + ranges[m][0]:ia + ranges[m][1] + 1] = True
        return out

    def curve_on_X(c):
        out = np.empty(len(X))
        out[ia:ib + 1] = c
        out[:ia] = c[0]
        out[ib + 1:] = c[-1]
        return out

    cX = [curve_on_X(c) for c in curves]
    ymax_hull = max(c.max() for c in cX)
    Y = ymax_hull + ext_y
    bounds = [np.zeros(len(X))] + cX + [np.full(len(X), Y)]
    # strip m lies between bounds[m] and bounds[m+1]; wp.solid[m] tells whether it is hull
    # inside the hull's x range
    strip_solid = []
    strip_nodes = []
    # strip 0: [0, c0]; for a centred hull it is solid (c0 = half breadth)
    for i in range(len(curves)):
        strip_solid.append(wp.solid[i])
        strip_nodes.append(wp.y_nodes[i])
    strip_solid.append(False)
    strip_nodes.append(None)
    panels, beachw, cush, rows = [], [], [], []
    c = cushion
    if isinstance(c, str):              # "between": strip 0 of water, within the next hull's length
        if strip_solid[0] or len(curves) < 2:
            raise ValueError("cushion='between' needs two hulls side by side (a catamaran): this hull has"
                             " no water strip between the centreline and a hull")
        r1 = ranges[1] if wp_ranges and ranges[1] is not None else (0, len(xh) - 1)
        c_strip, c_x = 0, (xh[r1[0]], xh[r1[1]])
        c = None
    for m in range(len(bounds) - 1):
        lo, hi = bounds[m], bounds[m + 1]
        inside_m = inside_of(m)
        width = hi - lo
        if m == len(bounds) - 2:
            t = _stretched(Y - ymax_hull, hy0, hmax_y, growth) if y_tail is None else y_tail
            t = t / t[-1]
        elif strip_nodes[m] is not None:
            yn = np.asarray(strip_nodes[m])
            t = (yn - yn[0]) / (yn[-1] - yn[0])
        else:
            wmax = float(width.max())
            if wmax <= 0:
                continue
            if speed > 0:
                nn = max(8, int(math.ceil(wmax / hmax_y)))
            else:
                nn = max(2, int(math.ceil(wmax / min(hy0, hmax))))
            t = np.linspace(0.0, 1.0, nn + 1)
        for j in range(len(t) - 1):
            row = []
            for i in range(len(X) - 1):
                cell_inside = inside_m[i] and inside_m[i + 1]
                if strip_solid[m] and cell_inside:
                    row.append(None)
                    continue
                y00 = lo[i] + width[i] * t[j]; y01 = lo[i] + width[i] * t[j + 1]
                y10 = lo[i + 1] + width[i + 1] * t[j]; y11 = lo[i + 1] + width[i + 1] * t[j + 1]
                quad = np.array([[X[i], y00, 0.0], [X[i + 1], y10, 0.0], [X[i + 1], y11, 0.0], [X[i], y01, 0.0]])
                a = 0.5 * abs(np.cross(quad[2] - quad[0], quad[3] - quad[1])[2])
                if a <= 1e-12 * max(Lh, 1.0) ** 2:
                    row.append(None)
                    continue
                quad = _dedupe(quad)
                row.append(len(panels))
                panels.append(quad)
                xc, yc = quad[:, 0].mean(), quad[:, 1].mean()
                w_x = _beach_weight(min(X[-1] - xc, xc - X[0]), beach_wavelengths * lam_x)
                w_y = _beach_weight(Y - yc, beach_wavelengths * lam_y)
                beachw.append(float(max(w_x, w_y)))
                if isinstance(cushion, str):
                    cush.append(1.0 if (m == c_strip and c_x[0] < xc < c_x[1]) else 0.0)
                else:
                    cush.append(1.0 if (c is not None and c[0] < xc < c[1] and yc < c[2]) else 0.0)
            rows.append(row)
    nxt = -np.ones((len(panels), 3), int)
    for row in rows:
        for i, p in enumerate(row):
            if p is None:
                continue
            for s in range(3):
                q = i + 1 + s
                if q < len(row) and row[q] is not None and all(row[r] is not None for r in range(i + 1, q + 1)):
                    nxt[p, s] = row[q]
    v = np.asarray(panels)
    return FreeSurface(jnp.asarray(v), jnp.asarray(np.asarray(beachw)), jnp.asarray(np.asarray(cush)),
                       nxt, float(Y))


def _polar_rings(r, phi, width_max):
    """Annular panels between radii ``r`` and the waterline azimuths ``phi``, each ring's
    azimuth intervals halved until the panel width r_out * dphi is at most ``width_max``
    [m]. Without the refinement the width grows like r and the flat panels' chords leave
    the circle by the sagitta r (1 - cos(dphi/2)), which spoils an axisymmetric wave long
    before the radial spacing does (measured on a point source under the free-surface
    panels, K = 3, 20 panels per wavelength: the wave amplitude error grows to +5% at 1.5
    wavelengths with 16 half-plane azimuths, and stays within 1% refined).
    Neighbouring rings then meet with hanging nodes, which constant-strength panels allow.
    Returns corners (m, 4, 3) and the panels' mid radii (m,)."""
    quads, rmid = [], []
    for i in range(len(r) - 1):
        ph = np.asarray(phi, float)
        while r[i + 1] * np.max(np.diff(ph)) > width_max * (1.0 + 1e-9):
            ph = np.sort(np.concatenate([ph, 0.5 * (ph[1:] + ph[:-1])]))
        c, s = np.cos(ph), np.sin(ph)
        a = np.stack([r[i] * c, r[i] * s, np.zeros_like(c)], axis=-1)
        b = np.stack([r[i + 1] * c, r[i + 1] * s, np.zeros_like(c)], axis=-1)
        quads.append(np.stack([a[:-1], b[:-1], b[1:], a[1:]], axis=1))
        rmid.append(np.full(len(ph) - 1, 0.5 * (r[i] + r[i + 1])))
    return np.concatenate(quads), np.concatenate(rmid)


def _dedupe(q):
    """Quads with two coincident consecutive corners become triangles repeating the last one."""
    d = np.linalg.norm(q - np.roll(q, -1, axis=0), axis=1)
    k = np.nonzero(d < 1e-12)[0]
    if k.size == 1:
        r = [q[(k[0] + 1 + j) % 4] for j in range(3)]
        return np.array(r + [r[-1]])
    return q


def check_encloses(hull: Mesh, fs: FreeSurface) -> None:
    """ValueError if the free-surface grid does not reach around the hull waterline."""
    hv = np.asarray(hull.vertices)
    wl = hv[np.abs(hv[:, :, 2]) < 1e-9][:, :2]
    fv = np.asarray(fs.vertices)[:, :, :2].reshape(-1, 2)
    if wl.size == 0:
        return
    if (fv[:, 0].max() <= wl[:, 0].max() or fv[:, 0].min() >= wl[:, 0].min()
            or fv[:, 1].max() <= np.abs(wl[:, 1]).max()):
        raise ValueError("the free-surface grid does not enclose the hull waterline; extend it"
                         " beyond the hull in x and y")
