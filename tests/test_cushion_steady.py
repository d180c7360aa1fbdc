"""Checks of jaxses.cushion_steady (the steady cushion wave of a uniform pressure patch, deep water) against
things independent of it: the Cartesian frequency-domain reference and Havelock's integral of
tests/cushion_patch_reference.py, the 2-D strip closed form, the hydrostatic limit, and the volume under
the patch against the compliance C(0) of jaxses.cushion_water. Run with -s to see the numbers."""

import math
import warnings

import numpy as np
import pytest

from jaxses import cushion_steady as cs, cushion_water as cw

import cushion_patch_reference as ref

G = 9.81
HYDROSES = dict(length=144.0, beam=26.0, speed=23.15, rho=1025.0)                        # Fr_L = 0.62
LOW = dict(length=144.0, beam=26.0, speed=0.35 * math.sqrt(G * 144.0), rho=1025.0)     # Fr_L = 0.35
DUTSES = dict(length=3.0, beam=0.525, speed=3.72, rho=1000.0)                          # Fr_L = 0.69 (deep)


def _static(p):
    return 1.0 / (p["rho"] * G)


@pytest.mark.parametrize("name, p", [("HYDROSES", HYDROSES), ("low", LOW), ("DUTSES", DUTSES)])
def test_elevation_against_reference(name, p):
    """zeta_bar(x)/p0 at 7 positions (behind, both edges, inside, ahead) against the Cartesian reference:
    within 3 % of max |zeta_bar| (measured: 1.2e-6 HYDROSES, 2.1e-5 Fr_L = 0.35, 1.6e-6 DUTSES)."""
    L = p["length"]
    x = np.array([-1.5 * L, -0.5 * L, -0.3 * L, 0.0, 0.3 * L, 0.5 * L, L])
    z = cs.steady_elevation(x, **p)
    zr = ref.patch_steady_elevation_reference(x, **p)
    err = np.max(np.abs(z - zr)) / np.max(np.abs(zr))
    print(f"{name}: zeta_bar rho g/p0 = {np.round(z / _static(p), 4)}, error {err:.2g} of max")
    assert err < 0.03
    assert err < 1e-4


@pytest.mark.parametrize("name, p", [("HYDROSES", HYDROSES), ("low", LOW), ("DUTSES", DUTSES)])
def test_resistance_against_havelock(name, p):
    """R = p0^2 B (zeta_bar(L/2) - zeta_bar(-L/2))/p0 against Havelock's integral: within 3 % (measured
    3e-6, 5e-7, 5e-6); positive (drag)."""
    r = cs.steady_wave_resistance(1000.0, **p)
    rh = ref.patch_wave_resistance_havelock(1000.0, **p)
    print(f"{name}: R = {r:.6g} N, Havelock {rh:.6g} N, {r / rh - 1:.2g}")
    assert r > 0
    assert abs(r / rh - 1) < 1e-4


def test_wide_patch_2d_limit():
    """A wide patch (L = 10 m, Fr_L = 0.6): R/B tends to the 2-D strip 2 p0^2 (1 - cos(g L/U^2))/(rho g)
    like 1/B (B = 100 m: -2.5 %; B = 200 m: -1.25 %); the Richardson extrapolation 2 R(2B)/(2B) - R(B)/B
    is within 0.1 % of it (measured 1e-5)."""
    L, U = 10.0, 0.6 * math.sqrt(G * 10.0)
    r2 = ref.strip_wave_resistance_2d(1000.0, L, U)
    r100 = cs.steady_wave_resistance(1000.0, L, 100.0, U) / 100.0
    r200 = cs.steady_wave_resistance(1000.0, L, 200.0, U) / 200.0
    extrap = 2.0 * r200 - r100
    print(f"2-D: R/B = {r100 / r2 - 1:.3g}, {r200 / r2 - 1:.3g} (B = 100, 200 m), extrapolated {extrap / r2 - 1:.2g}")
    assert abs(r200 / r2 - 1) < 0.03
    assert abs(extrap / r2 - 1) < 1e-3


def test_static_limit():
    """U = 0: exactly -1/(rho g) under the patch, 0 outside, the mean -1/(2 rho g) at the edges, R = 0.
    U -> 0 (L = 40 m, B = 10 m, Fr_L = 0.2): the waves keep an amplitude of order p0/(rho g) (module
    docstring) but their mean over the patch tends to -1/(rho g) (within 3 %), and the water ahead (0.5 L
    to 1 L ahead of the bow edge) is level within 1 % of 1/(rho g)."""
    p = dict(HYDROSES, speed=0.0)
    z = cs.steady_elevation(np.array([-100.0, -72.0, 0.0, 72.0, 100.0]), **p)
    np.testing.assert_allclose(z * 1025 * G, [0.0, -0.5, -1.0, -0.5, 0.0], atol=1e-15)
    assert cs.steady_wave_resistance(1000.0, **p) == 0.0
    q = dict(length=40.0, beam=10.0, speed=0.2 * math.sqrt(G * 40.0), rho=1025.0)
    x = np.linspace(-20.0, 20.0, 9)
    z = cs.steady_elevation(x, **q) * 1025 * G
    mean = _volume(q, panel=5.0) / (40.0 * 10.0) * 1025 * G
    ahead = cs.steady_elevation(np.linspace(40.0, 60.0, 5), **q) * 1025 * G
    print(f"Fr_L = 0.2: zeta_bar rho g/p0 = {np.round(z, 3)}, mean over the patch {mean:.4f}; ahead {np.round(ahead, 5)}")
    assert np.max(np.abs(z)) > 1.5                  # the waves do not die out as U -> 0
    assert abs(mean + 1.0) < 0.03
    assert np.max(np.abs(ahead)) < 0.01


