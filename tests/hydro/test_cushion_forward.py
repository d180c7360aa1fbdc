"""Cushion-pressure mode and forward speed (docs/design.md 3.5; issue 3 verification)."""

import numpy as np
import pytest

import jaxses.hydro as H

RHO, G = 1025.0, 9.81


def _cat():
    return H.catamaran(1.2, "barge", length=2.0, beam=0.3, draft=0.25, nx=8, ny=2, nz=2)


def test_cushion_static_depression():
    """omega -> 0: the free surface under the cushion sinks by p_c/(rho g) (docs/design.md 3.2)."""
    cat = _cat()
    fs = H.free_surface_grid(cat, 3.0, panels_per_wavelength=6, n_wavelengths=1.5, beach_wavelengths=1.0)
    ds = H.solve(cat, [0.05], free_surface=fs, wave_directions=("head",))
    z = ds.cushion_elevation.sel(cushion_mode="cushion")[0].values
    area = ds.cushion_area.values
    mean = np.sum(z * area) / np.sum(area)
    print("mean zeta * rho g / p_c =", (mean * RHO * G).real)
    assert abs(mean * RHO * G + 1.0) < 0.01
    vol = complex(ds.cushion_volume.sel(cushion_mode="cushion")[0])
    assert abs(vol * RHO * G / (2 * np.sum(area)) + 1.0) < 0.01


def test_netcdf_roundtrip(tmp_path):
    cat = _cat()
    fs = H.free_surface_grid(cat, 3.0, panels_per_wavelength=5, n_wavelengths=1.2, beach_wavelengths=1.0)
    ds = H.solve(cat, [3.0], free_surface=fs)
    p = tmp_path / "h.nc"
    H.save(ds, str(p))
    ds2 = H.load(str(p))
    np.testing.assert_allclose(ds2.excitation_force.values, ds.excitation_force.values)
    np.testing.assert_allclose(ds2.cushion_elevation.values, ds.cushion_elevation.values)
    for v in ds2.data_vars:
        assert "units" in ds2[v].attrs
    assert ds2.attrs["forward_speed"] == 0.0 and np.isinf(ds2.attrs["water_depth"])


def _barge_speed(U, w=3.0):
    m = H.barge(2.0, 1.0, 0.5, nx=8, ny=4, nz=3)
    fs = H.free_surface_grid(m, w, panels_per_wavelength=6, n_wavelengths=1.5, beach_wavelengths=1.0)
    return H.solve(m, [w], speed=U, free_surface=fs, wave_directions=("head",))


def test_forward_speed_zero_limit():
    d0 = _barge_speed(0.0)
    d1 = _barge_speed(1e-3)
    a0, a1 = d0.added_mass.values, d1.added_mass.values
    # U -> 0 joins the zero-speed solution
    assert np.max(np.abs(a1 - a0)) / np.max(np.abs(a0)) < 1e-3


def test_timman_newman_symmetry():
    """Measured (barge 2 x 1 x 0.5 m on 8x4x3 panels, omega 3 rad/s, U 0.5 m/s, Tuck-form
    forces): A35, A53 = 44.7, -47.5 kg m (6.1%); B35, B53 = -381.8, 393.9 kg m/s (3.2%).
    The mismatch shrinks with the hull panels: 8.7% / 6.1% / 5.8% (A) on 6x2x2 / 8x4x3 /
    12x4x4 (with the hull's lid images; without them 5.1% on 6x2x2, 3.8% on 12x4x4, where the
    zero-speed B55 was 11% off). With direct pressure integration (force_form="direct")
    the relation fails (1.25 vs -52.3): the uniform stream is not tangent to the blunt hull."""
    du = _barge_speed(0.5)
    A = du.added_mass.sel(omega=3.0).values
    B = du.radiation_damping.sel(omega=3.0).values
    # Timman-Newman for a fore-aft symmetric hull: A35(U) = A53(-U) = -A53(U)
    print("A35, A53 =", A[0, 1], A[1, 0], " B35, B53 =", B[0, 1], B[1, 0])
    assert abs(A[0, 1]) > 1e-3 * abs(A[0, 0])
    assert abs(A[0, 1] + A[1, 0]) < 0.08 * abs(A[0, 1])
    assert abs(B[0, 1] + B[1, 0]) < 0.05 * abs(B[0, 1])


