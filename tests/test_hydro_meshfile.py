"""A user's hull mesh into the panel method (jaxses.hydro._meshfile; docs/design.md 3.5.1):
half hulls, inward normals, one error per bad mesh, GDF, mesh files read back through
`jaxses hydro FILE` (OBJ/VTK keep the quads: the parametric results; STL triangulated)."""

import logging

import meshio
import numpy as np
import pytest

import jaxses.hydro as H
from jaxses.hydro.cli import main

from test_hydro_waterline import box, tri

RHO, G = 1025.0, 9.81


def test_half_hull_open_along_centreplane_is_mirrored(caplog):
    """The y >= 0 half of a box reaching above water, open along y = 0: cut, mirrored, and
    the same panels as the whole box cut at z = 0."""
    v = box(F=0.3)
    half = v[v[:, :, 1].mean(axis=1) > 0]
    with caplog.at_level(logging.INFO, logger="jaxses.hydro"):
        m = H.hull_mesh(half)
    assert "mirrored about y = 0" in caplog.text
    assert abs(float(m.volume) - 1.0) < 1e-12
    assert m.n_panels == H.hull_mesh(v).n_panels


def test_half_flag_mirrors_a_demihull():
    """half=True: one closed demi-hull in y > 0 becomes the catamaran."""
    cat = np.asarray(H.catamaran(1.2, "wigley").vertices)
    port = cat[cat[:, :, 1].mean(axis=1) > 0]
    m = H.hull_mesh(port, half=True)
    assert H.waterline_loops(np.asarray(m.vertices)).n_hulls == 2
    assert abs(float(m.volume) - float(H.catamaran(1.2, "wigley").volume)) < 1e-12


def test_inward_normals_flipped_with_note(caplog):
    v = box()[:, ::-1]
    with caplog.at_level(logging.INFO, logger="jaxses.hydro"):
        m = H.hull_mesh(v)
    assert "point into the body" in caplog.text and "flipped" in caplog.text
    assert abs(float(m.volume) - 1.0) < 1e-12


# ---------------------------------------------------------------- one error per bad mesh

def test_error_degenerate_panel():
    v = box()
    v[5] = v[5, 0]
    with pytest.raises(ValueError, match=r"panel 5 \(centroid \(.*\) m\): zero area"):
        H.hull_mesh(v)


def test_error_nan():
    v = box()
    v[2, 1, 0] = np.nan
    with pytest.raises(ValueError, match="panel 2: NaN"):
        H.hull_mesh(v)


def test_error_open_mesh_says_where():
    v = np.delete(box(), 3, axis=0)
    with pytest.raises(ValueError, match=r"open below the waterline.*from \(.*\) to \(.*\) m \(panel"):
        H.hull_mesh(v)


def test_error_inconsistent_normals():
    v = box()
    v[7] = v[7, ::-1]
    with pytest.raises(ValueError, match="panel 7: inverted normal"):
        H.hull_mesh(v)


def test_error_nothing_under_water():
    v = box(F=0.3)
    v[:, :, 2] += 10.0
    with pytest.raises(ValueError, match="no part of the mesh lies below"):
        H.hull_mesh(v)


def test_error_half_reaching_negative_y():
    with pytest.raises(ValueError, match="half=True.*reaches y ="):
        H.hull_mesh(box(), half=True)


def test_error_bad_shape_and_file(tmp_path):
    with pytest.raises(ValueError, match=r"shape \(n, 4, 3\)"):
        H.hull_mesh(np.zeros((3, 3, 3)))
    with pytest.raises(ValueError, match="not found"):
        H.read_hull(str(tmp_path / "none.stl"))
    p = tmp_path / "bad.gdf"
    p.write_text("title\n1 9.81\n0 0\n2\n0 0 0 1 0 0\n")
    with pytest.raises(ValueError, match="NPAN = 2 panels need 24"):
        H.read_hull(str(p))


# ---------------------------------------------------------------- GDF

def _write_gdf(path, v, isx=0, isy=0):
    with open(path, "w") as f:
        f.write("jaxses test mesh\n1.0 9.81\n")
        f.write(f"{isx} {isy}\n{len(v)}\n")
        for p in v:
            for q in p:
                f.write(f"{q[0]:.15g} {q[1]:.15g} {q[2]:.15g}\n")


def test_gdf_half_with_isy(tmp_path):
    """A GDF holding the y >= 0 half (ISY = 1): mirrored; its volume is Capytaine's reading
    of the same file."""
    cpt = pytest.importorskip("capytaine")
    v = box()
    half = v[v[:, :, 1].mean(axis=1) > 0]
    p = tmp_path / "half.gdf"
    _write_gdf(p, half, isy=1)
    m = H.read_hull(str(p))
    assert abs(float(m.volume) - 1.0) < 1e-12
    cm = cpt.load_mesh(str(p), file_format="gdf")
    n_cpt = cm.merged().nb_faces if hasattr(cm, "merged") else cm.nb_faces
    assert m.n_panels == n_cpt == len(v)


# ---------------------------------------------------------------- files read back

def _cat():
    return H.catamaran(1.0, "wigley", length=2.0, beam=0.2, draft=0.125, nx=16, nz=4)


def _write(m, path):
    if path.suffix == ".stl":
        v = tri(np.asarray(m.vertices))[:, :3]
        meshio.Mesh(v.reshape(-1, 3), [("triangle", np.arange(3 * len(v)).reshape(-1, 3))]).write(str(path))
    else:
        m.write(str(path))


