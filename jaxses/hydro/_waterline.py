"""The waterline of a hull mesh: cut at z = 0, loops, checks (docs/design.md 3.5.1).

A hull mesh is an (n, 4, 3) array of flat panels (corners counter-clockwise seen from the
water, a triangle repeating its last corner; `jaxses.hydro.Mesh`). Its waterline is the
set of mesh edges on the calm-water plane z = 0 that belong to one panel only; they form
one closed loop per surface-piercing hull. `waterline_loops` finds and checks them,
`clip_at_waterline` first removes what lies above z = 0, and `waterplane_from_waterline`
turns the loops into the strip description (`Waterplane`) from which
`jaxses.hydro.free_surface_grid` builds the free-surface grid.

Lengths in m. All geometry here is NumPy float64 on concrete arrays (outside jit).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ._mesh import Waterplane

_REL_TOL = 1e-9        # coordinates within this fraction of the mesh size are the same point


def mesh_tolerance(v: np.ndarray) -> float:
    """Length tolerance [m] for a mesh: 1e-9 of its largest bounding-box side (at least 1e-9 m).
    Used by every test of tests/test_hydro_waterline.py."""
    pts = np.asarray(v, float).reshape(-1, 3)
    return _REL_TOL * max(float(np.ptp(pts, axis=0).max()), 1.0)


def _fmt(p) -> str:
    """Coordinates for an error message, rounded to 1e-9 m (tests/test_hydro_waterline.py, the error tests)."""
    return "(" + ", ".join(f"{round(float(c), 9) + 0.0:.6g}" for c in p) + ")"


# ---------------------------------------------------------------------- clipping at z = 0

def clip_at_waterline(vertices, tol: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Part of a hull mesh below the calm-water plane: panels (m, 4, 3) [m] and, per panel,
    the index of the input panel it came from (m,).

    Corners with |z| <= tol (default `mesh_tolerance`) are put on z = 0. Panels wholly at
    z >= 0 (above water, or lying in z = 0: a lid or a deck at the waterline) are dropped;
    panels crossing z = 0 are clipped to z <= 0 (Sutherland-Hodgman against the half space),
    the cut point of an edge computed from its endpoints in a fixed (lexicographic) order so
    that the two panels sharing the edge get the same point bit for bit. A clipped polygon
    of 3 corners becomes a triangle, of 4 a quad, of 5 a quad and a triangle (fan from its
    first corner). Corner order, hence the normal's direction, is kept.
    Tested in tests/test_hydro_waterline.py (clipped hemisphere and box: volume, waterline).
    """
    v = np.array(vertices, dtype=float)
    if v.ndim != 3 or v.shape[1:] != (4, 3):
        raise ValueError(f"vertices must have shape (n, 4, 3); got {v.shape}")
    if tol is None:
        tol = mesh_tolerance(v)
    z = v[:, :, 2]
    z[np.abs(z) <= tol] = 0.0
    below = np.all(z <= 0.0, axis=1) & np.any(z < 0.0, axis=1)
    cross = np.any(z < 0.0, axis=1) & np.any(z > 0.0, axis=1)
    out = [v[below]]
    src = [np.nonzero(below)[0]]
    extra, extra_src = [], []
    for i in np.nonzero(cross)[0]:
        poly = _clip_polygon(_distinct_corners(v[i]))
        for p in _split_polygon(poly):
            extra.append(p)
            extra_src.append(i)
    if extra:
        out.append(np.asarray(extra))
        src.append(np.asarray(extra_src, int))
    panels = np.concatenate(out, axis=0)
    origin = np.concatenate(src)
    order = np.argsort(origin, kind="stable")
    return panels[order], origin[order]


def _distinct_corners(p):
    """The corners of a panel without consecutive repeats (a triangle's repeated corner);
    tests/test_hydro_waterline.py::test_clip_triangles_and_sloped."""
    keep = [q for j, q in enumerate(p) if not np.array_equal(q, p[j - 1]) or j == 0]
    if len(keep) > 1 and np.array_equal(keep[0], keep[-1]):
        keep = keep[:-1]
    return keep