def test_slope_against_reference_differences():
    """d zeta_bar/dx at four points away from the edges (HYDROSES) against central differences (h = 0.5 m)
    of the reference elevation: within 1 % of max |slope| (measured below 1e-4)."""
    p = HYDROSES
    x = np.array([-120.0, -40.0, 30.0, 90.0])
    d = cs.steady_slope(x, **p)
    h = 0.5
    zr = ref.patch_steady_elevation_reference(np.concatenate([x + h, x - h]), **p)
    fd = (zr[:4] - zr[4:]) / (2 * h)
    err = np.max(np.abs(d - fd)) / np.max(np.abs(fd))
    print(f"slope rho g/p0 [1/m] = {np.round(d * 1025 * G, 6)}; error {err:.2g}")
    assert err < 0.01


@pytest.mark.slow
def test_volume_against_cushion_water_hydroses():
    """The steady volume under the patch, B int zeta_bar dx, against -p0 C(0) of jaxses.cushion_water (its
    spectrum shipped for HYDROSES; 8-20 s on 2 loaded cores): within 0.5 % (measured 1.7e-4)."""
    p = HYDROSES
    key = cw.spectrum_key(p["length"], p["beam"], p["speed"], math.inf, p["rho"], G)
    if not (cw.SHIPPED_SPECTRA / f"{key}.npz").is_file():
        pytest.skip("the shipped HYDROSES spectrum is not there (computing it takes minutes)")
    c0 = float(np.real(cw.cached_cushion_water(p["length"], p["beam"], p["speed"]).compliance_table[0]))
    v = _volume(p)
    print(f"HYDROSES: -V/p0 = {-v:.6g} m^3/Pa, C(0) = {c0:.6g}, {-v / c0 - 1:.2g}")
    assert abs(-v / c0 - 1) < 5e-3


@pytest.mark.slow
def test_volume_against_cushion_water_dutses():
    """As above for the DUTSES patch in deep water (its spectrum computed, about 15 s): measured 2.4e-4."""
    p = DUTSES
    c0 = float(np.real(cw.patch_compliance(cw.patch_spectrum(p["length"], p["beam"], p["speed"], rho=p["rho"]), 0.0)))
    v = _volume(p)
    print(f"DUTSES: -V/p0 = {-v:.6g} m^3/Pa, C(0) = {c0:.6g}, {-v / c0 - 1:.2g}")
    assert abs(-v / c0 - 1) < 5e-3


def _volume(p, panel=None):
    """B int_{-L/2}^{L/2} zeta_bar dx / p0 [m^3/Pa] by Gauss-Legendre panels graded towards the edges (the
    middle ones no wider than `panel` [m])."""
    h = 0.5 * p["length"]
    mid = [0.65 * h] if panel is None else list(np.arange(0.3 * h, h, panel))
    e = np.concatenate([[0.0], h * 0.3 ** np.arange(5, 0, -1), mid, [h]])
    e = np.unique(np.concatenate([-h + e, h - e]))
    xg, wg = np.polynomial.legendre.leggauss(4)
    mid, half = 0.5 * (e[1:] + e[:-1]), 0.5 * (e[1:] - e[:-1])
    x = (mid[:, None] + half[:, None] * xg).ravel()
    return p["beam"] * np.sum((half[:, None] * wg).ravel() * cs.steady_elevation(x, **p))


@pytest.mark.parametrize("field, kwargs", [
    ("length", dict(length=0.0)), ("beam", dict(beam=-1.0)), ("speed", dict(speed=-1.0)),
    ("speed", dict(speed=math.nan)), ("depth", dict(depth=2.3)), ("depth", dict(depth=0.0)),
    ("rho", dict(rho=math.inf)), ("g", dict(g=0.0)), ("x", dict(x=[0.0, math.nan]))])
def test_bad_inputs(field, kwargs):
    """A ValueError that names the field and its allowed range."""
    args = dict(x=[0.0], length=10.0, beam=2.0, speed=5.0) | kwargs
    with pytest.raises(ValueError, match=field):
        cs.steady_elevation(**args)


def test_bad_inputs_slope_and_resistance():
    with pytest.raises(ValueError, match="edge"):
        cs.steady_slope([5.0], 10.0, 2.0, 5.0)
    with pytest.raises(ValueError, match="speed"):
        cs.steady_slope([1.0], 10.0, 2.0, 0.0)
    with pytest.raises(ValueError, match="p0"):
        cs.steady_wave_resistance(math.nan, 10.0, 2.0, 5.0)


def test_no_warnings_and_shape():
    """Scalar in, float out; array shape kept; nothing warns (edges, q = 0 terms included)."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        z = cs.steady_elevation(np.array([[-5.0, 5.0], [0.0, 1.0]]), 10.0, 2.0, 5.0)
        assert z.shape == (2, 2) and np.all(np.isfinite(z))
        assert isinstance(cs.steady_elevation(5.0, 10.0, 2.0, 5.0), float)
