"""The free-surface grid around any waterline (jaxses.hydro.free_surface_grid with the
waterline from the mesh, jaxses.hydro.waterplane_from_waterline; docs/design.md 3.5.1):
the parametric shapes get the grid of their own description; several hulls side by side
with their own lengths; the cushion strip; a raw box barge in finite depth vs Capytaine."""

import logging

import numpy as np
import pytest

import jaxses.hydro as H

from test_hydro_waterline import box

RHO, G = 1025.0, 9.81
KW = dict(panels_per_wavelength=5, n_wavelengths=1.0, beach_wavelengths=0.5, min_extent=1.0)

SHAPES = {"hemisphere": lambda: H.hemisphere(1.0, 8, 24),
          "barge": lambda: H.barge(2.0, 1.0, 0.5, nx=8, ny=4, nz=3),
          "wigley": lambda: H.wigley(2.0, 0.2, 0.125, nx=16, nz=4),
          "catamaran_barge": lambda: H.catamaran(1.2, "barge", length=2.0, beam=0.3, draft=0.25, nx=8, ny=2, nz=3),
          "catamaran_wigley": lambda: H.catamaran(1.0, "wigley")}


@pytest.mark.parametrize("speed", [0.0, 2.0])
@pytest.mark.parametrize("name", sorted(SHAPES))
def test_parametric_shapes_same_grid(name, speed):
    """The grid from the mesh's waterline is the grid from the shape's own description
    (corners to 1e-13 m, beach, cushion and row neighbours exactly): the parametric shapes
    go through the general path with unchanged results."""
    if name == "hemisphere" and speed > 0:
        pytest.skip("the polar grid is for speed 0; the parametric description has no strips")
    m = SHAPES[name]()
    a = H.free_surface_grid(m, 4.0, speed=speed, **KW)
    b = H.free_surface_grid(m, 4.0, speed=speed, waterline="parametric", **KW)
    assert a.vertices.shape == b.vertices.shape
    assert float(np.max(np.abs(np.asarray(a.vertices) - np.asarray(b.vertices)))) < 1e-13
    for f in ("beach", "cushion"):
        np.testing.assert_array_equal(np.asarray(getattr(a, f)), np.asarray(getattr(b, f)))
    np.testing.assert_array_equal(a.row_next, b.row_next)


@pytest.mark.slow
def test_raw_catamaran_cushion_between_solves_as_parametric():
    """A catamaran given as bare panels, cushion='between': the parametric results (the
    same grid, hence the same numbers to rounding)."""
    cat = H.catamaran(1.2, "barge", length=2.0, beam=0.3, draft=0.25, nx=4, ny=2, nz=2)
    raw = H.Mesh.from_panels(np.asarray(cat.vertices))
    kw = dict(panels_per_wavelength=4, n_wavelengths=1.0, beach_wavelengths=0.5)
    a = H.solve(raw, [4.0], wave_directions=("head",), cushion="between", **kw)
    b = H.solve(cat, [4.0], wave_directions=("head",), **kw)
    for var in ("added_mass", "radiation_damping", "excitation_force", "cushion_force", "cushion_volume"):
        np.testing.assert_allclose(a[var].values, b[var].values, rtol=1e-10, atol=0)


def _trimaran():
    """A centred box hull 2 m long and two outrigger boxes 1 m long, aft, at y = +-1 m."""
    return np.concatenate([box(L=2.0, B=0.4, T=0.3, nx=8, ny=2, nz=2),
                           box(L=1.0, B=0.2, T=0.2, xc=-0.4, yc=1.0, nx=3, ny=2, nz=1),
                           box(L=1.0, B=0.2, T=0.2, xc=-0.4, yc=-1.0, nx=3, ny=2, nz=1)])


@pytest.mark.parametrize("speed", [0.0, 2.0])
def test_hulls_of_different_lengths(speed):
    """Trimaran with short outriggers: the grid covers the rectangle minus the hulls' half
    waterplanes exactly, no panel lies inside a hull, its inner edges run along every
    waterline, and the row neighbours run in +x."""
    m = H.Mesh.from_panels(_trimaran())
    fs = H.free_surface_grid(m, 4.0, speed=speed, **KW)
    v = np.asarray(fs.vertices)
    assert np.all(v[:, :, 2] == 0) and np.all(v[:, :, 1] >= 0)
    c = np.asarray(fs.mesh.centers)
    in_main = (np.abs(c[:, 0]) < 1.0) & (c[:, 1] < 0.2)
    in_out = (np.abs(c[:, 0] + 0.4) < 0.5) & (np.abs(c[:, 1] - 1.0) < 0.1)
    assert not np.any(in_main | in_out)
    X, Y = v[:, :, 0], v[:, :, 1]
    total = float(np.sum(np.asarray(fs.mesh.areas)))
    assert abs(total - ((X.max() - X.min()) * Y.max() - (2.0 * 0.2 + 1.0 * 0.2))) < 1e-9
    nx = fs.row_next[:, 0]
    ok = nx >= 0
    assert np.all(c[nx[ok], 0] > c[ok, 0])