def test_tau_quarter_finite():
    w = 3.0
    U = 0.25 * G / w          # tau = U omega / g = 1/4
    ds = _barge_speed(U, w)
    assert np.all(np.isfinite(ds.added_mass.values)) and np.all(np.isfinite(ds.radiation_damping.values))


def _reciprocity(nx, nz, ppw):
    """Green's theorem between the heave and cushion potentials (U = 0) gives
    F_heave,cushion [N/Pa] = -V_heave [m^3/m] (hull force per unit p_c vs cushion volume per
    unit heave)."""
    cat = H.catamaran(1.2, "barge", length=2.0, beam=0.3, draft=0.25, nx=nx, ny=2, nz=nz)
    ds = H.solve(cat, [4.0], wave_directions=("head",), panels_per_wavelength=ppw, n_wavelengths=2,
                 beach_wavelengths=1.0)
    F = complex(ds.cushion_force.values[0, 0])
    V = complex(ds.cushion_volume.sel(cushion_mode="heave").values[0])
    print("F_3c =", F, " -V_3 =", -V, " rel diff", abs(F + V) / abs(V))
    return abs(F + V) / abs(V)


@pytest.mark.slow
def test_cushion_reciprocity():
    # measured: 9.4% (8x2 hull, 6 panels/wavelength) -> 1.5% (16x4, 10 panels/wavelength)
    assert _reciprocity(16, 4, 10) < 0.03


@pytest.mark.slow
def test_forward_speed_convergence():
    """Barge at U = 0.5 m/s, omega = 3 rad/s (tau = 0.15): A33, B33 change little when the
    free-surface panels are refined and when the grid is extended."""
    m = H.barge(2.0, 1.0, 0.5, nx=8, ny=4, nz=3)
    res = {}
    for key, kw in {"base": dict(panels_per_wavelength=6, n_wavelengths=1.5),
                    "fine": dict(panels_per_wavelength=9, n_wavelengths=1.5),
                    "long": dict(panels_per_wavelength=6, n_wavelengths=2.5)}.items():
        ds = H.solve(m, [3.0], speed=0.5, wave_directions=("head",), beach_wavelengths=1.0, **kw)
        res[key] = (float(ds.added_mass[0, 0, 0]), float(ds.radiation_damping[0, 0, 0]))
    print(res)
    for k in ("fine", "long"):
        assert abs(res[k][0] / res["base"][0] - 1) < 0.03
        assert abs(res[k][1] / res["base"][1] - 1) < 0.05


@pytest.mark.slow
def test_timman_newman_wigley():
    """Slender Wigley hull, U = 0.3 m/s, omega = 4 rad/s: A35 = -A53, B35 = -B53 (fore-aft
    symmetric hull). Measured: A35, A53 = 3.155, -3.153; B35, B53 = -6.813, 6.803 (far_ratio 6:
    3.155, -3.153, -6.814, 6.802; this docstring said 3.157, -3.162, -6.815, 6.815 before; without
    the hull's lid images 3.10, -3.08 and -6.84, 6.83)."""
    m = H.wigley(2.0, 0.2, 0.125, nx=16, nz=4)
    fs = H.free_surface_grid(m, 4.0, panels_per_wavelength=6, n_wavelengths=1.5, beach_wavelengths=1.0)
    ds = H.solve(m, [4.0], speed=0.3, free_surface=fs, wave_directions=("head",))
    A, B = ds.added_mass.values[0], ds.radiation_damping.values[0]
    print(A, B)
    assert abs(A[0, 1] + A[1, 0]) < 0.05 * abs(A[0, 1])
    assert abs(B[0, 1] + B[1, 0]) < 0.05 * abs(B[0, 1])


def test_dataset_passes_project_validation():
    """The Dataset is what the simulator reads (jaxses.hydro_data.validate_hydro_dataset)."""
    hd = pytest.importorskip("jaxses.hydro_data")
    m = H.barge(2.0, 1.0, 0.5, nx=4, ny=2, nz=1)
    ds = H.solve(m, [3.0, 4.0], panels_per_wavelength=4, n_wavelengths=1, beach_wavelengths=0.5)
    hd.validate_hydro_dataset(ds)


