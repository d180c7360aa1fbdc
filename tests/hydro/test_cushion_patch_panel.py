"""The cushion problem of a pressure patch alone on open water in the Rankine panel method
(`jaxses.hydro.solve(None, omega, speed=U, depth=h, cushion=(x_aft, x_fwd, half_beam))`,
docs/design.md 3.5) against the independent Fourier-integral solution of the same linearised
problem (tests/cushion_patch_reference.py): the cushion volume per unit pressure V/p [m^3/Pa]
(= -C_w of the reference) and the beam-averaged elevation on the seal lines x = x_fwd, x_aft
[m/Pa]. Run with -s to see the numbers."""

import math

import numpy as np
import pytest

import jaxses.hydro as H

import cushion_patch_reference as ref

RHO, G = 1025.0, 9.81
L, B = 10.0, 4.0                                  # the test patch [m]
PATCH = (-0.5 * L, 0.5 * L, 0.5 * B)
COARSE = dict(panels_per_wavelength=8, n_wavelengths=2, beach_wavelengths=1)

# (omega [rad/s], U [m/s], depth [m], grid, |V/p - ref|/|ref|, seal errors rho g |zeta - ref| bow, stern)
# measured on 2 loaded cores; the grids' panel counts and times in the ids' docstring of the test
CASES = {
    "U0-deep": (2.0, 0.0, math.inf, dict(COARSE, patch_panels=16), 0.011, 0.020, 0.020),
    "U0-h5": (1.0, 0.0, 5.0, dict(COARSE, patch_panels=12), 0.0094, 0.010, 0.010),
    "tau2-deep": (2.48, 7.9, math.inf, dict(COARSE, patch_panels=24), 0.013, 0.008, 0.054),
    "tau1-h5": (2.0, 5.0, 5.0, dict(COARSE, panels_per_wavelength=6, patch_panels=24), 0.021, 0.022, 0.19),
    "tau0.2-deep": (0.654, 3.0, math.inf, dict(panels_per_wavelength=6, n_wavelengths=1.2, beach_wavelengths=0.8,
                                                patch_panels=36), 0.028, 0.03, 0.54),
}


def _solve(w, U, h, grid):
    return H.solve(None, [w], speed=U, depth=h, cushion=PATCH, **grid)


def _compare(w, U, h, grid):
    ds = _solve(w, U, h, grid)
    V = complex(ds.cushion_volume.sel(cushion_mode="cushion")[0])
    C = ref.patch_compliance_reference(w, L, B, U, h, RHO, G)
    zs = ds.cushion_seal_elevation.sel(cushion_mode="cushion")[0].values          # bow, stern
    zr = ref.patch_elevation_reference(np.array([0.5 * L, -0.5 * L]), w, L, B, U, h, RHO, G)
    st = L * B / (RHO * G)
    ev = abs(V + C) / abs(C)
    es = np.abs(zs - zr) * RHO * G
    print(f"\nomega={w} U={U} h={h} tau={U * w / G:.3f}: V/(LB/rho g) = {V / st:.4f}, reference {-C / st:.4f},"
          f" error {ev:.4f}; seal rho g zeta bow {zs[0] * RHO * G:.4f} (ref {zr[0] * RHO * G:.4f}),"
          f" stern {zs[1] * RHO * G:.4f} (ref {zr[1] * RHO * G:.4f})")
    return ds, ev, es


