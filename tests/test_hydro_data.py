"""Tests of jaxses.hydro_data (the hull-coefficient interface, docs/design.md 2 and 3.5)."""

import math
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

import jaxses  # noqa: F401
from jaxses import hydro_data as hd

cpt = pytest.importorskip("capytaine")

SHIPPED = Path(jaxses.__file__).parent / "vessels" / "hydroses_hulls.nc"
RHO, G = 1025.0, 9.81
BOX = dict(length=4.0, beam=2.0, draft=0.5)


def _box_body(rotation_center=(0.0, 0.0, 0.0), surge=False):
    """A tiny floating box (4 m x 2 m x 0.5 m draft, 32 panels) centred on the origin."""
    mesh = cpt.mesh_parallelepiped(size=(BOX["length"], BOX["beam"], 2 * BOX["draft"]), center=(0.0, 0.0, 0.0),
                                   resolution=(4, 2, 2)).immersed_part()
    only = ["Surge", "Heave", "Pitch"] if surge else ["Heave", "Pitch"]
    return cpt.FloatingBody(mesh=mesh, dofs=cpt.rigid_body_dofs(only=only, rotation_center=rotation_center))


def _solve(body, omegas=(0.3, 1.0, 2.0)):
    pbs = []
    for w in omegas:
        pbs += [cpt.RadiationProblem(body=body, radiating_dof=d, omega=w, rho=RHO, g=G) for d in body.dofs]
        pbs += [cpt.DiffractionProblem(body=body, wave_direction=b, omega=w, rho=RHO, g=G) for b in (0.0, math.pi)]
    res = cpt.BEMSolver().solve_all(pbs, progress_bar=False)
    return cpt.assemble_dataset(res, hydrostatics=False)


@pytest.fixture(scope="module")
def capy():
    return _solve(_box_body())


def test_from_capytaine_conjugates_and_renames(capy):
    ds = hd.from_capytaine(capy)
    assert list(ds["radiating_dof"].values) == ["heave", "pitch"]
    assert list(ds["influenced_dof"].values) == ["heave", "pitch"]
    np.testing.assert_allclose(ds.attrs["rho"], RHO)
    assert ds.attrs["forward_speed"] == 0.0 and math.isinf(ds.attrs["water_depth"])
    for var in ("excitation_force", "Froude_Krylov_force", "diffraction_force"):
        ours = ds[var].sel(influenced_dof="pitch", wave_direction=math.pi).values
        theirs = capy[var].sel(influenced_dof="Pitch", wave_direction=math.pi).values
        np.testing.assert_allclose(ours, np.conj(theirs), rtol=1e-12)
        assert np.any(np.abs(np.imag(ours)) > 0)
    np.testing.assert_allclose(ds["added_mass"].sel(influenced_dof="heave", radiating_dof="pitch").values,
                               capy["added_mass"].sel(influenced_dof="Heave", radiating_dof="Pitch").values)
    np.testing.assert_allclose(ds["radiation_damping"].values[:, 1, 1],
                               capy["radiation_damping"].sel(influenced_dof="Pitch", radiating_dof="Pitch").values)