def _model_hydroses():
    """HYDROSES side hulls at 1:76.5 (L = 2 m), Froude number 0.598, tau = U omega / g = 2.36."""
    s = 2.0 / 153.0
    m = H.catamaran(30.5 * s, "wigley", length=2.0, beam=4.5 * s, draft=1.2 * s, nx=16, nz=2)
    U = 0.598 * np.sqrt(G * 2.0)
    return m, U, 2.36 * G / U


def test_forward_speed_grid_is_sized_by_the_track_and_lateral_waves():
    """free_surface_grid(speed=U): far-field x spacing lambda_x / ppw with lambda_x = 2 pi / k_2, k_2 the
    largest root of (omega - U k)^2 = g k; y spacing min(lambda_x, 2 pi g / omega^2) / ppw; speed = 0 leaves
    the isotropic grid unchanged."""
    m, U, w = _model_hydroses()
    tau = U * w / G
    lam_x = 2 * np.pi / (G * (1 + 2 * tau + np.sqrt(1 + 4 * tau)) / (2 * U**2))
    lam_y = 2 * np.pi * G / w**2
    fs = H.free_surface_grid(m, w, panels_per_wavelength=6, n_wavelengths=1.5, beach_wavelengths=1.0,
                             min_extent=0.5, speed=U)
    v = np.asarray(fs.vertices)
    dx = v[:, :, 0].max(axis=1) - v[:, :, 0].min(axis=1)
    dy = v[:, :, 1].max(axis=1) - v[:, :, 1].min(axis=1)
    ahead_astern = np.abs(v[:, :, 0].mean(axis=1)) > 1.0          # beyond the hull ends (L = 2 m)
    outside = v[:, :, 1].mean(axis=1) > 0.5 * 30.5 / 76.5           # beyond the hulls' centre planes
    # the far field reaches the target spacing h (within 1 %: the rows follow the waterline); the last
    # interval of a stretched row lies in [h/2, 3h/2] (it ends on the grid edge)
    for d, h in ((dx[ahead_astern], lam_x / 6), (dy[outside], min(lam_x, lam_y) / 6)):
        assert np.sum(np.abs(d / h - 1) < 1e-2) >= 4
        assert d.max() <= 1.5 * h * (1 + 1e-9)
    assert v[:, :, 0].max() - 1.0 >= 0.5 * 2.0 - 1e-9 and v[:, :, 0].max() - 1.0 >= 1.5 * lam_x - 1e-9
    # (omega - U k_2)^2 = g k_2
    k2 = 2 * np.pi / lam_x
    assert abs((w - U * k2) ** 2 / (G * k2) - 1) < 1e-12
    a = H.free_surface_grid(m, w, panels_per_wavelength=6, n_wavelengths=1.5, beach_wavelengths=1.0)
    b = H.free_surface_grid(m, w, panels_per_wavelength=6, n_wavelengths=1.5, beach_wavelengths=1.0, speed=0.0)
    np.testing.assert_array_equal(np.asarray(a.vertices), np.asarray(b.vertices))
    np.testing.assert_array_equal(np.asarray(a.beach), np.asarray(b.beach))
    with pytest.raises(ValueError, match="speed"):
        H.free_surface_grid(m, w, speed=-1.0)


def test_forward_speed_anisotropic_grid_matches_isotropic():
    """HYDROSES-like catamaran at Fn 0.6, tau 2.36: the anisotropic grid (1350 panels) gives the same
    A33, A55, B33, B55 as an isotropic grid of the same extent (1400 panels, 5 per lateral wavelength).
    Measured: 0.16, 0.24, 0.22, 0.45 %; 6 -> 9 panels per wavelength changes them by < 0.03 %.
    (Full scale, omega_e = 1 rad/s, 2856 vs 10126 panels: 0.2, 0.4, 0.25, 0.7 %.)"""
    m, U, w = _model_hydroses()
    out = {}
    for key, kw in {"aniso": dict(panels_per_wavelength=6, speed=U), "iso": dict(panels_per_wavelength=5)}.items():
        fs = H.free_surface_grid(m, w, n_wavelengths=1.5, beach_wavelengths=1.0, min_extent=0.5, **kw)
        ds = H.solve(m, [w], speed=U, free_surface=fs, wave_directions=("head",))
        A, B = ds.added_mass.values[0], ds.radiation_damping.values[0]
        out[key] = np.array([A[0, 0], A[1, 1], B[0, 0], B[1, 1]])
    rel = np.abs(out["aniso"] / out["iso"] - 1)
    print("relative differences A33, A55, B33, B55:", rel)
    assert np.all(rel < 0.015)


