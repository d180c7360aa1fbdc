"""Panel meshes: hulls and free-surface grids (docs/design.md sections 2 and 3.5).

Conventions (docs/design.md 2): x forward, y to port, z up, origin on the calm-water plane
above the centre of gravity; lengths in m. Panels are flat quadrilaterals given by four
corners ordered counter-clockwise when seen from the side the normal points to; a
triangle repeats its last corner. Hull normals point out of the body, into the water;
free-surface panels lie on z = 0 with normal +z.

A hull generator returns a `Mesh` whose static ``waterplane`` field describes its
waterline, which `free_surface_grid` uses to build a conforming free-surface grid.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np


def _is_concrete(x) -> bool:
    return not isinstance(x, jax.core.Tracer)


class Mesh(eqx.Module):
    """Flat-panel mesh.

    vertices: (n, 4, 3) corner coordinates [m].
    waterplane: static description of the waterline for the free-surface grid builder
    (None for meshes read from files).
    """

    vertices: jax.Array
    waterplane: Any = eqx.field(static=True, default=None)

    @classmethod
    def from_panels(cls, vertices, *, waterplane=None, check=True, above_tol=1e-9) -> Mesh:
        """Build a hull mesh from an (n, 4, 3) array of quadrilateral corners [m].

        A triangle repeats a corner. Raises ValueError naming the panel index and the
        problem for NaN coordinates, zero-area panels, panels above the free surface
        (z > 0) and inverted normals (inconsistent edge orientation with neighbours, or a
        negative enclosed volume, i.e. normals pointing into the body).
        """
        v = jnp.asarray(vertices, dtype=jnp.float64)
        if v.ndim != 3 or v.shape[1:] != (4, 3):
            raise ValueError(f"vertices must have shape (n, 4, 3); got {v.shape}")
        if check and _is_concrete(v):
            validate_hull(np.asarray(v), above_tol=above_tol)
        return cls(v, waterplane)

    @property
    def n_panels(self) -> int:
        return self.vertices.shape[0]

    @property
    def centers(self) -> jax.Array:
        """Panel centroids (n, 3) [m] (area-weighted centroid of the two triangles)."""
        v = self.vertices
        a1 = _tri_area(v[:, 0], v[:, 1], v[:, 2])
        a2 = _tri_area(v[:, 0], v[:, 2], v[:, 3])
        c1 = (v[:, 0] + v[:, 1] + v[:, 2]) / 3.0
        c2 = (v[:, 0] + v[:, 2] + v[:, 3]) / 3.0
        w = a1 + a2
        return (a1[:, None] * c1 + a2[:, None] * c2) / jnp.where(w > 0, w, 1.0)[:, None]

    @property
    def normals(self) -> jax.Array:
        """Unit normals (n, 3), cross product of the diagonals (into the fluid for hulls)."""
        v = self.vertices
        c = jnp.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1])
        return c / jnp.linalg.norm(c, axis=-1, keepdims=True)

    @property
    def areas(self) -> jax.Array:
        """Panel areas (n,) [m^2]."""
        v = self.vertices
        return 0.5 * jnp.linalg.norm(jnp.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1]), axis=-1)

    @property
    def volume(self) -> jax.Array:
        """Displaced volume [m^3] = integral of z n_z dS over the wetted hull (divergence
        theorem, the waterplane lid at z = 0 contributes nothing)."""
        return jnp.sum(self.centers[:, 2] * self.normals[:, 2] * self.areas)

    def mirrored(self) -> Mesh:
        """Mirror image about y = 0 (corner order reversed so normals stay outward)."""
        v = self.vertices * jnp.array([1.0, -1.0, 1.0])
        return Mesh(v[:, ::-1, :], self.waterplane)

    def half(self) -> Mesh:
        """Panels with centroid y > 0 (for the port/starboard symmetric solve)."""
        c = np.asarray(self.centers)
        idx = np.nonzero(c[:, 1] > 0)[0]
        return Mesh(self.vertices[idx], self.waterplane)

    # ------------------------------------------------------------------ I/O
    def to_meshio(self):
        """A meshio.Mesh with quad cells (triangles kept as degenerate quads)."""
        import meshio

        v = np.asarray(self.vertices).reshape(-1, 3)
        cells = np.arange(v.shape[0]).reshape(-1, 4)
        return meshio.Mesh(v, [("quad", cells)])

    def write(self, path: str) -> None:
        """Write through meshio (format from the extension, e.g. .vtk, .obj, .stl(triangulated))."""
        self.to_meshio().write(path)

    @classmethod
    def read(cls, path: str, *, half: bool | None = None) -> Mesh:
        """Read a hull mesh file (meshio formats, GDF), cut at z = 0, mirrored if a half,
        oriented and checked: `jaxses.hydro.read_hull` (tests/test_hydro_meshfile.py)."""
        from ._meshfile import read_hull

        return read_hull(path, half=half)

    @classmethod
    def from_meshio(cls, m, **kwargs) -> Mesh:
        """A Mesh from a meshio.Mesh's triangle and quad cells (`panels_from_meshio`), through
        `from_panels` (``kwargs``)."""
        from ._meshfile import panels_from_meshio

        return cls.from_panels(panels_from_meshio(m), **kwargs)


def _tri_area(a, b, c):
    return 0.5 * jnp.linalg.norm(jnp.cross(b - a, c - a), axis=-1)


# ---------------------------------------------------------------------- validation

def validate_hull(v: np.ndarray, above_tol: float = 1e-9) -> None:
    """Raise ValueError for the first bad panel of a hull mesh (see Mesh.from_panels)."""
    n = v.shape[0]
    bad = np.nonzero(~np.all(np.isfinite(v), axis=(1, 2)))[0]
    if bad.size:
        raise ValueError(f"panel {bad[0]}: NaN or infinite vertex coordinates")
    scale = max(float(np.ptp(v.reshape(-1, 3), axis=0).max()), 1e-300)
    area = 0.5 * np.linalg.norm(np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1]), axis=-1)
    bad = np.nonzero(area <= 1e-12 * scale**2)[0]
    if bad.size:
        raise ValueError(f"panel {bad[0]}: zero area (degenerate corners)")
    bad = np.nonzero(np.max(v[:, :, 2], axis=1) > above_tol * max(scale, 1.0))[0]
    if bad.size:
        raise ValueError(
            f"panel {bad[0]}: lies above the free surface (max z = {v[bad[0], :, 2].max():.4g} m > 0);"
            " clip the mesh at z = 0 (jaxses.hydro.hull_mesh cuts it there)")
    # edge orientation consistency (a flipped panel runs its shared edges the same way
    # as its neighbours)
    key = np.round(v.reshape(-1, 3) / scale * 1e8).astype(np.int64)
    _, vid = np.unique(key, axis=0, return_inverse=True)
    vid = vid.reshape(n, 4)
    a, b = vid, np.roll(vid, -1, axis=1)
    valid = a != b
    pid = np.repeat(np.arange(n)[:, None], 4, axis=1)
    a, b, pid = a[valid], b[valid], pid[valid]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    direction = np.where(a < b, 1, -1)
    order = np.lexsort((hi, lo))
    lo, hi, direction, pid = lo[order], hi[order], direction[order], pid[order]
    same = (lo[1:] == lo[:-1]) & (hi[1:] == hi[:-1])
    i = np.nonzero(same)[0]
    agree = direction[i] == direction[i + 1]        # same direction: inconsistent pair
    if np.any(agree):
        # orientation-consistent patches; inside each connected body the patch of largest
        # area is taken as correct and any other patch is inverted
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import connected_components

        pa, pb = pid[i], pid[i + 1]
        good = coo_matrix((np.ones((~agree).sum()), (pa[~agree], pb[~agree])), shape=(n, n))
        allg = coo_matrix((np.ones(pa.size), (pa, pb)), shape=(n, n))
        _, patch = connected_components(good, directed=False)
        _, body = connected_components(allg, directed=False)
        flagged = []
        for bdy in np.unique(body[pid[i][agree]]):
            members = np.nonzero(body == bdy)[0]
            patches = np.unique(patch[members])
            parea = [area[patch == q].sum() for q in patches]
            ref = patches[int(np.argmax(parea))]
            flagged.extend(members[patch[members] != ref].tolist())
        first = min(flagged)
        raise ValueError(
            f"panel {first}: inverted normal (its corner order disagrees with its neighbours,"
            f" {len(flagged)} panel(s) affected); reverse its corner order")
    nrm = np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1])
    cen = v.mean(axis=1)
    vol = float(np.sum(cen[:, 2] * nrm[:, 2] * 0.5))
    if vol < 0:
        raise ValueError(
            "panel 0: inverted normals (the mesh encloses a negative volume, normals point"
            " into the body); reverse the corner order of all panels")


# ---------------------------------------------------------------------- hull shapes

@dataclasses.dataclass(frozen=True)
class Waterplane:
    """Static waterline description for the free-surface builder (half plane y >= 0).

    kind: "polar" (axisymmetric body: ``radius`` and azimuth nodes ``phi``) or "strips"
    (H-grid: ``x_hull`` waterline x nodes, ``curves`` (n_curves, n_x) y-values of the
    strip boundary curves on x_hull, ``solid`` which strips are hull inside the hull x range,
    ``y_nodes`` per strip (tuple of fixed y nodes for solid strips, else None), and
    ``cushion`` (x_stern, x_bow, y_half) or None). ``x_centre`` [m] is the polar grid's centre
    on y = 0; ``x_ranges`` per strip the (first, last) index into ``x_hull`` of the hull
    bounding it, or None for a strip of water (empty: every solid strip spans all of
    ``x_hull``). Waterlines read from a mesh: `jaxses.hydro.waterplane_from_waterline`.
    """

    kind: str
    radius: float = 0.0
    phi: tuple = ()
    x_hull: tuple = ()
    curves: tuple = ()
    solid: tuple = ()
    y_nodes: tuple = ()
    cushion: Any = None
    draft: float = 0.0
    length: float = 0.0
    x_centre: float = 0.0
    x_ranges: tuple = ()


def _quad_grid(P):
    """Quads from a structured (n1+1, n2+1, 3) point array, corners (i,j),(i+1,j),(i+1,j+1),(i,j+1)."""
    return jnp.stack([P[:-1, :-1], P[1:, :-1], P[1:, 1:], P[:-1, 1:]], axis=2).reshape(-1, 4, 3)


def hemisphere(radius=1.0, n_polar: int = 12, n_azimuth: int = 32, waterline_clustering: float = 0.0) -> Mesh:
    """Floating hemisphere of radius R [m] centred at the origin, z <= 0.

    Flat quads between polar angles theta_i (uniform, theta from the bottom) and azimuths
    phi_k = 2 pi k / n_azimuth (n_azimuth even so no panel straddles y = 0).
    ``waterline_clustering`` in [0, 1) blends the uniform polar spacing with a sine spacing
    that refines the rows next to the waterline (where the hull meets the free-surface sheet).
    """
    if n_azimuth % 2:
        raise ValueError("n_azimuth must be even (port/starboard symmetry)")
    R = jnp.asarray(radius, dtype=jnp.float64)
    s_ = jnp.linspace(0.0, 1.0, n_polar + 1)
    th = 0.5 * jnp.pi * ((1 - waterline_clustering) * s_ + waterline_clustering * jnp.sin(0.5 * jnp.pi * s_))
    ph = jnp.linspace(0.0, 2 * jnp.pi, n_azimuth + 1)
    T, Ph = jnp.meshgrid(th, ph, indexing="ij")
    P = jnp.stack([R * jnp.sin(T) * jnp.cos(Ph), R * jnp.sin(T) * jnp.sin(Ph), -R * jnp.cos(T)], axis=-1)
    P = P.at[-1, :, 2].set(0.0)
    # order (i,k),(i,k+1),(i+1,k+1),(i+1,k): outward normal
    v = jnp.stack([P[:-1, :-1], P[:-1, 1:], P[1:, 1:], P[1:, :-1]], axis=2).reshape(-1, 4, 3)
    # bottom row: corners 0 and 1 coincide at the pole -> rotate to repeat the last corner
    nb = n_azimuth
    bottom = v[:nb]
    bottom = jnp.stack([bottom[:, 1], bottom[:, 2], bottom[:, 3], bottom[:, 3]], axis=1)
    v = jnp.concatenate([bottom, v[nb:]], axis=0)
    wp = Waterplane("polar", radius=float(radius) if _is_concrete(radius) else 0.0,
                    phi=tuple(np.linspace(0.0, np.pi, n_azimuth // 2 + 1)),
                    draft=float(radius) if _is_concrete(radius) else 0.0, length=2.0 * float(radius) if _is_concrete(radius) else 0.0)
    return Mesh.from_panels(v, waterplane=wp)


def _box_panels(x0, x1, y0, y1, T, nx, ny, nz, with_sides=True):
    """Box x0..x1, y0..y1, -T..0; outward normals."""
    X = jnp.linspace(x0, x1, nx + 1)
    Y = jnp.linspace(y0, y1, ny + 1)
    Z = jnp.linspace(-T, 0.0, nz + 1)
    out = []
    # bottom z=-T, normal -z: order CCW seen from below
    Xg, Yg = jnp.meshgrid(X, Y, indexing="ij")
    P = jnp.stack([Xg, Yg, -T * jnp.ones_like(Xg)], axis=-1)
    out.append(jnp.stack([P[:-1, :-1], P[:-1, 1:], P[1:, 1:], P[1:, :-1]], axis=2).reshape(-1, 4, 3))
    # side y=y1 (normal +y): (x,z) grid
    Xg, Zg = jnp.meshgrid(X, Z, indexing="ij")
    P = jnp.stack([Xg, y1 * jnp.ones_like(Xg), Zg], axis=-1)
    out.append(jnp.stack([P[:-1, :-1], P[:-1, 1:], P[1:, 1:], P[1:, :-1]], axis=2).reshape(-1, 4, 3))
    P = jnp.stack([Xg, y0 * jnp.ones_like(Xg), Zg], axis=-1)
    out.append(jnp.stack([P[:-1, :-1], P[1:, :-1], P[1:, 1:], P[:-1, 1:]], axis=2).reshape(-1, 4, 3))
    # ends x=x1 (normal +x), x=x0
    Yg, Zg = jnp.meshgrid(Y, Z, indexing="ij")
    P = jnp.stack([x1 * jnp.ones_like(Yg), Yg, Zg], axis=-1)
    out.append(jnp.stack([P[:-1, :-1], P[1:, :-1], P[1:, 1:], P[:-1, 1:]], axis=2).reshape(-1, 4, 3))
    P = jnp.stack([x0 * jnp.ones_like(Yg), Yg, Zg], axis=-1)
    out.append(jnp.stack([P[:-1, :-1], P[:-1, 1:], P[1:, 1:], P[1:, :-1]], axis=2).reshape(-1, 4, 3))
    return jnp.concatenate(out, axis=0), X, Y


def barge(length=2.0, beam=1.0, draft=0.5, nx: int = 10, ny: int = 6, nz: int = 4) -> Mesh:
    """Rectangular box barge L x B x T [m], centred at the origin (ny even)."""
    if ny % 2:
        raise ValueError("ny must be even (port/starboard symmetry)")
    v, X, Y = _box_panels(-0.5 * length, 0.5 * length, -0.5 * beam, 0.5 * beam, draft, nx, ny, nz)
    wp = _strips_waterplane(np.asarray(X) if _is_concrete(X) else np.linspace(-0.5, 0.5, nx + 1),
                            [(0.0, 0.5 * float(beam) if _is_concrete(beam) else 0.0)],
                            wall_ended=True, end_y=[np.asarray(Y)[ny // 2:] if _is_concrete(Y) else None],
                            draft=draft, length=length)
    return Mesh.from_panels(v, waterplane=wp)


def _strips_waterplane(x_hull, hulls, wall_ended, end_y, draft, length, cushion=None, half_breadth=None):
    """Waterplane of one or two hull footprints in y >= 0.

    hulls: list of (y_centre, half_beam) per hull footprint (y_centre = 0 for a centred hull);
    half_breadth: optional callable b(x) replacing the constant half beam.
    """
    xh = np.asarray(x_hull, float)
    curves, solid, ynodes = [], [], []
    for (yc, hb), ey in zip(hulls, end_y):
        b = half_breadth(xh) if half_breadth is not None else np.full_like(xh, hb)
        if yc == 0.0:
            curves.append(b)
            solid.append(True)
            ynodes.append(tuple(ey) if (wall_ended and ey is not None) else None)
        else:
            curves.append(yc - b)
            curves.append(yc + b)
            solid.extend([False, True])
            ynodes.extend([None, tuple(ey) if (wall_ended and ey is not None) else None])
    return Waterplane("strips", x_hull=tuple(xh), curves=tuple(tuple(c) for c in curves),
                      solid=tuple(solid), y_nodes=tuple(ynodes), cushion=cushion,
                      draft=float(draft) if _is_concrete(draft) else 0.0,
                      length=float(length) if _is_concrete(length) else 0.0)


def wigley(length=2.0, beam=0.2, draft=0.125, nx: int = 16, nz: int = 4, yc=0.0, side="both") -> Mesh:
    """Wigley-type slender hull y = +-(B/2)(1 - (2x/L)^2)(1 - (z/T)^2) [m].

    Closed at the keel (y = 0 at z = -T) and at the ends (y = 0 at x = +-L/2); nodes cosine
    spaced in x. ``yc`` offsets the hull centre plane (for catamaran demi-hulls).
    """
    s = jnp.linspace(0.0, jnp.pi, nx + 1)
    X = -0.5 * length * jnp.cos(s)
    Z = jnp.linspace(-draft, 0.0, nz + 1)
    Xg, Zg = jnp.meshgrid(X, Z, indexing="ij")
    Yg = 0.5 * beam * (1 - (2 * Xg / length) ** 2) * (1 - (Zg / draft) ** 2)
    Pp = jnp.stack([Xg, yc + Yg, Zg], axis=-1)
    Ps = jnp.stack([Xg, yc - Yg, Zg], axis=-1)
    vp = jnp.stack([Pp[:-1, :-1], Pp[:-1, 1:], Pp[1:, 1:], Pp[1:, :-1]], axis=2).reshape(-1, 4, 3)
    vs = jnp.stack([Ps[:-1, :-1], Ps[1:, :-1], Ps[1:, 1:], Ps[:-1, 1:]], axis=2).reshape(-1, 4, 3)
    v = jnp.concatenate([vp, vs], axis=0)
    v = _fix_degenerate(v)
    xh = np.asarray(X) if _is_concrete(X) else None
    L = float(length) if _is_concrete(length) else 2.0
    B = float(beam) if _is_concrete(beam) else 0.2
    wp = None
    if xh is not None:
        wp = _strips_waterplane(xh, [(yc, 0.5 * B)], wall_ended=False, end_y=[None], draft=draft,
                                length=length, half_breadth=lambda x: 0.5 * B * (1 - (2 * x / L) ** 2))
    return Mesh(v, wp) if not _is_concrete(v) else Mesh.from_panels(v, waterplane=wp)


def _fix_degenerate(v):
    """Turn quads with two coincident consecutive corners into triangles repeating the last corner."""
    if not _is_concrete(v):
        return v
    vn = np.asarray(v)
    out = vn.copy()
    for i in range(vn.shape[0]):
        p = vn[i]
        d = np.linalg.norm(p - np.roll(p, -1, axis=0), axis=1)
        k = np.nonzero(d < 1e-12)[0]
        if k.size == 1:
            q = [p[(k[0] + 1 + j) % 4] for j in range(3)]
            out[i] = np.array(q + [q[-1]])
    return jnp.asarray(out)


def catamaran(separation=1.0, demihull="barge", **kwargs) -> Mesh:
    """Two identical demi-hulls with centre planes at y = +-separation/2 [m].

    demihull: "barge" (kwargs length, beam, draft, nx, ny, nz) or "wigley" (length, beam,
    draft, nx, nz). The inner strip between the hulls is flagged as the cushion footprint
    (x between the hull ends, |y| < separation/2 - beam/2).
    """
    s = 0.5 * separation
    if demihull == "barge":
        L = kwargs.get("length", 2.0); B = kwargs.get("beam", 0.3); T = kwargs.get("draft", 0.2)
        nx = kwargs.get("nx", 10); ny = kwargs.get("ny", 2); nz = kwargs.get("nz", 3)
        vp, X, Y = _box_panels(-0.5 * L, 0.5 * L, s - 0.5 * B, s + 0.5 * B, T, nx, ny, nz)
        vs, _, _ = _box_panels(-0.5 * L, 0.5 * L, -s - 0.5 * B, -s + 0.5 * B, T, nx, ny, nz)
        v = jnp.concatenate([vp, vs], axis=0)
        wp = _strips_waterplane(np.asarray(X), [(float(s), 0.5 * float(B))], wall_ended=True,
                                end_y=[np.asarray(Y)], draft=T, length=L,
                                cushion=(-0.5 * float(L), 0.5 * float(L), float(s) - 0.5 * float(B)))
    elif demihull == "wigley":
        L = kwargs.get("length", 2.0); B = kwargs.get("beam", 0.2); T = kwargs.get("draft", 0.125)
        mp = wigley(L, B, T, kwargs.get("nx", 16), kwargs.get("nz", 4), yc=s)
        ms = wigley(L, B, T, kwargs.get("nx", 16), kwargs.get("nz", 4), yc=-s)
        v = jnp.concatenate([mp.vertices, ms.vertices], axis=0)
        wp = Waterplane("strips", x_hull=mp.waterplane.x_hull, curves=mp.waterplane.curves,
                        solid=mp.waterplane.solid, y_nodes=mp.waterplane.y_nodes,
                        cushion=(-0.5 * L, 0.5 * L, float(s)), draft=T, length=L)
    else:
        raise ValueError(f"unknown demihull {demihull!r}; use 'barge' or 'wigley'")
    if float(s) <= 0.5 * float(kwargs.get("beam", 0.3 if demihull == "barge" else 0.2)):
        raise ValueError("separation must exceed the demi-hull beam (the hulls overlap)")
    return Mesh.from_panels(v, waterplane=wp)