def test_phase_convention_froude_krylov(capy):
    """Our convention, computed independently on the same panels: head seas zeta = Re{A e^{ikx} e^{iwt}},
    following zeta = Re{A e^{-ikx} e^{iwt}}, p = rho g zeta e^{kz}; F = -sum p n dS, and the pitch moment
    (bow-down positive, about +y) M5 = -sum p (z n_x - x n_z) dS. Must equal the converted Capytaine FK."""
    ds = hd.from_capytaine(capy)
    mesh = _box_body().mesh
    c, n, a = mesh.faces_centers, mesh.faces_normals, mesh.faces_areas
    for w in ds["omega"].values:
        k = w**2 / G
        for beta, sgn in ((math.pi, +1), (0.0, -1)):
            p = RHO * G * np.exp(sgn * 1j * k * c[:, 0]) * np.exp(k * c[:, 2])
            f3 = -np.sum(p * n[:, 2] * a)
            m5 = -np.sum(p * (c[:, 2] * n[:, 0] - c[:, 0] * n[:, 2]) * a)
            got = ds["Froude_Krylov_force"].sel(omega=w, wave_direction=beta).values
            np.testing.assert_allclose(got, [f3, m5], rtol=1e-6)
    # long waves: heave force ~ +rho g Awp (in phase with the crest at the origin), head-sea pitch moment
    # lags by 90 degrees with Im < 0 (the crest reaches the bow first... travelling towards -x)
    fk = ds["Froude_Krylov_force"].sel(omega=0.3)
    f3 = complex(fk.sel(wave_direction=math.pi, influenced_dof="heave"))
    assert f3.real == pytest.approx(RHO * G * BOX["length"] * BOX["beam"], rel=0.01)
    assert complex(fk.sel(wave_direction=math.pi, influenced_dof="pitch")).imag < 0
    assert complex(fk.sel(wave_direction=0.0, influenced_dof="pitch")).imag > 0


def test_from_capytaine_netcdf_file(capy, tmp_path):
    path = tmp_path / "capy.nc"
    cpt.export_dataset(str(path), capy)
    xr.testing.assert_allclose(hd.from_capytaine(path), hd.from_capytaine(capy))


def test_rotation_centre_transfer():
    """Pitch about (xc, 0, 0) transferred to the origin equals pitch about the origin."""
    ref = hd.from_capytaine(_solve(_box_body(), omegas=(0.8,)))
    moved = hd.from_capytaine(_solve(_box_body(rotation_center=(1.3, 0.0, 0.0)), omegas=(0.8,)))
    for var in ("added_mass", "radiation_damping", "excitation_force"):
        np.testing.assert_allclose(moved[var].values, ref[var].values, rtol=1e-6,
                                   atol=1e-9 * np.max(np.abs(ref[var].values)))
    raw = _solve(_box_body(rotation_center=(0.0, 0.0, -0.2)), omegas=(0.8,))
    with pytest.raises(ValueError, match="Surge"):
        hd.from_capytaine(raw)
    withsurge = hd.from_capytaine(_solve(_box_body(rotation_center=(0.5, 0.0, -0.2), surge=True), omegas=(0.8,)))
    refsurge = hd.from_capytaine(_solve(_box_body(surge=True), omegas=(0.8,)))
    for var in ("added_mass", "radiation_damping", "excitation_force"):
        np.testing.assert_allclose(withsurge[var].values, refsurge[var].values, rtol=1e-6,
                                   atol=1e-9 * np.max(np.abs(refsurge[var].values)))


def _synthetic(**kw):
    w = np.linspace(0.2, 2.0, 6)
    A = np.tile(np.array([[1e5, 1e3], [1e3, 1e7]]), (6, 1, 1))
    B = np.tile(np.array([[1e4, 1e2], [1e2, 1e6]]), (6, 1, 1)) * w[:, None, None]
    X = (1 + 1j) * np.ones((6, 2, 2))
    return hd.make_hydro_dataset(w, A, B, X, wave_direction=["head", "following"], **kw)


def test_save_load_round_trip(tmp_path, capy):
    for ds in (_synthetic(), hd.from_capytaine(capy)):
        path = tmp_path / "h.nc"
        hd.save_hydro_dataset(ds, path)
        back = hd.load_hydro_dataset(path)
        xr.testing.assert_identical(back, ds)
        assert back["excitation_force"].dtype == complex
        assert math.isinf(back.attrs["water_depth"])
        assert [p.name for p in tmp_path.iterdir()] == ["h.nc"]


