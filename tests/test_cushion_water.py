"""The water under the cushion (jaxses.cushion_water; docs/design.md 3.2.1): the pressure patch's compliance
against an independent frequency-domain solution (tests/cushion_patch_reference.py), its static limit,
the kernel's consistency with it, the state-space fit, grid convergence, the cache and input checks."""

import math

import numpy as np
import pytest

from cushion_patch_reference import patch_compliance_reference
from jaxses import cushion_water as cw

G = 9.81
# (L, B, U, depth, rho): HYDROSES (144 x 26 m cushion, 45 kn, deep water), DUTSES (3.0 x 0.525 m, 3.72 m/s,
# the 2.3 m deep tank), and both at zero speed.
CASES = {
    "hydroses": (144.0, 26.0, 23.15, math.inf, 1025.0),
    "hydroses_u0": (144.0, 26.0, 0.0, math.inf, 1025.0),
    "dutses": (3.0, 0.525, 3.72, 2.3, 1000.0),
    "dutses_u0": (3.0, 0.525, 0.0, 2.3, 1000.0),
}


# the highest frequency each spectrum must represent [rad/s] (the tests' frequencies lie below it; the
# cost of a spectrum grows as omega_max^4)
OMEGA_MAX = {"hydroses": 5.0, "hydroses_u0": 5.0, "dutses": 20.0, "dutses_u0": 20.0}


@pytest.fixture(scope="module")
def spectra():
    return {name: cw.patch_spectrum(*case, G, omega_max=OMEGA_MAX[name]) for name, case in CASES.items()}


def _static(case):
    L, B, _, _, rho = case
    return L * B / (rho * G)


@pytest.mark.parametrize("name", ["hydroses_u0", "dutses_u0"])
def test_static_limit_at_zero_speed(spectra, name):
    """omega -> 0 at U = 0: C = L B / (rho g), the static depression p_c/(rho g) over the cushion."""
    c = cw.patch_compliance(spectra[name], 1e-4)
    print(name, c / _static(CASES[name]))
    assert abs(c / _static(CASES[name]) - 1.0) < 2e-3


# Encounter frequencies [rad/s]: HYDROSES 0.3-6 rad/s (tau = U w/g = 0.71 to 14, all above 1/4) and at
# U = 0; DUTSES 3.5-25 rad/s (its encounter range for wave frequencies 2-7 rad/s), tau 1.3-9.5, finite depth.
# The reference integrates the frequency-domain Fourier integral in (a, b) with its real poles handled by
# residues; no time-domain step is shared with jaxses.cushion_water.
@pytest.mark.parametrize("name,omegas", [
    ("hydroses", [0.3, 1.0, 2.0, 4.5]),
    ("hydroses_u0", [0.3, 1.0, 2.0]),
    ("dutses", [3.5, 8.0, 18.0]),
    ("dutses_u0", [3.5, 12.0]),
])
def test_compliance_matches_independent_fourier_integral(spectra, name, omegas):
    """Measured: 0.03-0.5 % of |C| at these frequencies (the 3 % target); checked to 1 %."""
    case = CASES[name]
    for w in omegas:
        ref = patch_compliance_reference(w, *case, G)
        c = cw.patch_compliance(spectra[name], w)
        print(name, w, c / _static(case), ref / _static(case), abs(c - ref) / abs(ref))
        assert abs(c - ref) < 0.01 * abs(ref), (name, w, c, ref)


@pytest.mark.parametrize("tau", [0.2, 0.3])
def test_low_tau_matches_reference(tau):
    """tau = U w/g on both sides of 1/4 (where the ship-frame waves change character), DUTSES cushion in
    deep water at w = 3 rad/s: within 1 % of the reference."""
    L, B, rho, w = 3.0, 0.525, 1000.0, 3.0
    U = tau * G / w
    spec = cw.patch_spectrum(L, B, U, math.inf, rho, G, omega_max=20.0)
    ref = patch_compliance_reference(w, L, B, U, math.inf, rho, G)
    c = cw.patch_compliance(spec, w)
    print(tau, c, ref, abs(c - ref) / abs(ref))
    assert abs(c - ref) < 0.01 * abs(ref)


def test_water_absorbs_work(spectra):
    """Im C <= 0 at U = 0: the oscillating pressure does work on the water, which radiates it away
    (e^{+i w t}: mean power = -(w/2) |p|^2 Im C)."""
    spec = spectra["hydroses_u0"]
    c = cw.patch_compliance(spec, np.linspace(0.05, 6.0, 120))
    assert np.all(c.imag <= 1e-9 * _static(CASES["hydroses_u0"]))