@pytest.mark.parametrize("ext,tol", [(".obj", 1e-12), (".vtk", 1e-12), (".stl", 1e-6)])
def test_file_round_trip_same_grid(tmp_path, ext, tol):
    """The Wigley catamaran written and read back: the free-surface grid built from the read
    mesh's waterline is the parametric one (OBJ and VTK to 1e-12 m, STL to its float32 1e-6 m)."""
    m = _cat()
    p = tmp_path / f"cat{ext}"
    _write(m, p)
    r = H.read_hull(str(p))
    assert r.waterplane is None
    a = H.free_surface_grid(r, 4.0, panels_per_wavelength=6, n_wavelengths=1.5, cushion="between")
    b = H.free_surface_grid(m, 4.0, panels_per_wavelength=6, n_wavelengths=1.5, waterline="parametric")
    assert a.vertices.shape == b.vertices.shape
    assert float(np.max(np.abs(np.asarray(a.vertices) - np.asarray(b.vertices)))) < tol
    np.testing.assert_array_equal(np.asarray(a.cushion), np.asarray(b.cushion))
    np.testing.assert_array_equal(a.row_next, b.row_next)


def _rel(ds, ref):
    out = {}
    for var in ("added_mass", "radiation_damping"):
        x, y = ds[var].values, ref[var].values
        for i, d in ((0, "33"), (1, "55")):
            out[("A" if var == "added_mass" else "B") + d] = float(x[0, i, i] / y[0, i, i] - 1)
    for i, d in ((0, "3"), (1, "5")):
        out["|X|" + d] = float(abs(ds.excitation_force.values[0, 0, i]) / abs(ref.excitation_force.values[0, 0, i]) - 1)
    out["Fc3"] = float(abs(ds.cushion_force.values[0, 0]) / abs(ref.cushion_force.values[0, 0]) - 1)
    return out


@pytest.mark.slow
@pytest.mark.parametrize("ext,tol,speed", [(".obj", 0.005, 0.0), (".vtk", 0.005, 0.0), (".stl", 0.02, 0.0),
                                           (".obj", 0.005, 0.3), (".stl", 0.02, 0.3)])
def test_file_round_trip_results(tmp_path, ext, tol, speed):
    """Wigley catamaran at omega = 4 rad/s, head seas, cushion between the hulls, U = 0 and
    0.3 m/s (the isotropic grid, as in tests/hydro/test_cushion_forward.py): read back from a
    file (grid built from the read mesh) vs the parametric hull. OBJ/VTK within 0.5%, STL
    (each quad split in two triangles) within 2%. Measured at U = 0: OBJ and VTK 0.000% in
    every entry; STL A33 -0.44%, A55 -0.66%, B33 -0.62%, B55 -1.47%, |X3| +0.34%, |X5| -0.24%,
    cushion force +0.15%; at U = 0.3 m/s: OBJ 0.000%; STL A33 -0.53%, A55 -0.44%, B33 -0.63%,
    B55 -1.05%, |X3| +0.26%, |X5| -0.31%, cushion force +0.12%."""
    m = _cat()
    p = tmp_path / f"cat{ext}"
    _write(m, p)
    r = H.read_hull(str(p))
    kw = dict(panels_per_wavelength=6, n_wavelengths=1.5, beach_wavelengths=1.0)
    fa = H.free_surface_grid(r, 4.0, cushion="between", **kw)
    fb = H.free_surface_grid(m, 4.0, waterline="parametric", **kw)
    da = H.solve(r, [4.0], speed=speed, free_surface=fa, wave_directions=("head",))
    db = H.solve(m, [4.0], speed=speed, free_surface=fb, wave_directions=("head",))
    e = _rel(da, db)
    print(ext, speed, {k: f"{100 * v:+.3f}%" for k, v in e.items()})
    assert max(abs(v) for v in e.values()) < tol


def _half_barge_obj(tmp_path):
    v = np.asarray(H.barge(2.0, 1.0, 0.5, nx=4, ny=2, nz=2).vertices)
    p = tmp_path / "half_barge.obj"
    H.Mesh(v[v[:, :, 1].mean(axis=1) > 0]).write(str(p))
    return v, p


def test_cli_reads_mesh_file_and_reports(tmp_path, capsys):
    """`jaxses hydro FILE` reads the file (the note on mirroring printed) before checking the
    rest of its input; bad --cushion and a bad mesh are reported as errors (exit status 2)."""
    v, p = _half_barge_obj(tmp_path)
    assert main([str(p), "--omega-min", "-1", "--out", str(tmp_path / "o")]) == 2
    text = capsys.readouterr().out
    assert "note: the mesh lies in y >= 0" in text and "error: omega" in text
    assert main([str(p), "--cushion", "1,0,2", "--out", str(tmp_path)]) == 2
    assert "--cushion must be" in capsys.readouterr().out
    q = tmp_path / "open.obj"
    H.Mesh(np.delete(v, 2, axis=0)).write(str(q))
    assert main([str(q), "--out", str(tmp_path)]) == 2
    assert "open below the waterline" in capsys.readouterr().out


@pytest.mark.slow
def test_cli_reads_mesh_file(tmp_path, capsys):
    """`jaxses hydro FILE`: a half barge (open along y = 0) as OBJ, mirrored with a note, solved."""
    v, p = _half_barge_obj(tmp_path)
    out = tmp_path / "o"
    rc = main([str(p), "--omega-min", "5", "--omega-max", "5", "--n-omega", "1", "--panels-per-wavelength", "3",
               "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "note: the mesh lies in y >= 0" in text
    ds = H.load(str(out / "hydro.nc"))
    assert float(ds.added_mass.sel(radiating_dof="heave", influenced_dof="heave")[0]) > 0
    whole = {tuple(np.round(c, 9)) for c in np.asarray(H.Mesh(v).centers)}
    read = {tuple(np.round(c, 9)) for c in np.asarray(H.read_hull(str(p)).centers)}
    assert read == whole