def _cut(a, b):
    """Point [m] of the segment a-b on z = 0, linear interpolation t = z_a / (z_a - z_b)
    computed in lexicographic endpoint order (tests/test_hydro_waterline.py, clipping tests)."""
    if tuple(b) < tuple(a):
        a, b = b, a
    t = a[2] / (a[2] - b[2])
    p = a + t * (b - a)
    p[2] = 0.0
    return p


def _clip_polygon(poly):
    """Sutherland-Hodgman clip of a polygon (list of corners [m]) to z <= 0 (tests/test_hydro_waterline.py)."""
    out = []
    n = len(poly)
    for j in range(n):
        a, b = poly[j], poly[(j + 1) % n]
        if a[2] <= 0.0:
            out.append(a)
        if (a[2] < 0.0 < b[2]) or (b[2] < 0.0 < a[2]):
            out.append(_cut(a, b))
    # drop consecutive duplicates (a corner on z = 0 next to its own cut point)
    res = []
    for q in out:
        if not res or not np.array_equal(q, res[-1]):
            res.append(q)
    if len(res) > 1 and np.array_equal(res[0], res[-1]):
        res.pop()
    return res


def _split_polygon(poly):
    """A clipped polygon as panels of 4 corners: triangle (last repeated), quad, or a quad
    and a triangle for 5 corners (tests/test_hydro_waterline.py::test_clip_box_reaching_above)."""
    if len(poly) < 3:
        return []
    if len(poly) == 3:
        return [np.array([poly[0], poly[1], poly[2], poly[2]])]
    if len(poly) == 4:
        return [np.array(poly)]
    return [np.array(poly[:4]), np.array([poly[0], poly[3], poly[4], poly[4]])]


# ---------------------------------------------------------------------- edges

