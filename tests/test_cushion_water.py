"""The water under the cushion (jaxses.cushion_water; docs/design.md 3.2.1): the pressure patch's compliance
against an independent frequency-domain solution (tests/cushion_patch_reference.py), its static limit,
the kernel's consistency with it, the state-space fit, grid convergence, the cache and input checks."""

import math

import numpy as np
import pytest

from jaxses import cushion_water as cw

from cushion_patch_reference import patch_compliance_reference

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
    shipped vessels' default band, 25 sqrt(g/L): 0.48 % HYDROSES, 0.53 % DUTSES with 12 pairs), stable
    poles, and the steady state (w = 0) within 0.5 %; the table's linear interpolation (what the "exact"
    linear model uses) within 3e-3 of max |C| (measured 2.3e-3 at DUTSES 4.7 rad/s, where the 0.02/tau
    bins resolve a feature the 0.04/tau ones smoothed by 2.4e-3)."""
    case = CASES[name]
    # (the seal-line elevations' fit is checked with the shipped bands in test_edge_state_space_fit)
    model = cw.cushion_water_model(*case, G, spectrum=spectra[name], omega_max=OMEGA_MAX[name],
                                   max_edge_fit_error=0.05)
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
                               cw.patch_compliance(spectra[name], w), rtol=0, atol=3e-3 * np.max(np.abs(table)))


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
    """cached_cushion_water keeps the spectrum and the fitted model under the cache folder (no temporary
    file left behind) and a new process (an empty memory cache) reads them back: the same model."""
    monkeypatch.setenv("JAXSES_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(cw, "_MEMORY_CACHE", {})
    args = (3.0, 0.525, 3.72, 2.3, 1000.0, G)
    m1 = cw.cached_cushion_water(*args, omega_max=10.0)
    files = list((tmp_path / "cushion_water").iterdir())
    assert len(files) == 1 and files[0].suffix == ".npz"
    fits = list((tmp_path / "fitted").iterdir())
    assert len(fits) == 1 and fits[0].name.startswith("cushion_water-") and fits[0].suffix == ".npz"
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


# ----------------------------------------------------------------------------------------------------
# The water elevation at the seal lines (the patch edges x = +-L/2, beam-averaged)


def edge_elevation_reference(omega, x, length, beam, speed, depth, rho, g=G):
    """Beam-averaged elevation per unit pressure [m/Pa] (complex, e^{+i w t}) at x [m] of the patch
    (tests/cushion_patch_reference.py conventions), by the Cartesian residue method of that module's
    compliance with the outer weight Ha(a) e^{i a x} in place of Ha(a)^2:

        zeta_bar(x)/p_hat = -(1/(4 pi^2 rho g B)) int Ha(a) e^{i a x} J(a) da,
        J(a) = int Hb(b)^2 G/(G - (w - U a - i0)^2) db   (ref.Patch.inner),

    the a-range beyond the cut-off A closed with J ~ 2 pi B F(a, 0) + Delta (A/a)^2 (Delta matched on the
    last period) by QAWF sine and cosine transforms. U = 0: a > 0 only, Ha cos(a x), twice."""
    from scipy import integrate

    import cushion_patch_reference as ref

    pt = ref.Patch(omega, length, beam, speed, depth, g, 8, 1.0, 1.0)
    L, B, U = pt.L, pt.B, pt.U
    kept, dropped, A = pt.a_range()
    assert not dropped
    total = 0.0 + 0.0j
    per = 2.0 * math.pi / L
    for side in ([1.0] if U == 0.0 else [-1.0, 1.0]):
        sing = [0.0] + [c for c in kept if c * side > 0.0]
        a, wa = pt.outer_rule(*((0.0, A) if side > 0 else (-A, 0.0)), sing, 0.5 * L + abs(x))
        J = np.array([pt.inner(ai)[0] for ai in a])
        ha = L * np.sinc(a * L / (2.0 * math.pi))
        phase = np.cos(a * x) if U == 0.0 else np.exp(1j * a * x)
        total += np.sum(wa * ha * phase * J)
        last = np.abs(a) >= A - per
        m = 2.0 * math.pi * B * pt.F0(a[last])
        delta = np.sum(wa[last] * (J[last] - m) * (a[last] / A) ** 2) / np.sum(wa[last])
        u = side * x

        def jt(t, part):   # the tail model of J at a = side t, real or imaginary part
            v = 2.0 * math.pi * B * float(pt.F0(side * t)) + delta * (A / t) ** 2
            return v.real if part == 0 else v.imag

        # Ha(t) e^{i t u} = [sin(t (L/2 + u)) + sin(t (L/2 - u))]/t + i [cos(t (L/2 - u)) - cos(t (L/2 + u))]/t
        for part, unit in ((0, 1.0), (1, 1j)):
            acc = 0.0 + 0.0j
            for c in (0.5 * L + u, 0.5 * L - u):
                if c != 0.0:
                    acc += math.copysign(1.0, c) * integrate.quad(lambda t: jt(t, part) / t, A, np.inf,
                                                                  weight="sin", wvar=abs(c), limlst=200)[0]
            if U != 0.0:
                for c, sg in ((0.5 * L - u, 1.0), (0.5 * L + u, -1.0)):
                    if c != 0.0:
                        acc += 1j * sg * integrate.quad(lambda t: jt(t, part) / t, A, np.inf, weight="cos",
                                                        wvar=abs(c), limlst=200)[0]
                    else:
                        acc += 1j * sg * integrate.quad(lambda t: jt(t, part) / t, A, np.inf, limit=400)[0]
            total += unit * acc
    fac = 2.0 if U == 0.0 else 1.0
    return -fac * total / (4.0 * math.pi**2 * rho * g * B)


@pytest.mark.parametrize("name", ["hydroses_u0", "dutses_u0"])
def test_edge_static_limit_at_zero_speed(spectra, name):
    """omega -> 0 at U = 0: both seal lines at -1/(2 rho g) per unit pressure, the mean of the static
    depression's two sides (-1/(rho g) inside, 0 outside; the Fourier integral at a jump). Measured
    3e-5 and 7e-5 (relative)."""
    rho = CASES[name][4]
    e = cw.patch_edge_elevation(spectra[name], 1e-4) * rho * G
    print(name, e)
    np.testing.assert_allclose(e, [-0.5, -0.5], atol=1e-3)


# The independent reference is slow at U > 0 (seconds to a minute per point on two cores): a few points.
@pytest.mark.parametrize("name,omegas", [
    ("dutses_u0", [3.5, 12.0]),
    ("dutses", [3.5, 12.0]),
    ("hydroses", [0.5, 2.0]),
])
def test_edge_elevation_matches_independent_fourier_integral(spectra, name, omegas):
    """E(w) at both seal lines against the Cartesian residue integral `edge_elevation_reference` (no
    time-domain step shared): within 1.5 % of 1/(rho g) (the scale of the edge values, |E| rho g =
    0.03-1.6 at these points). Measured (x 1/(rho g)): 1.5e-4 and 6.9e-3 at U = 0; 5.3e-3, 6.8e-3 and
    1.3e-2 (DUTSES, 3.5 and 12 rad/s), 3.5e-3 and 9.8e-3 (HYDROSES, 0.5 and 2 rad/s) at U > 0."""
    L, B, U, h, rho = CASES[name]
    for w in omegas:
        e = cw.patch_edge_elevation(spectra[name], w)
        ref = np.array([edge_elevation_reference(w, x, L, B, U, h, rho) for x in (0.5 * L, -0.5 * L)])
        print(name, w, e * rho * G, ref * rho * G, np.abs(e - ref) * rho * G)
        np.testing.assert_allclose(e * rho * G, ref * rho * G, rtol=0, atol=0.015)


def test_edge_steady_value_is_the_steady_cushion_wave(spectra):
    """At w = 0, U > 0 the edge elevations are those of the steady cushion wave under a constant p_c,
    computed independently by jaxses.cushion_steady (closed-form k-integral): HYDROSES, deep water,
    within 3e-3 of 1/(rho g) (measured 1.8e-3 and 2.4e-3 with this fixture's band, 5 rad/s)."""
    from jaxses import cushion_steady as cs

    L, B, U, h, rho = CASES["hydroses"]
    e = cw.patch_edge_elevation(spectra["hydroses"], 0.0)
    steady = cs.steady_elevation(np.array([0.5 * L, -0.5 * L]), L, B, U, h, rho, G)
    print(e * rho * G, steady * rho * G)
    np.testing.assert_allclose(np.real(e) * rho * G, steady * rho * G, rtol=0, atol=3e-3)
    assert np.all(np.imag(e) == 0.0)


def test_edges_are_symmetric_at_zero_speed(spectra):
    """At U = 0 the bow and stern seal lines move alike (the sine part S_s vanishes)."""
    spec = spectra["dutses_u0"]
    assert np.max(np.abs(spec.edge_sin)) < 1e-12 * np.max(np.abs(spec.edge_cos))
    e = cw.patch_edge_elevation(spec, np.array([0.5, 3.0, 9.0]))
    np.testing.assert_allclose(e[0], e[1], rtol=1e-12)


@pytest.mark.parametrize("name", ["hydroses", "dutses"])
def test_edge_state_space_fit(spectra, name):
    """The shipped vessels' seal-line elevation states (14 pole pairs common to both lines, the shipped
    spectra and bands, 25 sqrt(g/L)): E_ss(w) within 2 % of max |E| over the band (measured 1.6 % DUTSES,
    1.5 % HYDROSES), the steady state within 0.5 % of max |E|; the volume output does not see the edge
    states and the edge outputs do not see the volume's; the run-time output water_edge_elevation at the
    steady state equals E(0) p_c and water_edge_transfer interpolates the table."""
    import jax.numpy as jnp

    case = CASES[name]
    model = cw.cached_cushion_water(*case, G)
    spec = spectra[name]                     # the reference values (a narrower band)
    assert model.edge_fit_error < 0.02
    n = model.n_volume
    assert np.all(np.asarray(model.ss_C)[n:] == 0.0) and np.all(np.asarray(model.edge_C)[:, :n] == 0.0)
    A = np.asarray(model.ss_A)
    assert np.all(np.linalg.eigvals(A).real < 0)
    p = 1234.0
    x = cw.water_steady_state(model, p)
    e0 = np.asarray(cw.water_edge_elevation(model, x, p))
    exact0 = np.asarray(model.edge_table)[:, 0].real
    scale = np.max(np.abs(np.asarray(model.edge_table)))
    np.testing.assert_allclose(e0 / p, exact0, rtol=0, atol=5e-3 * scale)
    np.testing.assert_allclose(exact0, cw.patch_edge_elevation(spec, 0.0).real, rtol=0, atol=5e-3 * scale)
    w = 0.3 * OMEGA_MAX[name]
    np.testing.assert_allclose(np.asarray(cw.water_edge_transfer(model, jnp.asarray(w))),
                               cw.patch_edge_elevation(spec, w), rtol=0, atol=1e-2 * scale)
