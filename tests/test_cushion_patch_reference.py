"""Checks of the test-only reference solutions in tests/cushion_patch_reference.py against closed forms and
limits: the static limit (Parseval), U -> 0 continuity, the 2-D limit of a wide patch, the imaginary part
against the residue on the dispersion curve in polar coordinates (an independent 1-D integral over the wave
angle), the energy sign, Havelock's resistance against the 2-D closed form and against the steady elevation.
Run with -s to see the numbers."""

import math
import warnings

import numpy as np
import pytest
from scipy import integrate

import cushion_patch_reference as ref

G = 9.81
HYDROSES = dict(length=144.0, beam=26.0, speed=23.15, depth=math.inf, rho=1025.0, g=G)
DUTSES = dict(length=3.0, beam=0.525, speed=3.72, depth=2.3, rho=1000.0, g=G)


def _static(p):
    return p["length"] * p["beam"] / (p["rho"] * p["g"])


def _hh2(a, b, L, B):
    return (L * np.sinc(a * L / (2 * np.pi))) ** 2 * (B * np.sinc(b * B / (2 * np.pi))) ** 2


def _imag_polar(w, L, B, U, depth=math.inf, rho=1025.0, g=G):
    """Im C_w from the residues on the dispersion curve G(k) = (w - U k cos(theta))^2, as an integral over
    the wave angle: Im C_w = -(1/(4 pi rho g)) int_0^{2 pi} sum_j k G(k) sign(sigma) Hh^2 / |D'(k)| dtheta,
    D(k) = G(k) - (w - U k cos)^2, at the roots k_j: at U = 0 k0 (any depth); at U > 0 (deep water) the
    positive roots q = sqrt(k) of U c q^2 + sqrt(g) q - w = 0 (sigma > 0) and U c q^2 - sqrt(g) q - w = 0
    (sigma < 0), c = cos(theta)."""
    water = ref.Water(depth, g)
    assert U == 0.0 or water.deep
    sg = math.sqrt(g)
    k_cap = 4000.0 / min(L, B)

    def roots(c):
        if U == 0.0:
            return [float(water.k_of(w * w))]
        uc = U * c
        disc = g + 4.0 * uc * w
        if disc < 0.0 or uc == 0.0:
            return [w * w / g] if uc == 0.0 else []
        sq = math.sqrt(disc)
        qs = [(-sg + sq) / (2 * uc), (-sg - sq) / (2 * uc), (sg + sq) / (2 * uc), (sg - sq) / (2 * uc)]
        # roots k > k_cap (theta near pi/2, k ~ g/(U cos)^2, Hh^2 ~ 16 U^8 cos^6/g^4) are left out
        return [q * q for q in qs if q > 0.0 and q * q < k_cap]

    def integrand(th):
        c, s = math.cos(th), math.sin(th)
        tot = 0.0
        for k in roots(c):
            sig = w - U * k * c
            dprime = float(water.dG(k)) + 2.0 * U * c * sig
            tot += k * float(water.G(k)) * math.copysign(1.0, sig) * _hh2(k * c, k * s, L, B) / abs(dprime)
        return tot

    edges = np.linspace(0.0, math.pi, 241)
    if U > 0.0:  # where the root k ~ g/(U cos)^2 crosses k_cap, and the critical angle of tau > 1/4
        cc = math.sqrt(g / k_cap) / U
        edges = np.append(edges, [math.acos(cc), math.acos(-cc)] if cc < 1.0 else [])
        if 4.0 * U * w > g:
            edges = np.append(edges, math.acos(-g / (4.0 * U * w)))
    edges = np.unique(edges)
    with warnings.catch_warnings():  # quad's round-off notices at the critical angle's 1/sqrt singularity
        warnings.simplefilter("ignore", integrate.IntegrationWarning)
        val = sum(integrate.quad(integrand, a, b, limit=200, epsabs=1e-14)[0] for a, b in zip(edges[:-1], edges[1:]))
    return -2.0 * val / (4.0 * math.pi * rho * g)  # even in theta