def vertex_ids(v: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Merge panel corners closer than about ``tol`` [m] (rounded to a grid of spacing tol):
    returns the corner ids (n, 4) and the unique points (k, 3) [m] (tests/test_hydro_waterline.py)."""
    key = np.round(v.reshape(-1, 3) / tol).astype(np.int64)
    uniq, first, vid = np.unique(key, axis=0, return_index=True, return_inverse=True)
    return vid.reshape(v.shape[0], 4), v.reshape(-1, 3)[first]


def boundary_edges(v: np.ndarray, tol: float):
    """Edges of a panel mesh used by exactly one panel, and edges used by more than two.

    Returns (edges (e, 2) directed as in their panel, panel index (e,), points (k, 3),
    non-manifold edges (f, 2) undirected, non-manifold panel index (f,)). Edges of zero
    length (a triangle's repeated corner) are skipped. Tested in tests/test_hydro_waterline.py
    (test_error_open_mesh, test_error_non_manifold).
    """
    vid, pts = vertex_ids(v, tol)
    n = v.shape[0]
    a, b = vid, np.roll(vid, -1, axis=1)
    valid = a != b
    pid = np.repeat(np.arange(n)[:, None], 4, axis=1)[valid]
    a, b = a[valid], b[valid]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    und = np.stack([lo, hi], axis=1)
    _, inv, cnt = np.unique(und, axis=0, return_inverse=True, return_counts=True)
    inv = inv.ravel()
    once = cnt[inv] == 1
    many = cnt[inv] > 2
    return (np.stack([a[once], b[once]], axis=1), pid[once], pts, und[many], pid[many])


# ---------------------------------------------------------------------- loops

@dataclasses.dataclass(frozen=True)
class Waterline:
    """Waterline loops of a hull mesh: ``loops`` a tuple of (m_k, 2) arrays of (x, y) [m],
    one per hull, each counter-clockwise seen from above and not repeating its first point;
    ``tol`` the length tolerance used [m]. Made by `waterline_loops` (tests/test_hydro_waterline.py)."""

    loops: tuple
    tol: float

    @property
    def n_hulls(self) -> int:
        return len(self.loops)


def waterline_loops(vertices, tol: float | None = None) -> Waterline:
    """Waterline loops of a hull mesh lying in z <= 0 (clip it first, `clip_at_waterline`).

    Algorithm: the mesh's boundary edges (used by one panel) must all lie on z = 0; they are
    chained through their shared corners into closed loops (every waterline corner must join
    exactly two of them), each loop oriented counter-clockwise by the sign of its shoelace
    area. Then the checks: no loop crosses itself (segment-pair intersection tests), no two
    loops cross, no loop lies inside another (hulls overlapping, or a moonpool).
    Raises ValueError, saying what is wrong and where (coordinates in m, panel indices), for:
    an edge shared by more than two panels, a boundary edge below z = 0 (an open mesh), a
    mesh with no waterline (a submerged body), a corner where the waterline branches, a
    self-crossing loop, and crossing or nested loops.
    Tested in tests/test_hydro_waterline.py (one test per error).
    """
    v = np.asarray(vertices, dtype=float)
    if tol is None:
        tol = mesh_tolerance(v)
    if np.any(v[:, :, 2] > tol):
        k = int(np.nonzero(np.any(v[:, :, 2] > tol, axis=1))[0][0])
        raise ValueError(f"panel {k}: lies above the free surface (max z = {v[k, :, 2].max():.4g} m);"
                         " clip the mesh at z = 0 first (jaxses.hydro.clip_at_waterline or hull_mesh)")
    edges, epan, pts, many, mpan = boundary_edges(v, tol)
    if many.size:
        p, q = pts[many[0, 0]], pts[many[0, 1]]
        raise ValueError(f"the hull mesh is not a surface: the edge from {_fmt(p)} to {_fmt(q)} m (panel"
                         f" {int(mpan[0])}) is shared by more than two panels ({len(np.unique(many, axis=0))}"
                         " such edge(s))")
    on_wl = (np.abs(pts[edges[:, 0], 2]) <= tol) & (np.abs(pts[edges[:, 1], 2]) <= tol)
    if not np.all(on_wl):
        off = np.nonzero(~on_wl)[0]
        p, q = pts[edges[off[0], 0]], pts[edges[off[0], 1]]
        hint = ""
        ey = pts[edges[off], 1]
        if np.all(np.abs(ey) <= tol) and np.all(pts[:, 1] >= -tol):
            hint = ("; all of them lie on y = 0 with the mesh in y >= 0: if it is one half of a symmetric"
                    " hull, read it with half=True (jaxses.hydro.hull_mesh) to mirror it")
        raise ValueError(f"the hull mesh is open below the waterline: {len(off)} edge(s) belong to one"
                         f" panel only, the first from {_fmt(p)} to {_fmt(q)} m (panel {int(epan[off[0]])})"
                         + hint)
    if edges.shape[0] == 0:
        raise ValueError("the hull mesh has no waterline (no panel edge on z = 0): a fully submerged body"
                         " has no waterline for the free-surface grid; the hull must pierce z = 0")
    loops = _chain(edges, pts, tol)
    loops = [lp if _area(lp) > 0 else lp[::-1] for lp in loops]
    for k, lp in enumerate(loops):
        hit = _self_crossing(lp, tol)
        if hit is not None:
            raise ValueError(f"waterline {k} crosses itself near (x, y) = {_fmt(hit)} m")
    for i in range(len(loops)):
        for j in range(i + 1, len(loops)):
            hit = _crossing(loops[i], loops[j], tol)
            if hit is not None:
                raise ValueError(f"the waterlines of hulls {i} and {j} cross near (x, y) = {_fmt(hit)} m:"
                                 " the hulls overlap")
            for a, b in ((i, j), (j, i)):
                if _inside(loops[b][0], loops[a]):
                    raise ValueError(f"waterline {b} lies inside waterline {a} (near (x, y) ="
                                     f" {_fmt(loops[b][0])} m): overlapping hulls or a moonpool, not"
                                     " supported")
    order = np.argsort([float(np.min(lp[:, 1])) for lp in loops], kind="stable")
    return Waterline(tuple(loops[i] for i in order), float(tol))


def _chain(edges, pts, tol):
    """Closed loops (lists of (x, y)) from undirected waterline edges; ValueError where a
    corner does not join exactly two of them (tests/test_hydro_waterline.py::test_error_branching)."""
    from collections import defaultdict

    adj = defaultdict(list)
    for e, (a, b) in enumerate(edges):
        adj[int(a)].append((int(b), e))
        adj[int(b)].append((int(a), e))
    for node, nb in adj.items():
        if len(nb) != 2:
            raise ValueError(f"the waterline branches at (x, y) = {_fmt(pts[node, :2])} m: {len(nb)} waterline"
                             " edges meet there (two hulls touching, or a gap in the mesh)")
    used = np.zeros(len(edges), bool)
    loops = []
    for start in range(len(edges)):
        if used[start]:
            continue
        a, b = int(edges[start, 0]), int(edges[start, 1])
        used[start] = True
        seq = [a]
        prev, cur = a, b
        while cur != a:
            seq.append(cur)
            nxt = [(n, e) for n, e in adj[cur] if not used[e]]
            n, e = nxt[0]
            used[e] = True
            prev, cur = cur, n
        del prev
        loops.append(pts[np.asarray(seq), :2].copy())
    return loops


def _area(lp):
    """Signed (shoelace) area [m^2] of a closed polygon (m, 2), > 0 counter-clockwise
    (tests/test_hydro_waterline.py::test_clip_box_reaching_above)."""
    x, y = lp[:, 0], lp[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _segment_hits(p1, p2, q1, q2, tol):
    """For segment arrays p1-p2 (m, 2) and q1-q2 (k, 2): (m, k) mask of proper crossings or
    touchings: p1 + s (p2 - p1) = q1 + t (q2 - q1) with s, t in [0, 1] (widened by tol [m]
    along each segment); parallel segments never hit (tests/test_hydro_waterline.py, crossing tests)."""
    d1 = (p2 - p1)[:, None, :]
    d2 = (q2 - q1)[None, :, :]
    r = q1[None, :, :] - p1[:, None, :]
    den = d1[..., 0] * d2[..., 1] - d1[..., 1] * d2[..., 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (r[..., 0] * d2[..., 1] - r[..., 1] * d2[..., 0]) / den
        t = (r[..., 0] * d1[..., 1] - r[..., 1] * d1[..., 0]) / den
    L1 = np.linalg.norm(d1, axis=-1)
    L2 = np.linalg.norm(d2, axis=-1)
    e1, e2 = tol / np.maximum(L1, tol), tol / np.maximum(L2, tol)
    hit = (np.abs(den) > 0) & (s >= -e1) & (s <= 1 + e1) & (t >= -e2) & (t <= 1 + e2)
    return hit, s


def _self_crossing(lp, tol):
    """A point [m] where a closed polygon crosses itself (non-adjacent edges meet), or None
    (tests/test_hydro_waterline.py::test_error_self_crossing)."""
    m = len(lp)
    a, b = lp, np.roll(lp, -1, axis=0)
    hit, s = _segment_hits(a, b, a, b, tol)
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    gap = np.abs(i - j)
    hit &= (gap > 1) & (gap < m - 1)
    if not np.any(hit):
        return None
    ii, jj = np.argwhere(hit)[0]
    return a[ii] + s[ii, jj] * (b[ii] - a[ii])


def _crossing(p, q, tol):
    """A point [m] where polygons p and q meet, or None
    (tests/test_hydro_waterline.py::test_error_crossing_hulls)."""
    hit, s = _segment_hits(p, np.roll(p, -1, axis=0), q, np.roll(q, -1, axis=0), tol)
    if not np.any(hit):
        return None
    ii, jj = np.argwhere(hit)[0]
    b = np.roll(p, -1, axis=0)
    return p[ii] + s[ii, jj] * (b[ii] - p[ii])


def _inside(pt, lp):
    """Whether the point lies inside the closed polygon (even-odd ray casting;
    tests/test_hydro_waterline.py::test_error_nested_hulls)."""
    x, y = lp[:, 0], lp[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    with np.errstate(divide="ignore", invalid="ignore"):
        cond = ((y > pt[1]) != (yn > pt[1])) & (pt[0] < (xn - x) * (pt[1] - y) / (yn - y) + x)
    return bool(np.count_nonzero(cond) % 2)


# ---------------------------------------------------------------------- grid description

def waterplane_from_waterline(wl: Waterline, polar: bool = True, circle_tol: float = 1e-6) -> Waterplane:
    """The half-plane (y >= 0) description of a waterline for `free_surface_grid`.

    * ``polar`` and a single hull whose waterline corners lie on one circle centred on y = 0
      (radii within ``circle_tol`` of their mean, relative): kind "polar" with that radius,
      centre x and the corners' azimuths in [0, pi] (the polar grid; zero speed only).
    * Otherwise kind "strips" (the H-grid): each hull's part in y >= 0 (a hull straddling
      y = 0 is cut there, the centreline closing it) is split at its aftmost and foremost
      corners into a lower and an upper chain y(x), which must be single-valued (strictly
      increasing x: every line x = const crosses a waterline at most twice), and end
      segments at x = x_min and x_max (transoms; a pointed end has none). ``x_hull`` is the
      union of all chains' x nodes, ``curves`` the chains interpolated on it (held constant
      beyond a hull's ends), ``solid`` marks the hull strips, ``x_ranges`` each hull's
      x extent, ``y_nodes`` the end segments' nodes as fractions of the strip width (stern
      and bow nodes merged). At most one hull may straddle y = 0, and the hulls must lie
      side by side: their chains ordered in y at every x.
    Raises ValueError naming the hull and the place otherwise.
    Tested in tests/test_hydro_fsgrid.py (parametric shapes: the same grid as their own
    description; errors).
    """
    tol = wl.tol
    halves = []
    for k, lp in enumerate(wl.loops):
        if np.min(lp[:, 1]) < -tol:
            if np.max(lp[:, 1]) <= tol:
                continue                      # a starboard hull: its port mirror is in the list
            halves.append((k, _port_half(lp, k, tol), True))
        else:
            halves.append((k, lp, False))
    if polar and len(wl.loops) == 1 and halves and halves[0][2]:
        lp = wl.loops[0]
        xc = 0.5 * (lp[:, 0].max() + lp[:, 0].min())
        r = np.hypot(lp[:, 0] - xc, lp[:, 1])
        if np.ptp(r) <= circle_tol * r.mean():
            h = halves[0][1]
            ph = np.arctan2(h[:, 1], h[:, 0] - xc)
            ph = np.sort(np.clip(np.where(np.abs(ph) <= 1e-12, 0.0, ph), 0.0, np.pi))
            ph[0], ph[-1] = 0.0, np.pi
            return Waterplane("polar", radius=float(r.mean()), phi=tuple(ph), x_centre=float(xc),
                              length=float(2 * r.mean()))
    centred = [k for k, _, c in halves if c]
    if len(centred) > 1:
        raise ValueError(f"hulls {centred[0]} and {centred[1]} both straddle y = 0 (hulls in tandem):"
                         " the strip free-surface grid needs the hulls side by side")
    chains = []
    for k, h, c in halves:
        chains.append((k, c) + _chains(h, k, tol))
    chains.sort(key=lambda ch: (not ch[1], float(np.min(ch[2][:, 1]))))
    xs = np.unique(np.concatenate([np.concatenate([ch[2][:, 0], ch[3][:, 0]]) for ch in chains]))
    keep = np.concatenate([[True], np.diff(xs) > tol])
    xh = xs[keep]
    curves, solid, ynodes, ranges = [], [], [], []
    for _k, c, lo, hi, ends in chains:
        clo = np.interp(xh, lo[:, 0], lo[:, 1])
        chi = np.interp(xh, hi[:, 0], hi[:, 1])
        i0 = int(np.argmin(np.abs(xh - lo[0, 0])))
        i1 = int(np.argmin(np.abs(xh - lo[-1, 0])))
        if not c:
            curves.append(clo)
            solid.append(False)
            ynodes.append(None)
            ranges.append(None)
        curves.append(chi)
        solid.append(True)
        ynodes.append(ends)
        ranges.append((i0, i1))
    bounds = np.vstack([np.zeros(len(xh))] + curves)
    dif = np.diff(bounds, axis=0)
    bad = np.argwhere(dif < -tol)
    if bad.size:
        s, i = bad[0]
        raise ValueError(f"the hulls overlap in y at x = {xh[i]:.6g} m (strip {s} of the y >= 0 half has"
                         " negative width): the strip free-surface grid needs the hulls side by side,"
                         " ordered in y at every x")
    return Waterplane("strips", x_hull=tuple(xh), curves=tuple(tuple(c) for c in curves),
                      solid=tuple(solid), y_nodes=tuple(ynodes), x_ranges=tuple(ranges),
                      length=float(xh[-1] - xh[0]))


def _port_half(lp, k, tol):
    """The y >= 0 part (m, 2) [m] of a loop straddling y = 0, from its foremost to its aftmost
    y = 0 corner, closed along y = 0 (counter-clockwise; tests/test_hydro_fsgrid.py, centred shapes)."""
    on = np.nonzero(np.abs(lp[:, 1]) <= tol)[0]
    if len(on) != 2:
        raise ValueError(f"waterline {k} straddles y = 0 but meets it at {len(on)} corner(s), not 2 (at its"
                         " ends): the mesh must be symmetric about y = 0 with no panel straddling it")
    a, b = (on[0], on[1]) if lp[on[0], 0] > lp[on[1], 0] else (on[1], on[0])
    m = len(lp)
    idx = [a]
    i = a
    while i != b:
        i = (i + 1) % m
        idx.append(i)
    h = lp[np.asarray(idx)].copy()
    if np.any(h[:, 1] < -tol):
        raise ValueError(f"waterline {k}: its part between the y = 0 crossings at x = {lp[a, 0]:.6g} and"
                         f" {lp[b, 0]:.6g} m is not in y >= 0 (the mesh is not symmetric about y = 0)")
    h[[0, -1], 1] = 0.0
    return h


def _chains(h, k, tol):
    """Lower and upper chains (x strictly increasing) of a counter-clockwise polygon in
    y >= 0, and its end-segment node fractions (None for pointed ends); ValueError where the
    polygon is not single-valued in x (tests/test_hydro_fsgrid.py;
    tests/test_hydro_waterline.py::test_error_not_x_monotone)."""
    x, y = h[:, 0], h[:, 1]
    m = len(h)
    xmin, xmax = x.min(), x.max()
    st = np.abs(x - xmin) <= tol
    bw = np.abs(x - xmax) <= tol
    for end, mask in (("aft", st), ("forward", bw)):
        runs = np.count_nonzero(mask & ~np.roll(mask, 1))
        if runs > 1:
            i = int(np.nonzero(mask)[0][0])
            raise ValueError(f"waterline {k} is not single-valued in x: it reaches its {end} end x ="
                             f" {x[i]:.6g} m {runs} times (near (x, y) = {_fmt(h[i])} m); the strip"
                             " free-surface grid needs every line x = const to cross a waterline at most"
                             " twice")
    s_lo = int(np.nonzero(st)[0][np.argmin(y[st])])
    s_hi = int(np.nonzero(st)[0][np.argmax(y[st])])
    b_lo = int(np.nonzero(bw)[0][np.argmin(y[bw])])
    b_hi = int(np.nonzero(bw)[0][np.argmax(y[bw])])

    def walk(i, j):
        out = [i]
        while i != j:
            i = (i + 1) % m
            out.append(i)
        return np.asarray(out)

    lo = h[walk(s_lo, b_lo)]
    hi = h[walk(b_hi, s_hi)][::-1]
    for name, ch in (("lower", lo), ("upper", hi)):
        d = np.diff(ch[:, 0])
        if np.any(d <= tol):
            i = int(np.nonzero(d <= tol)[0][0])
            raise ValueError(f"waterline {k} is not single-valued in x: its {name} side turns back or runs"
                             f" across near (x, y) = {_fmt(ch[i])} m; the strip free-surface grid needs every"
                             " line x = const to cross a waterline at most twice")
    fr = []
    for seg in (walk(s_hi, s_lo), walk(b_lo, b_hi)):
        if len(seg) < 2:
            continue
        ys = y[seg]
        if np.any(np.abs(x[seg] - x[seg[0]]) > tol) or ys[-1] == ys[0]:
            raise ValueError(f"waterline {k}: its end at x = {x[seg[0]]:.6g} m is not a straight transverse edge")
        fr.append((ys - ys[0]) / (ys[-1] - ys[0]))
    ends = None
    if fr:
        f = np.unique(np.round(np.concatenate(fr), 12))
        ends = tuple(np.clip(f, 0.0, 1.0))
    return lo, hi, ends