def test_froude_krylov_at_speed_is_the_zero_speed_force_of_the_same_wave():
    """p_I = -rho (i omega_e - U d/dx) phi_I = -rho i omega_0 phi_I in the ship frame: the Froude-Krylov force
    at speed U and encounter frequency omega_e equals the zero-speed force at the wave frequency omega_0
    (to rounding), and `froude_krylov` (no solve) equals what `solve` returns."""
    from jaxses.hydro._solve import froude_krylov, omega0_from_encounter

    m = H.wigley(2.0, 0.2, 0.125, nx=8, nz=2)
    U, we = 0.6, 5.0
    w0 = float(omega0_from_encounter(we, U, np.inf, G, "head"))
    fk_u = np.asarray(froude_krylov(m, we, U))
    fk_0 = np.asarray(froude_krylov(m, w0, 0.0))
    np.testing.assert_allclose(fk_u, fk_0, rtol=1e-12)
    fs = H.free_surface_grid(m, we, panels_per_wavelength=3, n_wavelengths=1.0, beach_wavelengths=0.5,
                             min_extent=0.3, speed=U, growth=1.5)
    ds = H.solve(m, [we], speed=U, free_surface=fs, wave_directions=("head",))
    np.testing.assert_allclose(ds.Froude_Krylov_force.values[0], fk_u, rtol=1e-10)
    np.testing.assert_allclose(ds.excitation_force.values[0], ds.Froude_Krylov_force.values[0]
                               + ds.diffraction_force.values[0], rtol=1e-12)


@pytest.mark.slow
def test_cushion_reciprocity_at_forward_speed():
    """The forward-speed counterpart of `test_cushion_reciprocity` (Timman & Newman 1962 for the cushion
    mode, with the Tuck force form): for a fore-aft symmetric hull and cushion, F_3c(U) = -V_3(-U) = -V_3(U)
    and F_5c(U) = -V_5(-U) = +V_5(U) (pitch is odd under the reflection). HYDROSES side hulls (the shipped
    table's grid, 40 stations), the cushion box |x| < 72 m, |y| < 13 m, U = 23.15 m/s, omega_e = 0.613 and
    1.49 rad/s. Measured: heave 4.3 %, 4.3 %, pitch 4.6 %, 4.0 % (60 stations: 4.0 %, 4.2 %, 4.5 %, 3.3 %;
    at 3.03 rad/s heave 3.0 %, pitch 10.6 %): the discrete upwind free surface is not reversible in U. A
    sign or mode mix-up in the cushion force or volume gives 100-200 %."""
    from jaxses.vessels.generate_hydroses_rankine import GRID, SPEED, hydroses_hulls

    mesh = hydroses_hulls(40, 3)
    for w in (0.613, 1.49):
        fs = H.free_surface_grid(mesh, w, speed=SPEED, cushion=(-72.0, 72.0, 13.0), **GRID)
        ds = H.solve(mesh, [w], speed=SPEED, free_surface=fs, wave_directions=("head",))
        F, V = ds.cushion_force.values[0], ds.cushion_volume.values[0]
        heave, pitch = abs(F[0] + V[0]) / abs(V[0]), abs(F[1] - V[1]) / abs(V[1])
        print(f"omega_e = {w}: F_3c {F[0]:.1f}, -V_3 {-V[0]:.1f} ({heave:.2%}); F_5c {F[1]:.0f}, V_5 {V[1]:.0f} ({pitch:.2%})")
        assert heave < 0.05 and pitch < 0.05, (w, heave, pitch)
