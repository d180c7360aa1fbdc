"""The waterline of a hull mesh (jaxses.hydro._waterline; docs/design.md 3.5.1): clipping at
z = 0, loops, and one error per bad waterline. Then the raw hemisphere (no waterplane)
against Hulme (1982), slow-marked."""

import numpy as np
import pytest

import jaxses.hydro as H

RHO, G = 1025.0, 9.81


def box(L=2.0, B=1.0, T=0.5, F=0.0, nx=8, ny=4, nz=4, xc=0.0, yc=0.0, deck=True):
    """Closed box x in xc +- L/2, y in yc +- B/2, z from -T to F (a deck at z = F when F > 0)."""
    v = np.asarray(H.barge(L, B, T + F, nx=nx, ny=ny, nz=nz).vertices) + [xc, yc, F]
    if F > 0 and deck:
        X, Y = np.linspace(xc - L / 2, xc + L / 2, nx + 1), np.linspace(yc - B / 2, yc + B / 2, ny + 1)
        Xg, Yg = np.meshgrid(X, Y, indexing="ij")
        P = np.stack([Xg, Yg, np.full_like(Xg, F)], -1)
        top = np.stack([P[:-1, :-1], P[1:, :-1], P[1:, 1:], P[:-1, 1:]], axis=2).reshape(-1, 4, 3)
        v = np.concatenate([v, top])
    return v


def tri(v):
    """Each quad split into two triangles (repeated last corner; triangles kept), along the
    diagonal whose triangles' normals stay closest to the quad's (as a CAD export would)."""
    q = ~np.all(v[:, 2] == v[:, 3], axis=1)
    n = np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1])

    def unit(a):
        return a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), 1e-300)

    def pair(i, j, k, l):
        t1 = np.stack([v[:, i], v[:, j], v[:, k], v[:, k]], axis=1)
        t2 = np.stack([v[:, i], v[:, k], v[:, l], v[:, l]], axis=1)
        c = [np.sum(unit(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])) * unit(n), axis=1) for t in (t1, t2)]
        return t1, t2, np.minimum(*c)

    a1, a2, ca = pair(0, 1, 2, 3)
    b1, b2, cb = pair(1, 2, 3, 0)
    use_b = (cb > ca)[:, None, None]
    t1, t2 = np.where(use_b, b1, a1), np.where(use_b, b2, a2)
    return np.concatenate([np.where(q[:, None, None], t1, v), t2[q]])


def test_clip_box_reaching_above():
    """A closed box 0.3 m above water, quads crossing z = 0: the part below has the box's
    displaced volume, and its waterline is the 2 x 1 rectangle (counter-clockwise)."""
    v, src = H.clip_at_waterline(box(F=0.3, nz=4))
    m = H.Mesh.from_panels(v)
    assert abs(float(m.volume) - 1.0) < 1e-12
    assert np.all(v[:, :, 2] <= 0) and src.shape == (v.shape[0],)
    wl = H.waterline_loops(v)
    assert wl.n_hulls == 1
    lp = wl.loops[0]
    assert abs(0.5 * np.sum(lp[:, 0] * np.roll(lp[:, 1], -1) - np.roll(lp[:, 0], -1) * lp[:, 1]) - 2.0) < 1e-12


def test_clip_triangles_and_sloped():
    """Triangulated hemisphere lifted 0.3 m (crossing triangles give triangles and quads):
    the cut waterline is the circle of radius sqrt(1 - 0.3^2) through the clipped edges."""
    v = tri(np.asarray(H.hemisphere(1.0, 8, 24).vertices))
    v = v.copy()
    v[:, :, 2] += 0.3
    c, _ = H.clip_at_waterline(v)
    wl = H.waterline_loops(c)
    r = np.hypot(*wl.loops[0].T)
    assert np.all(r <= np.sqrt(1 - 0.09) + 1e-12) and np.all(r > 0.9)
    vol = float(H.Mesh.from_panels(c).volume)
    exact = np.pi * (2 / 3 - 0.3 + 0.3**3 / 3)               # sphere cap below z = 0
    assert abs(vol / exact - 1) < 0.03                     # inscribed polyhedron: measured -2.3%


def test_catamaran_two_loops():
    wl = H.waterline_loops(np.asarray(H.catamaran(1.2, "wigley").vertices))
    assert wl.n_hulls == 2
    assert np.all(wl.loops[0][:, 1] < 0) and np.all(wl.loops[1][:, 1] > 0)


# ---------------------------------------------------------------- one error per bad waterline

def test_error_open_mesh():
    v = box()
    v = np.delete(v, 3, axis=0)                        # a bottom panel missing
    with pytest.raises(ValueError, match=r"open below the waterline: 4 edge\(s\).*panel"):
        H.waterline_loops(v)


def test_error_above_water():
    with pytest.raises(ValueError, match="above the free surface.*clip"):
        H.waterline_loops(box(F=0.3))


def test_error_submerged():
    w = box(F=0.2)
    w[:, :, 2] -= 1.0                                  # a closed box wholly under water
    with pytest.raises(ValueError, match="no waterline"):
        H.waterline_loops(w)


def test_error_branching():
    """Two hemispheres touching at one waterline point: the waterline branches there."""
    a = np.asarray(H.hemisphere(1.0, 4, 16).vertices) + [1.0, 0.0, 0.0]
    b = np.asarray(H.hemisphere(1.0, 4, 16).vertices) - [1.0, 0.0, 0.0]
    with pytest.raises(ValueError, match=r"branches at \(x, y\) = \(0, 0\)"):
        H.waterline_loops(np.concatenate([a, b]))