@pytest.mark.parametrize("speed", [0.0, 2.0])
def test_hull_subdivision_splits_the_station_intervals(speed):
    """free_surface_grid(hull_subdivision=3) on the catamaran of Wigley hulls: along the hulls the x
    nodes are the stations and two more equally spaced in each interval (3x the panels there), the
    panels still cover the rectangle minus the half waterplanes (the waterline between stations is the
    hull's own polygon, so the areas agree to 1e-9 of the total), and the cushion strip's area is unchanged."""
    m = H.catamaran(1.0, "wigley", length=2.0, beam=0.2, draft=0.125, nx=8, nz=2)
    a = H.free_surface_grid(m, 4.0, speed=speed, cushion=(-0.8, 0.9, 0.3), **KW)
    b = H.free_surface_grid(m, 4.0, speed=speed, cushion=(-0.8, 0.9, 0.3), hull_subdivision=3, **KW)
    xa = np.unique(np.round(np.asarray(a.vertices)[:, :, 0], 12))
    xb = np.unique(np.round(np.asarray(b.vertices)[:, :, 0], 12))
    along = lambda x: x[(x >= -1.0 - 1e-12) & (x <= 1.0 + 1e-12)]  # noqa: E731
    st = along(xa)                                  # the hull's 9 stations (cosine-spaced)
    assert len(st) == 9
    thirds = np.concatenate([st[:-1, None] + np.arange(3)[None, :] / 3 * np.diff(st)[:, None], st[-1:, None]],
                            axis=None)
    np.testing.assert_allclose(along(xb), thirds, atol=1e-12)
    area = lambda fs: float(np.sum(np.asarray(fs.mesh.areas)))  # noqa: E731
    ext = lambda fs: np.ptp(np.asarray(fs.vertices)[:, :, 0]) * np.max(np.asarray(fs.vertices)[:, :, 1])  # noqa: E731
    assert abs((ext(a) - area(a)) - (ext(b) - area(b))) < 1e-9 * area(a)
    cush = lambda fs: float(np.sum(np.asarray(fs.mesh.areas) * np.asarray(fs.cushion)))  # noqa: E731
    assert cush(b) > 0 and abs(cush(b) - 1.7 * 0.3) < 0.2 * 1.7 * 0.3
    with pytest.raises(ValueError, match="hull_subdivision must be an integer >= 1, got 0"):
        H.free_surface_grid(m, 4.0, hull_subdivision=0, **KW)
    with pytest.raises(ValueError, match="hull_subdivision must be an integer >= 1, got 1.5"):
        H.free_surface_grid(m, 4.0, hull_subdivision=1.5, **KW)


def test_solve_passes_hull_subdivision_to_its_grid():
    """hydro.solve(..., hull_subdivision=2) solves on free_surface_grid(..., hull_subdivision=2) (the same
    numbers as with that grid given), and the split grid gives other numbers than the stations' own."""
    m = H.catamaran(1.0, "barge", length=2.0, beam=0.3, draft=0.2, nx=4, ny=2, nz=2)
    kw = dict(panels_per_wavelength=4, n_wavelengths=1.0, beach_wavelengths=0.5)
    a = H.solve(m, [4.0], wave_directions=("head",), hull_subdivision=2, **kw)
    fs = H.free_surface_grid(m, 4.0, hull_subdivision=2, **kw)
    b = H.solve(m, [4.0], wave_directions=("head",), free_surface=fs, **kw)
    c = H.solve(m, [4.0], wave_directions=("head",), **kw)
    for var in ("added_mass", "radiation_damping", "excitation_force"):
        np.testing.assert_allclose(a[var].values, b[var].values, rtol=1e-12, atol=0)
    assert abs(float(a.added_mass.values[0, 0, 0]) / float(c.added_mass.values[0, 0, 0]) - 1) > 1e-6


def test_cushion_between_needs_two_hulls():
    with pytest.raises(ValueError, match="cushion='between' needs two hulls"):
        H.free_surface_grid(H.Mesh.from_panels(box()), 4.0, cushion="between", **KW)
    with pytest.raises(ValueError, match="cushion must be None"):
        H.free_surface_grid(H.Mesh.from_panels(box()), 4.0, cushion="inside", **KW)
    with pytest.raises(ValueError, match="waterline='parametric'"):
        H.free_surface_grid(H.Mesh.from_panels(box()), 4.0, waterline="parametric")