@pytest.mark.parametrize("case", ["HYDROSES", "DUTSES"])
def test_static_limit(case):
    """U = 0, w -> 0: C_w = L B/(rho g) (Parseval), deep (HYDROSES) and finite depth (DUTSES); the strip
    likewise gives L/(rho g)."""
    p = dict(HYDROSES if case == "HYDROSES" else DUTSES, speed=0.0)
    w = 1e-3 * math.sqrt(G / p["length"])
    c = ref.patch_compliance_reference(w, **p)
    c2 = ref.strip_compliance_2d_reference(w, p["length"], 0.0, p["depth"], p["rho"], G)
    r, r2 = c / _static(p), c2 / (p["length"] / (p["rho"] * G))
    print(f"\n{case} static: C_w/(LB/rho g) = {r:.8f}, strip C_2/(L/rho g) = {r2:.8f}")
    assert abs(r - 1.0) < 5e-3
    assert abs(r2 - 1.0) < 5e-3


@pytest.mark.parametrize("case,w", [("HYDROSES", 1.0), ("DUTSES", 8.0)])
def test_speed_continuity(case, w):
    """U = 1e-3 m/s against U = 0: the forward-speed branch (4 singular points, two of them far out and
    left out) joins the U = 0 branch."""
    p = dict(HYDROSES if case == "HYDROSES" else DUTSES)
    c0 = ref.patch_compliance_reference(w, **dict(p, speed=0.0))
    c1 = ref.patch_compliance_reference(w, **dict(p, speed=1e-3))
    print(f"\n{case} w={w}: C(U=0)/st = {c0 / _static(p):.6f}, C(U=1e-3)/st = {c1 / _static(p):.6f}")
    assert abs(c1 - c0) < 1e-2 * abs(c0)


@pytest.mark.parametrize("w,depth", [(1.0, math.inf), (2.5, math.inf), (1.5, 5.0)])
def test_wide_patch_2d_limit(w, depth):
    """C_w/B -> C_2 as B/L grows (U = 0, L = 10 m): within 1 % of L/(rho g) at B/L = 80, and closer than at
    B/L = 10 (the side edges' correction falls off like L/B, with an interference ripple in k0 B)."""
    L, rho = 10.0, 1025.0
    st = L / (rho * G)
    c2 = ref.strip_compliance_2d_reference(w, L, 0.0, depth, rho, G)
    err = {}
    for bl in (10, 80):
        c3 = ref.patch_compliance_reference(w, L, bl * L, 0.0, depth, rho, G) / (bl * L)
        err[bl] = abs(c3 - c2) / st
        print(f"\nw={w} h={depth}: B/L={bl}: C_w/B/st = {c3 / st:.5f}, C_2/st = {c2 / st:.5f}, "
              f"|diff|/st = {err[bl]:.5f}")
    assert err[80] < 1e-2
    assert err[80] < err[10]


@pytest.mark.parametrize("w,U,depth", [(0.6, 0.0, math.inf), (3.0, 0.0, math.inf), (0.6, 23.15, math.inf),
                                       (3.0, 23.15, math.inf), (0.08, 23.15, math.inf)])
def test_imag_part_against_polar_residue(w, U, depth):
    """Im C_w of the Cartesian method against the residue integral over the wave angle (tau = U w/g above
    and below 1/4 at forward speed; the HYDROSES patch)."""
    L, B = 144.0, 26.0
    st = L * B / (1025.0 * G)
    c = ref.patch_compliance_reference(w, L, B, U, depth)
    ip = _imag_polar(w, L, B, U, depth)
    print(f"\nw={w} U={U}: Im C/st = {c.imag / st:.8f}, polar residue = {ip / st:.8f}")
    assert abs(c.imag - ip) < 2e-4 * abs(ip) + 1e-6 * st