def test_save_is_atomic(tmp_path, monkeypatch):
    path = tmp_path / "h.nc"
    hd.save_hydro_dataset(_synthetic(), path)
    before = path.read_bytes()

    def boom(self, *a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", boom)
    with pytest.raises(OSError):
        hd.save_hydro_dataset(_synthetic(rho=1000.0), path)
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["h.nc"]


def test_wave_direction_names_accepted():
    ds = _synthetic()
    np.testing.assert_allclose(ds["wave_direction"].values, [math.pi, 0.0])
    ds2 = ds.assign_coords(wave_direction=["head", "following"])
    xr.testing.assert_identical(hd.validate_hydro_dataset(ds2), ds)
    assert hd.select_heading(ds["excitation_force"], "following")["wave_direction"] == 0.0
    assert hd.select_heading(ds["excitation_force"], -math.pi)["wave_direction"] == math.pi
    with pytest.raises(ValueError, match="wave_direction"):
        hd.select_heading(ds["excitation_force"], 1.0)
    with pytest.raises(ValueError, match="beam"):
        hd.wave_direction_to_radians("beam")


@pytest.mark.parametrize(
    "mutate, match",
    [
        (lambda d: d.drop_vars("radiation_damping"), "radiation_damping"),
        (lambda d: d.assign(added_mass=d["added_mass"].where(d["omega"] < 1.5)), "added_mass"),
        (lambda d: d.assign(excitation_force=d["excitation_force"] * np.inf), "excitation_force"),
        (lambda d: d.assign_coords(omega=d["omega"].values[::-1]), "increasing"),
        (lambda d: d.assign_coords(omega=d["omega"].values - 0.5), "omega"),
        (lambda d: d.assign(radiation_damping=d["radiation_damping"].isel(radiating_dof=0)), "radiation_damping"),
        (lambda d: d.assign_coords(radiating_dof=["Heave", "Pitch"]), "radiating_dof"),
        (lambda d: d.assign_attrs(g=-1.0), "'g'"),
        (lambda d: d.drop_attrs() if hasattr(d, "drop_attrs") else d.assign_attrs(rho=None), "attribute"),
        (lambda d: d.assign_attrs(water_depth=0.0), "water_depth"),
        (lambda d: d.assign(added_mass=d["added_mass"] + 0j), "added_mass"),
    ],
)
def test_validate_rejects_bad_datasets(mutate, match):
    with pytest.raises(ValueError, match=match):
        hd.validate_hydro_dataset(mutate(_synthetic()))


def test_validate_warns_on_asymmetry_at_zero_speed():
    ds = _synthetic()
    bad = ds.copy(deep=True)
    bad["added_mass"][:, 0, 1] = 5e6
    with pytest.warns(UserWarning, match="added_mass"):
        hd.validate_hydro_dataset(bad)
    # at forward speed the asymmetry is physical: no warning
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        hd.validate_hydro_dataset(bad.assign_attrs(forward_speed=5.0))


def test_shipped_hydroses_dataset():
    assert SHIPPED.stat().st_size < 2 * 1024**2
    ds = hd.load_hydro_dataset(SHIPPED)
    assert ds.attrs["forward_speed"] == 0.0 and math.isinf(ds.attrs["water_depth"])
    assert "Capytaine 3" in ds.attrs["source"] and "date" in ds.attrs and "mesh" in ds.attrs
    w = ds["omega"].values
    assert w[0] == pytest.approx(0.1) and w[-1] >= 2.5 and w.size >= 40
    np.testing.assert_allclose(np.sort(ds["wave_direction"].values), [0.0, math.pi])
    # fore-aft symmetric hulls: heave-pitch coupling negligible; positive diagonal damping
    A = ds["added_mass"].values
    assert np.max(np.abs(A[:, 0, 1])) < 1e-3 * np.max(np.abs(A[:, 0, 0])) * 153.0
    assert np.all(ds["radiation_damping"].values[:, [0, 1], [0, 1]] > 0)
    # long-wave heave excitation ~ rho g Awp (two Wigley waterplanes, Awp = 2 * (2/3) L b)
    X3 = complex(ds["excitation_force"].sel(omega=w[0], wave_direction=math.pi, influenced_dof="heave"))
    assert X3.real == pytest.approx(ds.attrs["rho"] * ds.attrs["g"] * 2 * (2 / 3) * 153.0 * 4.5, rel=0.05)
