"""The steady cushion wave: the free surface under the mean cushion pressure at speed (docs/design.md 3.2.2).

Problem (the conventions of `jaxses.cushion_water`). A uniform pressure p0 [Pa] on the patch |x| < L/2,
|y| < B/2 (x forward, patch centre at 0, length L and beam B [m]) moves steadily at U > 0 [m/s] in +x over
deep water of density rho [kg/m^3] (gravity g [m/s^2]). Linear potential flow, steady Kelvin free-surface
condition, radiation condition (waves behind: Rayleigh's -i0). A Fourier mode k = (a, b), k = |k|, of the
elevation in the frame of the patch obeys

    zeta_hat(a, b) = -(p0/rho) Hh(a, b) k / (g k - U^2 a^2 - i0 sgn a),
    Hh = Ha(a) Hb(b),   Ha(a) = 2 sin(a L/2)/a,   Hb(b) = 2 sin(b B/2)/b,

so the beam-averaged elevation zeta_bar(x) = (1/B) int_{-B/2}^{B/2} zeta dy is

    zeta_bar(x)/p0 = -(1/(4 pi^2 rho B)) int int Ha Hb^2 e^{i a x} k/(g k - U^2 a^2 - i0 sgn a) da db   [m/Pa]

(-1/(rho g) times the indicator of the patch at U = 0). For U > 0 zeta_bar is continuous everywhere; its
slope is log-singular (infinite) at the edges x = +-L/2, where the local flow is that of a 2-D pressure step
(its own contribution there is +1/(2 rho g) at the bow edge, -1/(2 rho g) at the stern edge, for any U, so
the edge values do not tend to the mean of the hydrostatic jump as U -> 0; the waves under the patch keep an
amplitude of order p0/(rho g) while their length 2 pi U^2/g goes to 0: zeta_bar -> -p0/(rho g) under the
patch only in the mean over a wavelength). The wave resistance, the x-force of the pressure on the sloping
water (positive = drag),

    R = int_patch p0 d zeta/dx dA = p0 int_{-B/2}^{B/2} (zeta(L/2, y) - zeta(-L/2, y)) dy
      = p0^2 B (zeta_bar(L/2) - zeta_bar(-L/2))/p0                                              [N],

equals Havelock's integral (p0^2/(4 pi rho)) int int Hh^2 |a| k delta(g k - U^2 a^2) da db.

Method (polar coordinates, the k-integral in closed form). With a = k cos(t), b = k sin(t), c = cos t,
s = sin t, the part a < 0 is the complex conjugate and the integrand is even in b, so

    zeta_bar(x)/p0 = -(1/(pi^2 rho B)) Re int_0^{pi/2} I(t) dt,
    I(t) = int_0^inf k Ha Hb^2 e^{i a x} / (g - U^2 c^2 k - i0) dk.

The numerator is a sum of six exponentials, k Ha Hb^2 e^{iax} = sum_j alpha_j e^{i k q_j} / (i c s^2 k^2),
q_j = (x + sigma L/2) c + m B s, alpha_j = sigma w_m (sigma = +-1; m = 0, +1, -1 with w = 2, -1, -1), whose
sum vanishes to third order at k = 0; with kappa = k0 sec^2 t (k0 = g/U^2, the Kelvin pole) and
1/(k^2 (kappa - k)) = 1/(kappa k^2) + 1/(kappa^2 k) + 1/(kappa^2 (kappa - k)), each k-integral is elementary:

    I(t) = (1/(i g c s^2)) sum_j alpha_j A2(q_j) + (U^2 c/(i g^2 s^2)) sum_j alpha_j K(q_j),
    A2(q) = -(pi/2)|q| - i q log|q|,
    K(q)  = -log|q| + i (pi/2) sgn q + e^{i kappa q} [Ci(z) - i sgn(q) (pi/2 + Si(z)) + i pi],   z = kappa |q|,

(A2, and the 1/k part of K, up to terms a + b q that cancel in the sums; K(0) = gamma + log kappa + i pi, K is
continuous). K = K_loc + 2 pi i H(-q) e^{i kappa q}: the last term is the Kelvin wave (behind each edge), K_loc
= -log|q| + i (pi/2) sgn q - e^{i kappa q} E1(i kappa q) is non-oscillatory for z >> 1. The t-integral
(in u = tan t) is done by 8-point Gauss-Legendre panels: breakpoints at the angles where a q_j vanishes
(graded geometrically towards them and towards t = 0), each panel spanning at most pi/2 of the fastest
Kelvin phase kappa q_j up to u_c; beyond u_c the fast (m = +-1) wave terms, beyond u_max all wave terms are
left out (their remainder is bounded by `tol` of 1/(rho g): u_c from 2/(pi (k0 B)^2 u_c^4) <= tol, u_max
from 2/(pi k0 B u_max^2) <= tol) and the rest of the angles up to pi/2 (a log singularity) by panels graded
towards t = pi/2. The slope is the same with A2' = -(pi/2) sgn q - i log|q| and K' = i kappa C(q),
C = K - (-log|q| + i (pi/2) sgn q).

Accuracy and speed: tests/test_cushion_steady.py (against the independent Cartesian reference and Havelock's
integral of tests/cushion_patch_reference.py, the 2-D strip limit, U -> 0, and the compliance of
jaxses.cushion_water at omega = 0). Deep water only: a finite depth raises ValueError.

Units: m, s, m/s, Pa, kg/m^3, N; elevations per unit pressure m/Pa; slopes per unit pressure 1/Pa.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import special

from .cushion_water import check_patch

_GL_X, _GL_W = np.polynomial.legendre.leggauss(8)
_EULER = 0.5772156649015329


def _check(length, beam, speed, depth, rho, g):
    check_patch(length, beam, speed, depth, rho, g, where="steady cushion wave")
    if not math.isinf(depth):
        raise ValueError(f"steady cushion wave: depth must be inf (deep water only), got {depth!r}")


def _positions(x):
    xs = np.asarray(x, dtype=float)
    if not np.all(np.isfinite(xs)):
        raise ValueError("steady cushion wave: x must be finite [m]")
    return xs


def _rule(a, b, n):
    """Gauss-Legendre nodes and weights on [a, b] split into n equal panels."""
    e = np.linspace(a, b, n + 1)
    mid, half = 0.5 * (e[1:] + e[:-1]), 0.5 * (e[1:] - e[:-1])
    return (mid[:, None] + half[:, None] * _GL_X).ravel(), (half[:, None] * _GL_W).ravel()


def _graded(points, lo, hi, ratio=0.15, depth=12):
    """Breakpoints in [lo, hi] graded geometrically towards each of `points` (and towards lo)."""
    pts = sorted({lo, hi, *[p for p in points if lo < p < hi]})
    out = list(pts)
    for p0, p1 in zip(pts[:-1], pts[1:]):
        d = 0.5 * (p1 - p0)
        out += [p0 + d * ratio**n for n in range(1, depth)] + [p1 - d * ratio**n for n in range(1, depth)]
    return np.unique(np.clip(out, lo, hi))


def _phase_split(edges, phase, step):
    """Split each panel [e0, e1] so that each piece spans at most `step` of the monotone `phase`(u)."""
    out = [edges[:1]]
    for e0, e1 in zip(edges[:-1], edges[1:]):
        n = int(math.ceil((phase(e1) - phase(e0)) / step))
        if n <= 1:
            out.append([e1])
            continue
        uu = np.linspace(e0, e1, 64 * n + 1)
        ph = phase(uu)
        targets = np.linspace(ph[0], ph[-1], n + 1)
        out.append(np.interp(targets[1:], ph, uu))
    return np.concatenate(out)


def _nodes(x, L, B, k0, tol):
    """Angle nodes for position x: arrays c, s, weights (in t), and the wave mode of each node
    (2: all Kelvin wave terms, 1: the m = 0 ones only, 0: none)."""
    X = abs(x) + 0.5 * L
    sing = [abs(x + sg * 0.5 * L) / B for sg in (1.0, -1.0)]          # u where a q_j (m = +-1) vanishes
    u_c = max(10.0, (2.0 / (math.pi * (k0 * B) ** 2 * tol)) ** 0.25, 1.1 * X / B + 1.0)
    u_max = max(2.0 * u_c, math.sqrt(2.0 / (math.pi * k0 * B * tol)))
    scale = min([v for v in sing if v > 0] + [1.0])
    # [0, u_c]: every term resolved; phase bound k0 [X (s - 1) + B u s], s = sqrt(1 + u^2)
    e1 = _graded(sing + [1e-300], 0.0, u_c, depth=14)
    e1 = e1[(e1 == 0) | (e1 > 1e-4 * scale)]
    e1 = _phase_split(e1, lambda u: k0 * (X * (np.sqrt(1 + u * u) - 1) + B * u * np.sqrt(1 + u * u)), 0.5 * math.pi)
    # [u_c, u_max]: m = 0 wave terms; phase bound k0 X s; panels no longer than u/2
    e2 = np.geomspace(u_c, u_max, int(math.ceil(math.log(u_max / u_c) / math.log(1.5))) + 1)
    e2 = _phase_split(e2, lambda u: k0 * X * np.sqrt(1 + u * u), 0.5 * math.pi)
    out_u, out_w, mode = [], [], []
    for edges, md in ((e1, 2), (e2, 1)):
        mid, half = 0.5 * (edges[1:] + edges[:-1]), 0.5 * (edges[1:] - edges[:-1])
        u = (mid[:, None] + half[:, None] * _GL_X).ravel()
        w = (half[:, None] * _GL_W).ravel() / (1.0 + u * u)
        out_u.append(u), out_w.append(w), mode.append(np.full(u.size, md))
    u = np.concatenate(out_u)
    c, s = 1.0 / np.sqrt(1.0 + u * u), u / np.sqrt(1.0 + u * u)
    # t in (atan u_max, pi/2): tau = pi/2 - t graded towards 0
    tau_c = math.atan(1.0 / u_max)
    e3 = np.concatenate([[0.0], tau_c * 0.2 ** np.arange(40, -1, -1)])
    mid, half = 0.5 * (e3[1:] + e3[:-1]), 0.5 * (e3[1:] - e3[:-1])
    tau = (mid[:, None] + half[:, None] * _GL_X).ravel()
    w3 = (half[:, None] * _GL_W).ravel()
    c = np.concatenate([c, np.sin(tau)])
    s = np.concatenate([s, np.cos(tau)])
    w = np.concatenate(out_w + [w3])
    return c, s, w, np.concatenate(mode + [np.zeros(tau.size, int)])


def _terms(q, kappa, wave, slope):
    """A2 and K (or their q-derivatives A2' and K' for slope) at q (arrays), the Kelvin wave term where wave."""
    aq = np.abs(q)
    zero = aq == 0.0
    lq = np.log(np.where(zero, 1.0, aq))
    sg = np.sign(q)
    z = kappa * np.where(zero, 1.0, aq)
    si, ci = special.sici(z)
    ph = np.exp(1j * kappa * q)
    loc = np.where(zero, 0.0, ph * (ci - 1j * sg * (si - 0.5 * math.pi)))   # -e^{i kappa q} E1(i kappa q)
    wav = np.where(wave & (q < 0.0), 2j * math.pi * ph, 0.0)
    if slope:
        a2 = -0.5 * math.pi * sg - 1j * lq
        k = 1j * kappa * (loc + wav)                                # K' = i kappa C, C = K - A1
        return a2, k
    a2 = -0.5 * math.pi * aq - 1j * q * lq
    k = -lq + 0.5j * math.pi * sg + loc + wav
    k = np.where(zero, _EULER + np.log(kappa) + 1j * math.pi, k)
    return a2, k


def _integral(x, L, B, U, rho, g, slope, tol):
    k0 = g / U**2
    c, s, w, mode = _nodes(x, L, B, k0, tol)
    kappa = k0 / (c * c)
    sum_a2 = np.zeros(c.size, complex)
    sum_k = np.zeros(c.size, complex)
    for sigma in (1.0, -1.0):
        for m, wm in ((0, 2.0), (1, -1.0), (-1, -1.0)):
            q = (x + sigma * 0.5 * L) * c + m * B * s
            a2, k = _terms(q, kappa, (mode == 2) | ((mode == 1) & (m == 0)), slope)
            f = c if slope else 1.0
            sum_a2 += sigma * wm * f * a2
            sum_k += sigma * wm * f * k
    inner = sum_a2 / (1j * g * c * s * s) + U**2 * c * sum_k / (1j * g * g * s * s)
    return -float(np.sum(w * inner.real)) / (math.pi**2 * rho * B)


def steady_elevation(x, length, beam, speed, depth=math.inf, rho=1025.0, g=9.81, *, tol=1e-6):
    """Beam-averaged steady elevation per unit cushion pressure zeta_bar(x)/p0 [m/Pa] at positions x [m]
    (array or scalar; x forward, patch centre at 0) of the patch L x B [m] at speed U [m/s] over deep water
    (module docstring; continuous at the edges x = +-L/2 for U > 0). U = 0 gives the hydrostatic
    -1/(rho g) under the patch, 0 outside and the mean -1/(2 rho g) at the edges. `tol`: the bound on the
    left-out Kelvin-wave tails, as a fraction of 1/(rho g). Checked by tests/test_cushion_steady.py."""
    xs = _positions(x)
    L, B, U, depth, rho, g = (float(v) for v in (length, beam, speed, depth, rho, g))
    _check(L, B, U, depth, rho, g)
    if U == 0.0:
        inside = np.where(np.abs(xs) < 0.5 * L, 1.0, np.where(np.abs(xs) == 0.5 * L, 0.5, 0.0))
        out = -inside / (rho * g)
    else:
        out = np.array([_integral(xi, L, B, U, rho, g, False, tol) for xi in xs.ravel()]).reshape(xs.shape)
    return out if np.ndim(x) else float(out)


def steady_slope(x, length, beam, speed, depth=math.inf, rho=1025.0, g=9.81, *, tol=1e-6):
    """Slope of the beam-averaged steady elevation per unit pressure d zeta_bar/dx / p0 [1/Pa] at x [m]
    away from the edges (module docstring; the slope is log-singular, i.e. infinite, at x = +-L/2, where a
    ValueError is raised; within 1e-9 L of an edge too). U > 0. Checked by tests/test_cushion_steady.py."""
    xs = _positions(x)
    L, B, U, depth, rho, g = (float(v) for v in (length, beam, speed, depth, rho, g))
    _check(L, B, U, depth, rho, g)
    if U == 0.0:
        raise ValueError("steady cushion wave: speed must be > 0 m/s for the slope (at U = 0 it is a jump)")
    if np.any(np.abs(np.abs(xs) - 0.5 * L) <= 1e-9 * L):
        raise ValueError("steady cushion wave: x must not be at a patch edge x = +-L/2 (the slope is infinite there)")
    out = np.array([_integral(xi, L, B, U, rho, g, True, tol) for xi in xs.ravel()]).reshape(xs.shape)
    return out if np.ndim(x) else float(out)


def steady_wave_resistance(p0, length, beam, speed, depth=math.inf, rho=1025.0, g=9.81, *, tol=1e-6):
    """Wave resistance [N] of the patch of uniform pressure p0 [Pa] (module docstring):
    R = p0^2 B (zeta_bar(L/2) - zeta_bar(-L/2))/p0, positive = drag (0 at U = 0).
    Checked by tests/test_cushion_steady.py against Havelock's integral and the 2-D strip."""
    if not np.isfinite(p0):
        raise ValueError(f"steady cushion wave: p0 must be finite [Pa], got {p0!r}")
    L, B = float(length), float(beam)
    _check(L, B, float(speed), float(depth), float(rho), float(g))
    if float(speed) == 0.0:
        return 0.0
    ze = steady_elevation(np.array([0.5 * L, -0.5 * L]), L, B, speed, depth, rho, g, tol=tol)
    return float(p0) ** 2 * B * (ze[0] - ze[1])