def test_error_crossing_hulls():
    a = box(L=2.0, B=1.0, nx=4, ny=2, nz=1)
    b = box(L=1.0, B=0.5, T=0.3, xc=1.1, yc=0.55, nx=2, ny=2, nz=1)
    with pytest.raises(ValueError, match="hulls 0 and 1 cross near"):
        H.waterline_loops(np.concatenate([a, b]))


def test_error_nested_hulls():
    a = box(L=2.0, B=1.0, nx=4, ny=2, nz=1)
    b = box(L=0.5, B=0.25, T=0.2, nx=2, ny=2, nz=1)
    with pytest.raises(ValueError, match="lies inside waterline"):
        H.waterline_loops(np.concatenate([a, b]))


def test_error_self_crossing():
    """A bow-tie waterline: a prism over a self-crossing quadrilateral."""
    q = np.array([[0, 0], [1, 1], [1, 0], [0, 1]], float)   # crosses itself at (0.5, 0.5)
    side = []
    for i in range(4):
        a, b = q[i], q[(i + 1) % 4]
        side.append([[a[0], a[1], 0], [a[0], a[1], -1], [b[0], b[1], -1], [b[0], b[1], 0]])
    bottom = [[[0, 0, -1], [0, 1, -1], [1, 0, -1], [1, 1, -1]]]
    v = np.asarray(side + bottom, float)
    with pytest.raises(ValueError, match=r"crosses itself near \(x, y\) = \(0.5, 0.5\)"):
        H.waterline_loops(v)


def test_error_non_manifold():
    v = box(nx=2, ny=2, nz=1)
    with pytest.raises(ValueError, match="shared by more than two panels"):
        H.waterline_loops(np.concatenate([v, v[:1]]))


def test_error_not_x_monotone():
    """A U-shaped (in plan) hull: lines x = const cross its waterline four times."""
    # C-shape: polygon (0,0) (2,0) (2,0.4) (0.4,0.4) (0.4,1.6) (2,1.6) (2,2) (0,2), extruded
    c = np.array([[0, 0], [2, 0], [2, .4], [.4, .4], [.4, 1.6], [2, 1.6], [2, 2], [0, 2]], float) + [0, 1]
    side = []
    for i in range(len(c)):
        a, b = c[i], c[(i + 1) % len(c)]
        side.append([[a[0], a[1], 0], [b[0], b[1], 0], [b[0], b[1], -1], [a[0], a[1], -1]])
    bot = [[[0, 1, -1], [2, 1, -1], [2, 1.4, -1], [0.4, 1.4, -1]], [[0, 1, -1], [.4, 1.4, -1], [.4, 2.6, -1], [0, 3, -1]],
           [[0.4, 2.6, -1], [2, 2.6, -1], [2, 3, -1], [0, 3, -1]]]
    v = np.concatenate([np.asarray(side, float), np.asarray(bot, float)])
    v = np.concatenate([v, v[:, ::-1] * [1, -1, 1]])
    wl = H.waterline_loops(v)
    with pytest.raises(ValueError, match="not single-valued in x"):
        H.waterplane_from_waterline(wl)


def test_error_tandem_hulls():
    """Two centred hulls one behind the other: the strip grid needs them side by side."""
    a = box(L=1.0, B=1.0, xc=-1.0, nx=2, ny=2, nz=1)
    b = box(L=1.0, B=1.0, xc=1.0, nx=2, ny=2, nz=1)
    wl = H.waterline_loops(np.concatenate([a, b]))
    with pytest.raises(ValueError, match="tandem"):
        H.waterplane_from_waterline(wl)


# ---------------------------------------------------------------- raw hemisphere vs Hulme (1982)

HULME = {0.1: (0.8627, 0.1816), 0.5: (0.5861, 0.3391), 1.0: (0.4284, 0.2484),
         2.0: (0.3884, 0.1031), 3.0: (0.4111, 0.0452)}


def _raw_hemisphere(n_polar):
    """The hemisphere as a bare panel array: no waterplane description."""
    m = H.Mesh.from_panels(np.asarray(H.hemisphere(1.0, n_polar, 32).vertices))
    assert m.waterplane is None
    return m


def _hulme(K, n_polar, **kw):
    w = np.sqrt(K * G)
    ds = H.solve(_raw_hemisphere(n_polar), [w], dofs=("heave",), wave_directions=("head",), **kw)
    a = float(ds.added_mass[0, 0, 0]) / (RHO * 2 / 3 * np.pi)
    b = float(ds.radiation_damping[0, 0, 0]) / (RHO * w * 2 / 3 * np.pi)
    ra, rb = HULME[K]
    print(f"K={K}: A {100 * (a / ra - 1):+.2f}%, B {100 * (b / rb - 1):+.2f}%")
    return a / ra - 1, b / rb - 1


@pytest.mark.slow
@pytest.mark.parametrize("K", sorted(HULME))
def test_raw_hemisphere_hulme(K):
    """24 x 32 raw panels, desingularise = 2 (the polar grid from the mesh's circular
    waterline; the same grid as the parametric hemisphere's). Measured (A, B): K=0.1 +0.92%,
    +1.25%; K=0.5 +1.02%, +0.74%; K=1 +1.36%, +0.13%; K=2 +1.68%, -0.38%; K=3 +1.77%, +0.09%."""
    ea, eb = _hulme(K, 24, desingularise=2.0)
    assert abs(ea) < 0.02 and abs(eb) < 0.02