@pytest.mark.parametrize("case", list(CASES))
def test_patch_volume_and_seal_elevation_against_fourier_integral(case):
    """V/p within 3 % of the Fourier integral at U = 0 and at tau = U omega/g above and below 1/4, deep
    water and h = 5 m (L = 10 m, B = 4 m). Measured V/p errors: 1.1 % (U = 0, deep, omega = 2, 1344
    panels), 0.94 % (U = 0, h = 5 m, omega = 1, 1508), 1.3 % (U = 7.9 m/s, tau = 2.0, deep, 1674),
    2.1 % (U = 5 m/s, tau = 1.02, h = 5 m, 2720), 2.8 % (U = 3 m/s, tau = 0.2, deep, the two-scale
    grid of docs/design.md 3.5, 5328). The seal-line elevations in units of p/(rho g): within 0.02 at
    U = 0 (|zeta| = 0.63-0.66 there); at forward speed within 0.01-0.03 at the bow but 0.05 (tau = 2,
    |zeta| = 0.91), 0.19 (tau = 1, h = 5 m, |zeta| = 1.83) and 0.54 (tau = 0.2, |zeta| = 1.67) at the
    stern, where the elevation has a log-infinite slope (docs/design.md 3.2.2) and converges slowly
    with the panels along the patch (test_patch_convergence_slow); the bounds below are those
    figures with a margin (regression guards, not accuracy claims)."""
    w, U, h, grid, _, eb, es_tol = CASES[case]
    ds, ev, es = _compare(w, U, h, grid)
    assert ev < 0.03
    assert es[0] < max(1.5 * eb, 0.03)
    assert es[1] < max(1.5 * es_tol, 0.03)
    assert ds.cushion_volume.attrs["units"].endswith("m^3/Pa (cushion)")
    assert list(ds.seal_line.values) == ["bow", "stern"]
    np.testing.assert_allclose(ds.seal_x.values, [0.5 * L, -0.5 * L])


def test_patch_static_limit():
    """omega -> 0 at U = 0: V/p = -A_c/(rho g) and, on the seal lines, the mean of the two sides of the
    pressure jump, -1/(2 rho g) (the grid of omega = 2 rad/s). Measured: 1 + 4e-6 and 0.5 + 2e-6."""
    fs = H.free_surface_grid(None, 2.0, cushion=PATCH, patch_panels=16, **COARSE)
    ds = H.solve(None, [0.01], cushion=PATCH, free_surface=fs)
    V = complex(ds.cushion_volume.sel(cushion_mode="cushion")[0])
    z = ds.cushion_seal_elevation.sel(cushion_mode="cushion")[0].values
    print("\nV rho g / A_c =", V * RHO * G / (L * B), " seal zeta rho g =", z * RHO * G)
    assert abs(V * RHO * G / (L * B) + 1.0) < 1e-2
    np.testing.assert_allclose(z * RHO * G, -0.5, atol=1e-2)
    # a given grid: the per-panel elevations come too, over the patch's half (y >= 0)
    assert ds.cushion_elevation.shape == (1, 1, ds.sizes["cushion_panel"])
    np.testing.assert_allclose(2.0 * float(ds.cushion_area.sum()), L * B, rtol=1e-12)


def test_patch_grid_has_nodes_on_the_patch_edges():
    """The hull-less grid (free_surface_grid(None, ...)) has grid lines on x = x_aft, x_fwd and
    y = half_beam, so the patch is covered exactly by whole panels; forward-speed grids too."""
    for U in (0.0, 7.9):
        fs = H.free_surface_grid(None, 2.48, cushion=PATCH, speed=U, patch_panels=12, patch_edge_refinement=2,
                                 **COARSE)
        v = np.asarray(fs.vertices)
        a = np.asarray(fs.mesh.areas)
        inside = np.asarray(fs.cushion) > 0
        np.testing.assert_allclose(np.sum(a[inside]), 0.5 * L * B, rtol=1e-12)
        xs = np.unique(np.round(v[:, :, 0], 9))
        ys = np.unique(np.round(v[:, :, 1], 9))
        assert np.any(np.isclose(xs, -0.5 * L)) and np.any(np.isclose(xs, 0.5 * L))
        assert np.any(np.isclose(ys, 0.5 * B))
        assert v[:, :, 1].min() == 0.0 and v[:, :, 0].min() < -1.5 * L and v[:, :, 0].max() > 1.5 * L


