"""Meshes: shapes, validation errors, meshio round trip (docs/design.md 3.5, issue 3 item 1)."""

import numpy as np
import pytest

import jaxses.hydro as H


def test_shapes_volume():
    # inscribed polyhedra converge to the analytic volumes
    assert abs(float(H.barge(2.0, 1.0, 0.5).volume) - 1.0) < 1e-12
    v = float(H.hemisphere(1.0, 16, 48).volume)
    assert abs(v / (2 / 3 * np.pi) - 1) < 0.01
    w = float(H.wigley(2.0, 0.2, 0.125, nx=40, nz=10).volume)
    assert abs(w / (2.0 * 0.2 * 0.125 * 4 / 9) - 1) < 0.01
    c = H.catamaran(1.0, "barge", length=2.0, beam=0.3, draft=0.2)
    assert abs(float(c.volume) - 2 * 2.0 * 0.3 * 0.2) < 1e-12


def test_normals_point_into_water():
    m = H.hemisphere(1.0, 8, 16)
    c, n = np.asarray(m.centers), np.asarray(m.normals)
    assert np.all(np.sum(c * n, axis=1) > 0)


@pytest.mark.parametrize("problem,edit", [
    ("NaN", lambda v: v.__setitem__((7, 0, 0), np.nan)),
    ("zero area", lambda v: v.__setitem__(11, v[11, 0])),
    ("above the free surface", lambda v: v.__setitem__((9, slice(None), 2), v[9, :, 2] + 1.0)),
    ("inverted normal", lambda v: v.__setitem__(50, v[50][::-1].copy())),
])
def test_validation_errors(problem, edit):
    v = np.asarray(H.barge().vertices).copy()
    edit(v)
    with pytest.raises(ValueError, match=problem):
        H.Mesh.from_panels(v)


def test_all_inverted():
    v = np.asarray(H.barge().vertices)[:, ::-1]
    with pytest.raises(ValueError, match="inverted"):
        H.Mesh.from_panels(v)


def test_meshio_roundtrip(tmp_path):
    m = H.catamaran(1.0, "wigley")
    p = tmp_path / "cat.vtk"
    m.write(str(p))
    m2 = H.Mesh.read(str(p))
    np.testing.assert_allclose(np.asarray(m2.vertices), np.asarray(m.vertices))


def test_free_surface_grid_conforms_and_encloses():
    m = H.barge(2.0, 1.0, 0.5)
    fs = H.free_surface_grid(m, 3.0)
    v = np.asarray(fs.vertices)
    assert np.all(v[:, :, 2] == 0) and np.all(v[:, :, 1] >= -1e-12)
    assert not np.any((np.abs(v[:, :, 0]).mean(1) < 1.0) & (v[:, :, 1].mean(1) < 0.5))  # no panel inside
    # total area = rectangle minus the half waterplane
    a = float(np.sum(np.asarray(fs.mesh.areas)))
    X, Y = v[:, :, 0], v[:, :, 1]
    assert abs(a - ((X.max() - X.min()) * Y.max() - 1.0)) < 1e-9
    cat = H.catamaran(1.0, "barge", length=2.0, beam=0.3, draft=0.2)
    fsc = H.free_surface_grid(cat, 3.0)
    H_ = np.asarray(fsc.cushion)
    assert abs(float(np.sum(np.asarray(fsc.mesh.areas) * H_)) - 2.0 * 0.35) < 1e-9


def test_grid_must_enclose():
    m = H.barge(2.0, 1.0, 0.5)
    small = H.free_surface_grid(H.barge(0.5, 0.2, 0.1, nx=2, ny=2, nz=1), 20.0, min_extent=0.1, n_wavelengths=0.1)
    with pytest.raises(ValueError, match="enclose"):
        H.solve(m, [3.0], free_surface=small)


def test_bad_inputs():
    m = H.barge(2.0, 1.0, 0.5)
    with pytest.raises(ValueError, match="omega"):
        H.solve(m, [0.0])
    with pytest.raises(ValueError, match="depth"):
        H.solve(m, [1.0], depth=0.4)