# ---------------------------------------------------------------- raw box barge vs Capytaine

def _capytaine(mesh, w, depth):
    cpt = pytest.importorskip("capytaine")
    logging.getLogger("capytaine").setLevel(logging.ERROR)
    v = np.asarray(mesh.vertices).reshape(-1, 3)
    body = cpt.FloatingBody(mesh=cpt.Mesh(vertices=v, faces=np.arange(len(v)).reshape(-1, 4)),
                            dofs=cpt.rigid_body_dofs(rotation_center=(0, 0, 0)))
    s = cpt.BEMSolver()
    out = {}
    for dof in ("Heave", "Pitch"):
        r = s.solve(cpt.RadiationProblem(body=body, radiating_dof=dof, omega=w, water_depth=depth, rho=RHO, g=G))
        out[dof] = (r.added_masses[dof], r.radiation_dampings[dof])
    from capytaine.bem.airy_waves import froude_krylov_force

    pb = cpt.DiffractionProblem(body=body, wave_direction=np.pi, omega=w, water_depth=depth, rho=RHO, g=G)
    d = s.solve(pb)
    fk = froude_krylov_force(pb)
    return out, {k: abs(d.forces[k] + fk[k]) for k in ("Heave", "Pitch")}


@pytest.mark.slow
def test_raw_barge_finite_depth_vs_capytaine():
    """A 2 x 1 x 0.5 m box barge given as bare panels reaching 0.25 m above water (cut at
    z = 0 by hull_mesh, no waterplane description), depth 2 m, omega 3 rad/s: A, B, |X| in
    heave and pitch within 3% of Capytaine on the same cut mesh. Measured: A33 +1.21%,
    B33 +0.09%, |X3| -1.20%, A55 -0.03%, B55 -1.68%, |X5| +0.35%."""
    raw = box(L=2.0, B=1.0, T=0.5, F=0.25, nx=8, ny=4, nz=4)
    m = H.hull_mesh(raw)
    assert m.waterplane is None and float(np.max(np.asarray(m.vertices)[:, :, 2])) == 0.0
    w, h = 3.0, 2.0
    ds = H.solve(m, [w], depth=h, panels_per_wavelength=8, n_wavelengths=2, beach_wavelengths=1.0)
    errs = _relative_errors_vs_capytaine(ds, m, w, h)
    assert max(abs(v) for v in errs.values()) < 0.03


def _relative_errors_vs_capytaine(ds, m, w, h):
    """Relative errors of A, B and |X| (head seas) in heave and pitch of the jaxses Dataset `ds` against
    Capytaine on the same mesh m at omega w [rad/s], depth h [m] (printed in per cent)."""
    rad, X = _capytaine(m, w, h)
    errs = {}
    for dof, d in (("Heave", "heave"), ("Pitch", "pitch")):
        errs["A_" + d] = float(ds.added_mass.sel(radiating_dof=d, influenced_dof=d)[0]) / rad[dof][0] - 1
        errs["B_" + d] = float(ds.radiation_damping.sel(radiating_dof=d, influenced_dof=d)[0]) / rad[dof][1] - 1
        errs["|X|_" + d] = abs(complex(ds.excitation_force.sel(wave_direction=np.pi, influenced_dof=d)[0])) / X[dof] - 1
    print({k: f"{100 * v:+.2f}%" for k, v in errs.items()})
    return errs


@pytest.mark.slow
def test_raw_box_catamaran_finite_depth_vs_capytaine():
    """Two 2 x 0.3 x 0.25 m boxes 1.2 m apart given as bare panels reaching 0.1 m above water
    (cut by hull_mesh), cushion between them, depth 2 m, omega 3 rad/s, 10 free-surface
    panels per wavelength: A, B, |X| in heave and pitch within 3% of Capytaine on the same cut
    mesh. Measured: A33 +1.21%, B33 +0.41%, |X3| -0.39%, A55 -0.03%, B55 -2.74%, |X5| -0.02%
    (with 8 panels per wavelength B55 is -3.18%, the free-surface discretisation's error)."""
    raw = np.concatenate([box(L=2.0, B=0.3, T=0.25, F=0.1, yc=s, nx=8, ny=2, nz=4) for s in (0.6, -0.6)])
    m = H.hull_mesh(raw)
    w, h = 3.0, 2.0
    ds = H.solve(m, [w], depth=h, panels_per_wavelength=10, n_wavelengths=2, beach_wavelengths=1.0,
                 cushion="between")
    assert "cushion_force" in ds
    errs = _relative_errors_vs_capytaine(ds, m, w, h)
    assert max(abs(v) for v in errs.values()) < 0.03