def test_imag_part_finite_depth_polar():
    """Same at finite depth, U = 0 (DUTSES patch)."""
    p = dict(DUTSES, speed=0.0)
    for w in (3.0, 12.0):
        c = ref.patch_compliance_reference(w, **p)
        ip = _imag_polar(w, p["length"], p["beam"], 0.0, p["depth"], p["rho"])
        print(f"\nDUTSES U=0 w={w}: Im C/st = {c.imag / _static(p):.8f}, polar = {ip / _static(p):.8f}")
        assert abs(c.imag - ip) < 2e-4 * abs(ip)


def test_energy_sign():
    """e^{+i w t}: the mean power given to the water through the volume change is -(w/2)|p|^2 Im C_w, so
    Im C_w < 0 at U = 0 (all w); at forward speed the radiated power P_total (volume-change work plus U
    times the mean added drag) is > 0 and -(w/2) Im C_w is its part through the volume change."""
    for p in (HYDROSES, DUTSES):
        for w in (0.6, 3.0) if p is HYDROSES else (5.0, 18.0):
            d = ref.patch_compliance_diagnostics(w, **dict(p, speed=0.0))
            c, pt, pp = d["C"], d["P_total"], d["P_pressure"]
            print(f"\nU=0 w={w}: Im C/st = {c.imag / _static(p):.6f}, P_total = {pt:.4e}, "
                  f"-(w/2)Im C = {-0.5 * w * c.imag:.4e}")
            assert c.imag < 0.0
            assert abs(pt - (-0.5 * w * c.imag)) < 1e-6 * pt
            assert abs(pp - pt) < 1e-6 * pt
    for w in (0.6, 3.0):
        d = ref.patch_compliance_diagnostics(w, **HYDROSES)
        pt, pp = d["P_total"], d["P_pressure"]
        print(f"\nHYDROSES U=23.15 w={w}: P_total = {pt:.4e} W/Pa^2, -(w/2) Im C = {pp:.4e} "
              f"(= {-0.5 * w * d['C'].imag:.4e})")
        assert pt > 0.0
        assert abs(pp - (-0.5 * w * d["C"].imag)) < 1e-3 * pt


def test_havelock_wide_patch_2d_limit():
    """Havelock's R/B for a wide patch against the 2-D closed form 2 p0^2 (1 - cos(g L/U^2))/(rho g)
    (k0 L = pi, L = 10 m), within 2 % at B/L = 50."""
    L, rho, p0 = 10.0, 1025.0, 1000.0
    U = math.sqrt(G * L / math.pi)
    r2 = ref.strip_wave_resistance_2d(p0, L, U, rho, G)
    for bl in (10, 50):
        r3 = ref.patch_wave_resistance_havelock(p0, L, bl * L, U, rho, G) / (bl * L)
        print(f"\nB/L={bl}: R/B = {r3:.4f} N/m, 2-D closed form = {r2:.4f} N/m, ratio {r3 / r2:.5f}")
    assert abs(r3 / r2 - 1.0) < 2e-2


def test_havelock_convergence_and_elevation():
    """Havelock's R (HYDROSES patch, p0 = 1 kPa) is converged in its quadrature and equals
    p0 B (zeta_bar(L/2) - zeta_bar(-L/2)), the steady elevation of the Cartesian method (R = int p0 zeta_x)."""
    p0 = 1000.0
    args = (p0, 144.0, 26.0, 23.15, 1025.0, G)
    r = ref.patch_wave_resistance_havelock(*args)
    r_fine = ref.patch_wave_resistance_havelock(*args, n_gauss=12, refine=2.0, cutoff=2.0)
    z = ref.patch_steady_elevation_reference(np.array([72.0, -72.0]), 144.0, 26.0, 23.15, 1025.0, G)
    r_el = p0**2 * 26.0 * (z[0] - z[1])
    print(f"\nHYDROSES steady: R = {r:.3f} N (fine {r_fine:.3f}), from elevation {r_el:.3f} N; "
          f"zeta_bar(+-L/2) = {z * p0} m at p0 = 1 kPa")
    assert abs(r_fine / r - 1.0) < 1e-5
    assert abs(r_el / r - 1.0) < 5e-3