def test_kernel_is_the_inverse_transform_of_the_compliance(spectra):
    """C(w) = D + int_0^inf h(t) e^{-i w t} dt, with h from the sine transform of S (the real and imaginary
    parts are tied together by causality): a trapezoid transform of h on 0-150 s within 1 % of max |C|
    (measured 0.02 %)."""
    spec = spectra["hydroses"]
    t = np.arange(0.0, 150.0, 0.02)
    h = cw.patch_kernel(spec, t)
    w = np.array([0.5, 1.0, 2.0, 4.0])
    e = np.exp(-1j * np.outer(w, t))
    trap = np.full(t.size, 0.02)
    trap[[0, -1]] = 0.01
    c_kernel = spec.remainder + (e * h) @ trap
    c = cw.patch_compliance(spec, w)
    print(np.abs(c_kernel - c) / np.max(np.abs(c)))
    assert np.max(np.abs(c_kernel - c)) < 0.01 * np.max(np.abs(c))


@pytest.mark.parametrize("name", ["hydroses", "dutses"])
def test_state_space_fit_reproduces_compliance(spectra, name):
    """The vector-fitted realisation: C_ss(w) within 1 % of max |C| over the band (measured with the
    shipped vessels' default band, 25 sqrt(g/L): 0.46 % HYDROSES, 0.37 % DUTSES with 12 pairs), stable
    poles, and the steady state (w = 0) within 0.5 %."""
    case = CASES[name]
    model = cw.cushion_water_model(*case, G, spectrum=spectra[name], omega_max=OMEGA_MAX[name])
    assert model.fit_error < 0.01
    A = np.asarray(model.ss_A)
    assert np.all(np.linalg.eigvals(A).real < 0)
    dc = cw.state_space_compliance(A, model.ss_B, model.ss_C, float(model.instantaneous), 0.0)
    exact0 = cw.patch_compliance(spectra[name], 0.0)
    assert abs(dc - exact0) < 5e-3 * abs(exact0)
    w = np.array([0.7, 1.3, 2.9]) * float(model.omega_table[-3]) / 3.0
    table = np.asarray(model.compliance_table)
    assert table.dtype == np.complex128 and table.shape == model.omega_table.shape
    np.testing.assert_allclose(np.asarray(cw.water_compliance(model, w)),
                               cw.patch_compliance(spectra[name], w), rtol=0, atol=2e-3 * np.max(np.abs(table)))


@pytest.mark.slow
def test_grid_convergence(spectra):
    """Halving the bin, doubling the angles and raising the cut-off 1.5 times moves C by < 0.5 % of max |C|
    over the HYDROSES band (measured 0.25 %). Slow: the refined spectrum takes about 25 s."""
    L, B, U, h, rho = CASES["hydroses"]
    base = spectra["hydroses"]
    tau = math.sqrt(L / G)
    fine = cw.patch_spectrum(L, B, U, h, rho, G, k_max=1.5 * base.k_max, n_theta=4000, d_omega=0.02 / tau)
    w = np.linspace(0.2, OMEGA_MAX["hydroses"], 30)
    a, b = cw.patch_compliance(base, w), cw.patch_compliance(fine, w)
    err = np.max(np.abs(a - b)) / np.max(np.abs(b))
    print("grid change", err)
    assert err < 5e-3


def test_cache_writes_once_and_reloads(tmp_path, monkeypatch):
    """cached_cushion_water keeps the spectrum under the cache folder (no temporary file left behind) and
    a new process (an empty memory cache) reads it back: the same model."""
    monkeypatch.setenv("JAXSES_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(cw, "_MEMORY_CACHE", {})
    args = (3.0, 0.525, 3.72, 2.3, 1000.0, G)
    m1 = cw.cached_cushion_water(*args, omega_max=10.0)
    files = list((tmp_path / "cushion_water").iterdir())
    assert len(files) == 1 and files[0].suffix == ".npz"
    monkeypatch.setattr(cw, "_MEMORY_CACHE", {})
    m2 = cw.cached_cushion_water(*args, omega_max=10.0)
    np.testing.assert_array_equal(np.asarray(m1.compliance_table), np.asarray(m2.compliance_table))
    np.testing.assert_array_equal(np.asarray(m1.ss_A), np.asarray(m2.ss_A))


@pytest.mark.parametrize("field,value", [("length", 0.0), ("beam", -1.0), ("speed", -2.0), ("depth", 0.0),
                                         ("rho", float("nan"))])
def test_bad_input_names_the_field(field, value):
    kw = dict(length=3.0, beam=0.5, speed=1.0, depth=2.0, rho=1000.0)
    kw[field] = value
    with pytest.raises(ValueError, match=field):
        cw.patch_spectrum(**kw)