@pytest.mark.parametrize("kw,match", [
    (dict(cushion=None), "x_aft, x_fwd, half_beam"),
    (dict(cushion="between"), "x_aft, x_fwd, half_beam"),
    (dict(cushion=(1.0, 1.0, 0.5)), "x_fwd must be > x_aft"),
    (dict(cushion=(1.0, -1.0, 0.5)), "x_fwd must be > x_aft"),
    (dict(cushion=(-1.0, 1.0, 0.0)), "half_beam must be > 0"),
    (dict(cushion=(-1.0, 1.0, float("nan"))), "finite"),
    (dict(cushion=PATCH, speed=-1.0), "speed"),
    (dict(cushion=PATCH, depth=0.0), "depth"),
])
def test_patch_input_errors(kw, match):
    with pytest.raises(ValueError, match=match):
        H.solve(None, [1.0], **kw)
    if "cushion" in kw and len(kw) == 1:
        with pytest.raises(ValueError, match=match):
            H.free_surface_grid(None, 1.0, cushion=kw["cushion"])


def test_elevation_reference_consistency():
    """The beam-averaged oscillating elevation of the reference (patch_elevation_reference): its mean
    over the patch (Simpson, 81 points) times L B is -C_w at U > 0 (measured 1e-4 relative), and
    omega -> 0 at U > 0 joins the steady elevation (patch_steady_elevation_reference; 1e-6)."""
    U = 7.9
    xs = np.linspace(-0.5 * L, 0.5 * L, 81)
    z = ref.patch_elevation_reference(xs, 2.48, L, B, U)
    from scipy.integrate import simpson

    C = ref.patch_compliance_reference(2.48, L, B, U)
    assert abs(simpson(z, x=xs) * B + C) < 1e-3 * abs(C)
    z0 = ref.patch_elevation_reference(np.array([0.5 * L, -0.5 * L]), 1e-3, L, B, U)
    zs = ref.patch_steady_elevation_reference(np.array([0.5 * L, -0.5 * L]), L, B, U)
    np.testing.assert_allclose(z0.real, zs, rtol=0, atol=1e-3 / (RHO * G))


SLOW = {
    "U0-deep-fine": (2.0, 0.0, math.inf, dict(panels_per_wavelength=10, n_wavelengths=3, beach_wavelengths=1.5,
                                                patch_panels=24)),
    "tau2-deep-fine": (2.48, 7.9, math.inf, dict(COARSE, patch_panels=40, patch_edge_refinement=2)),
    "tau1-h5-fine": (2.0, 5.0, 5.0, dict(COARSE, panels_per_wavelength=6, patch_panels=40)),
    "tau0.2-deep-fine": (0.654, 3.0, math.inf, dict(panels_per_wavelength=6, n_wavelengths=1.5, beach_wavelengths=1,
                                                     patch_panels=48)),
    "tau0.2-h20": (0.654, 3.0, 20.0, dict(panels_per_wavelength=6, n_wavelengths=1.5, beach_wavelengths=1,
                                           patch_panels=48)),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(SLOW))
def test_patch_convergence_slow(case):
    """Finer and extended grids of the default cases, and tau = 0.2 at h = 20 m: V/p within 3 % (the
    measured errors in docs/design.md 3.5)."""
    w, U, h, grid = SLOW[case]
    _, ev, es = _compare(w, U, h, grid)
    print(f"{case}: V error {ev:.4f}, seal errors (rho g units) {es}")
    assert ev < 0.03


@pytest.mark.slow
def test_hydroses_patch_slow():
    """The HYDROSES cushion patch (144 x 26 m) at 45 kn over deep water, omega_e = 1 rad/s (tau = 2.36):
    V/p within 3 % of the Fourier integral."""
    patch = (-72.0, 72.0, 13.0)
    w, U = 1.0, 23.15
    ds = H.solve(None, [w], speed=U, cushion=patch, panels_per_wavelength=8, n_wavelengths=2,
                 beach_wavelengths=1, patch_panels=24)
    V = complex(ds.cushion_volume.sel(cushion_mode="cushion")[0])
    C = ref.patch_compliance_reference(w, 144.0, 26.0, U)
    st = 144.0 * 26.0 / (RHO * G)
    print(f"\nHYDROSES patch omega = 1: V/(LB/rho g) = {V / st:.4f}, reference {-C / st:.4f},"
          f" error {abs(V + C) / abs(C):.4f}")
    assert abs(V + C) < 0.03 * abs(C)
