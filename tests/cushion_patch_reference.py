"""Test-only reference solutions for a uniform pressure patch on the free surface (NumPy/SciPy, no JAX).

Problem and conventions. Axes x forward, y port, z up. The patch is the rectangle |x| < L/2, |y| < B/2
(L the length, B the beam), moving at speed U >= 0 in +x over water of depth h (math.inf = deep), density
rho, gravity g. Complex amplitudes a(t) = Re{a_hat e^{+i w t}}, w the encounter frequency (the frame moving
with the patch). The pressure on the surface is p(x, y, t) = Re{p_hat H(x, y) e^{i w t}}, H the indicator of
the rectangle. Linear potential flow; the radiation condition is causality, w -> w - i eps, eps -> 0+.

In the moving frame a Fourier mode e^{i(a x + b y)} of the elevation, k = sqrt(a^2 + b^2), T = tanh(k h)
(T = 1 in deep water), G(k) = g k T, sigma = w - U a (the mode's frequency relative to the water), obeys

    zeta_hat(a, b) = -(p_hat / rho) Hh(a, b) k T / (G(k) - (sigma - i eps)^2),
    Hh(a, b) = 4 sin(a L/2) sin(b B/2) / (a b) = Ha(a) Hb(b),   Ha(a) = 2 sin(a L/2)/a,  Hb(b) = 2 sin(b B/2)/b,

and Parseval's theorem gives the air-volume compliance of the water [m^3/Pa]

    C_w(w) = -(1/p_hat) int_patch zeta_hat dA
           = 1/(4 pi^2 rho g) int int Hh^2 F da db,     F = G(k) / (G(k) - (w - U a - i eps)^2),

with C_w = L B / (rho g) exactly in the static limit (U = 0, w -> 0: F = 1, int int Hh^2 = 4 pi^2 L B).
With 1/(D + i 0 s) = PV 1/D - i pi s delta(D), s = sign(sigma): the modes on the dispersion curve
G(k) = sigma^2 with sigma > 0 give Im C_w < 0 and those with sigma < 0 (waves slower than the patch in its
direction of motion, the encounter frequency changed in sign) give Im C_w > 0.

Energy. The cushion's air volume grows by Delta V = Re{C_w p_hat e^{i w t}}; the mean power that the
oscillating pressure gives the water through this volume change (in the frame of the patch) is
<p dV/dt> = -(w/2) |p_hat|^2 Im C_w, so a pressure that loses energy to the water needs Im C_w < 0; this
holds at U = 0 for every w > 0. At forward speed the pressure also works through the mean added drag of the
oscillation (R_osc U; the earth-frame power is -int p (d/dt - U d/dx) zeta dA); only the sum is positive:

    P_total / |p_hat|^2 = 1/(8 pi^2 rho) int int Hh^2 k T |sigma| pi delta(G(k) - sigma^2) da db >= 0,

which is `patch_radiated_power_reference`. -(w/2) Im C_w alone is not sign-definite at U > 0 (the sigma < 0
waves contribute Im C_w > 0), and the mean added drag R_osc = (P_total - P_pressure)/U can have either sign.

Method of `patch_compliance_reference` (Cartesian, one residue variable; a direct frequency-domain
evaluation of the double integral, not via a time-domain kernel). The integrand is even in b; for a fixed a
the b-integral

    J(a) = int_{-inf}^{inf} Hb(b)^2 F(a, b) db

has the single pair of real poles b = +-b0, b0^2 = s0 = k0^2 - a^2, where k0 solves G(k0) = sigma^2 (if
s0 > 0; none if s0 < 0). Writing G(k) - sigma^2 = DG(k, k0) (b^2 - s0) / (k + k0), DG the divided difference
of G (exact, no cancellation), the b-integrand is N(b) / (b^2 - s0) with N smooth; the pole is subtracted
as N(b0) / (b^2 - s0) and integrated in closed form with the causal sign,

    int_0^X db / (b^2 - s0) = -atanh(b0/X)/b0 - i pi s / (2 b0)   (s0 > 0),   atan(X/beta)/beta  (s0 = -beta^2),

the remainder by composite Gauss-Legendre panels (no wider than half a period of Hb^2, graded geometrically
towards b = 0, a breakpoint at b0), and the part b > X as int_X^inf Hb^2 db (closed form, sine integral)
plus int_X^inf (2/b^2)(F - 1) db (X a multiple of 2 pi/B). J(a) has inverse-square-root singularities at
the a where b0 = 0 (k0 = |a|, the roots of G(|a|) = (w - U a)^2; 0, 2 or 4 of them), which the outer
a-integral removes by the substitution a = a_c +- d t^2; the outer panels are no wider than half a period of
Ha^2 and of the oscillation of Hb(b0(a))^2, graded towards the singular points and a = 0. Beyond the cut-off
|a| > A the a-integral is closed by J ~ 2 pi B F(a, 0) + Delta (A/a)^2 (Delta matched at A). Symmetries: at
U = 0 the integrand is even in a (only a > 0 is computed); at U > 0 both signs of a are computed.

Accuracy: errors of a few 1e-6 of L B/(rho g) or less, which is far inside 0.3 % of C_w also where
|C_w| is a few % of L B/(rho g). Evidence: the change of the result with `n_gauss` and `refine` (all panel
widths divided by it) and with `cutoff` (the outer cut-off A and the inner X multiplied by it; the largest
change, from the closure of the a-integral beyond A); and, in tests/test_cushion_patch_reference.py, Im C_w
against the residue integral over the wave angle in polar coordinates. Singular points beyond
a_lim = 600/min(L, B) (e.g. the root a ~ g/U^2 at very small U) are left out of the a-range; their
neighbourhood |a| > a_x/2 is dropped, an error of about 2/(pi L a_x) relative to the static value. Near
tau = U w/g = 1/4 two singular points merge and the accuracy degrades. Running time: seconds (U = 0: well
under one; U > 0: grows like B U^2 A^2/g, the number of oscillations of Hb(b0(a))^2 resolved along a).

Units: m, s, rad/s, Pa, kg/m^3; compliances m^3/Pa (3-D) and m^3/Pa per m of beam (2-D); forces N (3-D)
and N/m (2-D); elevations per unit pressure m/Pa; powers per |p_hat|^2 W/Pa^2.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate, optimize, special

_GL = {}


def _gauss_legendre(n):
    """Gauss-Legendre nodes and weights on [-1, 1] (cached)."""
    if n not in _GL:
        _GL[n] = np.polynomial.legendre.leggauss(n)
    return _GL[n]


def _panel_rule(edges, n):
    """Composite n-point Gauss-Legendre nodes and weights on the panels between consecutive `edges`."""
    x, w = _gauss_legendre(n)
    e = np.asarray(edges, dtype=float)
    mid = 0.5 * (e[1:] + e[:-1])
    half = 0.5 * (e[1:] - e[:-1])
    return (mid[:, None] + half[:, None] * x).ravel(), (half[:, None] * w).ravel()


def _ha2(a, length):
    """Ha(a)^2 = (2 sin(a L/2)/a)^2 [m^2], Ha the Fourier transform of the indicator of |x| < L/2."""
    return length**2 * np.sinc(np.asarray(a) * length / (2.0 * math.pi)) ** 2


def _hb2_of_s(s, beam):
    """Hb^2 as the entire function of s = b^2: 4 sin^2(B sqrt(s)/2)/s (s > 0), 4 sinh^2(B sqrt(-s)/2)/(-s)."""
    if s >= 0.0:
        z = 0.5 * beam * math.sqrt(s)
        return beam**2 * (np.sinc(z / math.pi)) ** 2
    z = 0.5 * beam * math.sqrt(-s)
    f = 1.0 if z < 1e-8 else math.sinh(z) / z
    return beam**2 * f * f


def _h_tail(x, length):
    """int_x^inf Ha(a)^2 da = 2/x - 2 cos(x L)/x + 2 L (pi/2 - Si(x L)) for x > 0 (0 for x = inf)."""
    if math.isinf(x):
        return 0.0
    si, _ = special.sici(x * length)
    return 2.0 / x - 2.0 * math.cos(x * length) / x + 2.0 * length * (0.5 * math.pi - si)


class Water:
    """Dispersion of water of depth h (math.inf = deep): G(k) = g k tanh(k h) [1/s^2] and helpers."""

    def __init__(self, depth, g):
        self.h = float(depth)
        self.g = float(g)
        self.deep = math.isinf(self.h)

    def G(self, k):
        k = np.asarray(k, dtype=float)
        return self.g * k if self.deep else self.g * k * np.tanh(k * self.h)

    def dG(self, k):
        """G'(k) [m/s^2]."""
        k = np.asarray(k, dtype=float)
        if self.deep:
            return self.g + 0.0 * k
        t = np.tanh(k * self.h)
        return self.g * (t + k * self.h * (1.0 - t * t))

    def divdiff(self, x, y):
        """(G(x) - G(y))/(x - y) for x, y >= 0 (G'(x) at x = y), without cancellation."""
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        if self.deep:
            return self.g + 0.0 * x
        h = self.h
        hi = np.maximum(x, y)
        lo = np.minimum(x, y)
        d = hi - lo
        eh = np.exp(-2.0 * hi * h)
        el = np.exp(-2.0 * lo * h)
        small = d * h < 1e-12
        dsafe = np.where(small, 1.0, d)
        r = np.where(small, -2.0 * h, np.expm1(-2.0 * dsafe * h) / dsafe)
        dtanh = -2.0 * el * r / ((1.0 + eh) * (1.0 + el))  # (tanh(hi h) - tanh(lo h))/(hi - lo)
        return self.g * (np.tanh(hi * h) + lo * dtanh)

    def k_of(self, sig2):
        """The wavenumber k >= 0 with G(k) = sig2 (Newton's method; 0 for sig2 = 0)."""
        s = np.asarray(sig2, dtype=float)
        x = s / self.g
        if self.deep:
            return x
        h = self.h
        xs = np.maximum(x, 1e-300)
        k = xs / np.sqrt(np.tanh(xs * h))
        for _ in range(30):
            t = np.tanh(k * h)
            f = k * t - x
            fp = t + k * h * (1.0 - t * t)
            dk = f / fp
            k = np.maximum(k - dk, 0.5 * k)
            if np.all(np.abs(dk) <= 1e-15 * k):
                break
        return np.where(x > 0.0, k, 0.0)

    def omega(self, k):
        return np.sqrt(self.G(k))

    def group(self, k):
        """d omega/dk = G'/(2 omega)."""
        k = np.asarray(k, dtype=float)
        return self.dG(k) / (2.0 * np.sqrt(self.G(k)))


def _singular_points(w, U, water):
    """The roots a of G(|a|) = (w - U a)^2 (k0 = |a|, where the real poles of the b-integrand appear or
    vanish), sorted; the trivial root a = 0 of the steady case w = 0 is left out. Each is returned with the
    sign of sigma = w - U a there."""
    om = lambda k: float(water.omega(k))  # noqa: E731
    roots = []
    if U == 0.0:
        if w > 0.0:
            k = float(water.k_of(w * w))
            roots = [-k, k]
        return roots

    def upper(f, lo):
        hi = max(2.0 * lo, 1e-6)
        while f(hi) >= 0.0:
            hi *= 2.0
            if hi > 1e300:
                raise RuntimeError("no bracket")
        return hi

    # a > 0, w - U a = omega(a), in (0, w/U)
    if w > 0.0:
        f1 = lambda a: om(a) - (w - U * a)  # noqa: E731
        roots.append(optimize.brentq(f1, 0.0, w / U, xtol=1e-15, rtol=1e-15, maxiter=500))
    # a > 0, U a - w = omega(a), beyond w/U (for w = 0 beyond the maximum of omega(a) - U a)
    f2 = lambda a: om(a) - (U * a - w)  # noqa: E731
    if w > 0.0:
        lo = w / U
    else:
        lo = _group_speed_point(U, water)
    if lo is not None and f2(lo) > 0.0:
        roots.append(optimize.brentq(f2, lo, upper(f2, lo), xtol=1e-15, rtol=1e-15, maxiter=500))
    # a < 0, kappa = -a: omega(kappa) = w + U kappa (0 or 2 roots; concave left side)
    kstar = _group_speed_point(U, water)
    if kstar is not None:
        f3 = lambda kap: om(kap) - U * kap - w  # noqa: E731
        if f3(kstar) > 0.0:
            if w > 0.0:
                roots.append(-optimize.brentq(f3, 0.0, kstar, xtol=1e-15, rtol=1e-15, maxiter=500))
            roots.append(-optimize.brentq(f3, kstar, upper(f3, kstar), xtol=1e-15, rtol=1e-15, maxiter=500))
    return sorted(roots)


def _group_speed_point(U, water):
    """The wavenumber where the group velocity equals U (None if U >= sqrt(g h))."""
    if water.deep:
        return water.g / (4.0 * U * U)
    if U >= math.sqrt(water.g * water.h):
        return None
    f = lambda k: float(water.group(k)) - U  # noqa: E731
    lo = 1e-9 / water.h
    hi = max(water.g / U**2, 1.0 / water.h)
    while f(hi) > 0.0:
        hi *= 2.0
    return optimize.brentq(f, lo, hi, xtol=1e-15, rtol=1e-14, maxiter=500)


class Patch:
    """The pieces of the Cartesian evaluation shared by the compliance and the steady elevation."""

    def __init__(self, omega, length, beam, speed, depth, g, n_gauss, refine, cutoff):
        self.w = float(omega)
        self.L = float(length)
        self.B = float(beam)
        self.U = float(speed)
        self.water = Water(depth, g)
        self.n = int(n_gauss)
        self.refine = float(refine)
        self.cutoff = float(cutoff)
        # log-spaced rule for the inner tail int_X^inf (2/b^2)(F - 1) db, b = X e^u
        self.u_nodes, self.u_weights = _panel_rule(np.arange(0.0, 40.0 + 1e-9, 0.5), self.n)

    # -- quantities along a --
    def pole(self, a):
        """sigma, k0, s0 = k0^2 - a^2, ds0/da at a."""
        sig = self.w - self.U * a
        k0 = float(self.water.k_of(sig * sig))
        s0 = k0 * k0 - a * a
        if k0 > 0.0:
            dk0 = -2.0 * self.U * sig / float(self.water.dG(k0))
        else:
            dk0 = 0.0
        return sig, k0, s0, 2.0 * k0 * dk0 - 2.0 * a

    def F0(self, a):
        """F(a, 0) = G(|a|)/(G(|a|) - (w - U a)^2) (real; for |a| beyond the singular points)."""
        a = np.asarray(a, dtype=float)
        Ga = self.water.G(np.abs(a))
        return Ga / (Ga - (self.w - self.U * a) ** 2)

    # -- the inner integral --
    def inner(self, a):
        """J(a) = int Hb^2 F(a, b) db over the whole line (complex), and the residue density
        rad = N(b0)/b0 (0 without real poles): Im J = -pi sign(sigma) rad."""
        B, water = self.B, self.water
        sig, k0, s0, _ = self.pole(a)
        sgn = 1.0 if sig >= 0.0 else -1.0
        per = 2.0 * math.pi / B
        if s0 == 0.0:
            s0 = 1e-300
        b0 = math.sqrt(s0) if s0 > 0.0 else 0.0
        beta = math.sqrt(-s0) if s0 < 0.0 else 0.0
        do_sub = s0 > -((2.0 / B) ** 2)
        if do_sub and k0 > 0.0:
            acoef = sig * sig * 2.0 * k0 / float(water.dG(k0)) * _hb2_of_s(s0, B)
        else:
            acoef = 0.0
        X = max(40.0 * per * self.cutoff, 1.5 * b0 + per)
        X = math.ceil(X / per - 1e-9) * per
        # breakpoints: uniform (half a period of Hb^2), geometric towards 0, and b0
        hstep = 0.5 * per / self.refine
        uni = np.arange(0.0, X + 0.5 * hstep, hstep)
        scales = [v for v in (abs(a), b0, beta) if v > 0.0]
        r0 = 0.25 * min(scales + [hstep]) / self.refine
        geo = r0 * 2.0 ** np.arange(0, max(1, int(math.ceil(math.log2(hstep / r0))) + 1))
        pts = np.concatenate([uni, geo[geo < hstep], [X]])
        if 0.0 < b0 < X:
            pts = pts[np.abs(pts - b0) > 1e-3 * min(hstep, b0)]
            pts = np.append(pts, b0)
        pts = np.unique(np.clip(pts, 0.0, X))
        b, wb = _panel_rule(pts, self.n)
        k = np.sqrt(a * a + b * b)
        hb2 = B**2 * np.sinc(b * B / (2.0 * math.pi)) ** 2
        num = hb2 * water.G(k) * (k + k0) / water.divdiff(k, k0)
        part = np.sum(wb * (num - acoef) / (b * b - s0))
        if acoef != 0.0:
            if s0 > 0.0:
                q = complex(-math.atanh(b0 / X) / b0, -math.pi * sgn / (2.0 * b0))
            else:
                q = (0.5 * math.pi - math.atan(beta / X)) / beta
            part = part + acoef * q
        # tail b > X: int Hb^2 db in closed form + int (2/b^2)(F - 1) db, b = X e^u
        si, _ = special.sici(X * B)
        part = part + 2.0 / X - 2.0 * math.cos(X * B) / X + 2.0 * B * (0.5 * math.pi - si)
        if sig != 0.0:
            bt = X * np.exp(self.u_nodes)
            kt = np.sqrt(a * a + bt * bt)
            dt = water.divdiff(kt, k0) * (bt * bt - s0) / (kt + k0)  # G(k) - sigma^2
            part = part + np.sum(self.u_weights * 2.0 / bt * sig * sig / dt)
        rad = acoef / b0 if (s0 > 0.0 and acoef != 0.0) else 0.0
        return 2.0 * part, rad, sgn

    # -- the outer mesh --
    def outer_rule(self, lo, hi, sing, freq):
        """Nodes and weights in a over [lo, hi]: `sing` the singular points (and 0) inside, `freq` the
        largest frequency [m] of the oscillating factor multiplying J (L for Ha^2)."""
        B = self.B
        hmax = math.pi / freq
        brk = sorted(set([lo, hi] + [c for c in sing if lo < c < hi]))
        issing = [c in sing for c in brk]
        t, wt = _gauss_legendre(self.n)
        t = 0.5 * (t + 1.0)
        wt = 0.5 * wt
        nodes, weights = [], []
        for i in range(len(brk) - 1):
            p, q = brk[i], brk[i + 1]
            seg = q - p
            d = [0.0, 0.0]
            for j, c in enumerate((p, q)):
                if not issing[i + j]:
                    continue
                dj = min(hmax, 0.25 * seg)
                if c == 0.0:
                    dj /= 8.0
                else:
                    ds0 = abs(self.pole(c)[3])
                    if ds0 > 0.0:
                        dj = min(dj, 0.5 * (math.pi / B) ** 2 / ds0)
                d[j] = dj / self.refine
                sign = 1.0 if j == 0 else -1.0
                nodes.append(c + sign * d[j] * t * t)
                weights.append(2.0 * d[j] * t * wt)
            # interior panels, marching from p + d0 to q - d1
            a = p + d[0]
            end = q - d[1]
            edges = [a]
            while a < end - 1e-14 * max(1.0, abs(end)):
                h = hmax
                sig, k0, s0, ds0 = self.pole(a)
                if s0 > 0.0 and ds0 != 0.0:
                    h = min(h, math.pi / (B * abs(ds0) / (2.0 * math.sqrt(s0))))
                if issing[i]:
                    h = min(h, 0.5 * (a - p))
                if issing[i + 1]:
                    h = min(h, 0.5 * (q - a))
                h /= self.refine
                a = min(a + h, end)
                edges.append(a)
            if len(edges) > 1:
                x, w = _panel_rule(edges, self.n)
                nodes.append(x)
                weights.append(w)
        return np.concatenate(nodes), np.concatenate(weights)

    def a_range(self):
        """Singular points kept, those left out, and the cut-off A = max(6 max|a_c| over the kept a_c with
        sigma > 0, 3 max|a_c| over those with sigma < 0, 20 pi/L, 20/B) times `cutoff`, rounded up to a
        multiple of 2 pi/L."""
        sing = _singular_points(self.w, self.U, self.water)
        a_lim = 600.0 / min(self.L, self.B)
        kept = [c for c in sing if abs(c) <= a_lim]
        dropped = [c for c in sing if abs(c) > a_lim]
        per = 2.0 * math.pi / self.L
        pos = max([abs(c) for c in kept if self.w - self.U * c > 0.0], default=0.0)
        neg = max([abs(c) for c in kept if self.w - self.U * c < 0.0], default=0.0)
        A = max(6.0 * pos, 3.0 * neg, 10.0 * per, 20.0 / self.B) * self.cutoff
        A = math.ceil(A / per - 1e-9) * per
        return kept, dropped, A


def patch_compliance_diagnostics(omega, length, beam, speed, depth=math.inf, rho=1025.0, g=9.81, *,
                                 n_gauss=8, refine=1.0, cutoff=1.0):
    """The compliance C_w [m^3/Pa] and diagnostics: a dict with C, P_total and P_pressure (mean powers per
    |p_hat|^2 [W/Pa^2]: total, and through the volume change -(w/2) Im C), tail (the part of C from
    |a| > A), A, the singular points, the number of outer nodes."""
    pt = Patch(omega, length, beam, speed, depth, g, n_gauss, refine, cutoff)
    L, B, U, w = pt.L, pt.B, pt.U, pt.w
    kept, dropped, A = pt.a_range()
    sides = [1.0] if U == 0.0 else [-1.0, 1.0]
    total = 0.0 + 0.0j
    tail_total = 0.0 + 0.0j
    ptot = 0.0
    ppress = 0.0
    n_nodes = 0
    per = 2.0 * math.pi / L
    for side in sides:
        sing = [0.0] + [c for c in kept if c * side > 0.0]
        lo, hi = (0.0, A) if side > 0 else (-A, 0.0)
        a, wa = pt.outer_rule(lo, hi, sing, L)
        n_nodes += a.size
        J = np.empty(a.size, dtype=complex)
        rad = np.empty(a.size)
        sgn = np.empty(a.size)
        for i, ai in enumerate(a):
            J[i], rad[i], sgn[i] = pt.inner(ai)
        h2 = _ha2(a, L)
        total += np.sum(wa * h2 * J)
        sigma = w - U * a
        ptot += np.sum(wa * h2 * np.abs(sigma) * rad)
        ppress += np.sum(wa * h2 * w * sgn * rad)
        # tail |a| > A: J ~ 2 pi B F(a, 0) + Delta (A/a)^2, Delta matched over the last period
        far = [abs(c) for c in dropped if c * side > 0.0]
        a_end = 0.5 * min(far) if far else math.inf
        last = np.abs(a) >= A - per
        m = 2.0 * math.pi * B * pt.F0(a[last])
        delta = np.sum(wa[last] * (J[last] - m) * (a[last] / A) ** 2) / np.sum(wa[last])
        tail = 2.0 * math.pi * B * (_h_tail(A, L) - _h_tail(a_end, L))
        # (2/a^2)(1 - cos(a L)) g(a): the plain part over e-fold pieces, the cos part by QAWF (QAWO up to
        # 1e3 A when the range is cut at a_end; beyond, it is below 4 max|g|/(L (1e3 A)^2))
        cuts = [A * math.exp(j) for j in range(int(math.log(a_end / A)) + 1)] if math.isfinite(a_end) \
            else [A * math.exp(j) for j in range(8)]
        cuts = cuts + [a_end if math.isfinite(a_end) else np.inf]
        cos_end = min(a_end, 1e3 * A) if math.isfinite(a_end) else np.inf
        for part, fun in ((1.0, lambda t: 2.0 * math.pi * B * (float(pt.F0(side * t)) - 1.0)
                           + delta.real * (A / t) ** 2),
                          (1j, lambda t: delta.imag * (A / t) ** 2)):
            g2 = lambda t, fun=fun: 2.0 * fun(t) / t**2  # noqa: E731
            for x0, x1 in zip(cuts[:-1], cuts[1:]):
                if math.isinf(x1):  # t = x0/u, u in (0, 1]
                    tail += part * integrate.quad(lambda u, x0=x0, g2=g2: g2(x0 / u) * x0 / u**2 if u > 0.0
                                                  else 0.0, 0.0, 1.0, limit=400, epsabs=1e-9 * B * L)[0]
                elif x1 > x0:
                    tail += part * integrate.quad(g2, x0, x1, limit=400, epsabs=1e-9 * B * L)[0]
            tail -= part * integrate.quad(g2, A, cos_end, weight="cos", wvar=L, limlst=200, limit=400,
                                          epsabs=1e-9 * B * L)[0]
        tail_total += tail
        total += tail
    fac = 2.0 if U == 0.0 else 1.0
    C = fac * total / (4.0 * math.pi**2 * rho * g)
    return dict(C=complex(C), tail=complex(fac * tail_total / (4.0 * math.pi**2 * rho * g)),
                P_total=fac * ptot / (8.0 * math.pi * rho * g), P_pressure=fac * ppress / (8.0 * math.pi * rho * g),
                A=A, singular=kept, dropped=dropped, n_outer=n_nodes)


def patch_compliance_reference(omega, length, beam, speed, depth=math.inf, rho=1025.0, g=9.81, *,
                               n_gauss=8, refine=1.0, cutoff=1.0) -> complex:
    """The air-volume compliance of the water under a uniform pressure patch [m^3/Pa] (module docstring):

        C_w(w) = -(1/p_hat) int_patch zeta_hat dA = 1/(4 pi^2 rho g) int int Hh^2 G/(G - (w - U a - i0)^2) da db,

    e^{+i w t}, w > 0 the encounter frequency [rad/s], patch length L and beam B [m], speed U >= 0 [m/s],
    depth h [m] (math.inf = deep), rho [kg/m^3], g [m/s^2]. C_w -> L B/(rho g) at U = 0, w -> 0; Im C_w < 0
    at U = 0. Evaluated by the Cartesian residue/principal-value method of the module docstring;
    `n_gauss` (Gauss points per panel), `refine` (panel widths divided by it) and `cutoff` (outer cut-off A
    and inner X multiplied by it) are the quadrature parameters of the convergence checks."""
    if not omega > 0.0:
        raise ValueError("omega must be > 0")
    if speed < 0.0 or length <= 0.0 or beam <= 0.0:
        raise ValueError("need speed >= 0, length > 0, beam > 0")
    return patch_compliance_diagnostics(omega, length, beam, speed, depth, rho, g, n_gauss=n_gauss, refine=refine,
                                        cutoff=cutoff)["C"]


def patch_radiated_power_reference(omega, length, beam, speed, depth=math.inf, rho=1025.0, g=9.81, *,
                                   n_gauss=8, refine=1.0, cutoff=1.0):
    """Mean powers per |p_hat|^2 [W/Pa^2] of the oscillating pressure patch (module docstring):
    (P_total, P_pressure). P_total = 1/(8 pi^2 rho) int int Hh^2 k T |w - U a| pi delta(G(k) - (w - U a)^2)
    da db >= 0 is the earth-frame power radiated into waves (the work through the volume change plus U times
    the mean added drag of the oscillation); P_pressure = -(w/2) Im C_w is the work through the volume
    change alone. Equal at U = 0. Same quadrature as `patch_compliance_reference` (the part |a| > A is not
    included in P_total)."""
    d = patch_compliance_diagnostics(omega, length, beam, speed, depth, rho, g, n_gauss=n_gauss, refine=refine,
                                     cutoff=cutoff)
    return d["P_total"], d["P_pressure"]


def strip_compliance_2d_reference(omega, length, speed, depth=math.inf, rho=1025.0, g=9.81) -> complex:
    """The 2-D compliance per unit beam of an infinitely wide patch |x| < L/2 [m^3/Pa per m]:

        C_2(w) = 1/(2 pi rho g) int Ha(a)^2 G(|a|)/(G(|a|) - (w - U a - i0)^2) da,   Ha = 2 sin(a L/2)/a,

    (C_2 = L/(rho g) at U = 0, w -> 0; the limit of C_w/B as B/L -> inf). Its real poles are the roots a_c
    of G(|a|) = (w - U a)^2; the principal value by scipy.integrate.quad with weight='cauchy' (the pole
    factored out of the denominator without cancellation), the residues -i pi sign(sigma) Ha^2 G/|D'| in
    closed form, the tail |a| > A by quad with weight='cos' (QAWF). Conventions as the module docstring;
    the roots beyond 600/L are left out (their neighbourhood |a| > a_x/2 dropped, relative error
    ~ 2/(pi L a_x))."""
    w, L, U = float(omega), float(length), float(speed)
    water = Water(depth, g)
    roots = _singular_points(w, U, water)
    a_lim = 600.0 / L
    kept = [c for c in roots if abs(c) <= a_lim]
    far_pos = [c for c in roots if c > a_lim]
    far_neg = [-c for c in roots if c < -a_lim]
    per = 2.0 * math.pi / L
    A = max(4.0 * max([abs(c) for c in kept], default=0.0), 100.0 * per)
    A = math.ceil(A / per) * per

    def F(a):
        Ga = float(water.G(abs(a)))
        return Ga / (Ga - (w - U * a) ** 2)

    def f(a):
        return float(_ha2(a, L)) * F(a)

    def dq(a, c):
        """D(a)/(a - c), D = G(|a|) - (w - U a)^2, a and c of the same sign."""
        return math.copysign(1.0, c) * float(water.divdiff(abs(a), abs(c))) + U * (2.0 * w - U * (a + c))

    opts = dict(limit=400, epsabs=1e-14 * L, epsrel=1e-11)
    brk = sorted(set([-A, 0.0, A] + kept))
    re = 0.0
    im = 0.0
    done = []
    for c in kept:
        i = brk.index(c)
        delta = 0.45 * min(c - brk[i - 1], brk[i + 1] - c)
        fc = lambda a, c=c: float(_ha2(a, L)) * float(water.G(abs(a))) / dq(a, c)  # noqa: E731
        val, _ = integrate.quad(fc, c - delta, c + delta, weight="cauchy", wvar=c, **opts)
        re += val
        done.append((c - delta, c + delta))
        dprime = dq(c, c)
        sg = 1.0 if w - U * c >= 0.0 else -1.0
        im += -math.pi * sg * float(_ha2(c, L)) * float(water.G(abs(c))) / abs(dprime)
    # the rest of [-A, A] in pieces of at most two periods of Ha^2
    cuts = sorted(set([x for x in brk if x not in kept] + [x for iv in done for x in iv]))
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        if (lo, hi) in done:
            continue
        m = max(1, int(math.ceil((hi - lo) / (2.0 * per))))
        e = np.linspace(lo, hi, m + 1)
        for x0, x1 in zip(e[:-1], e[1:]):
            re += integrate.quad(f, x0, x1, **opts)[0]
    # tails |a| > A: Ha^2 = 2 (1 - cos(a L))/a^2
    for side, far in ((1.0, far_pos), (-1.0, far_neg)):
        end = 0.5 * min(far) if far else np.inf
        g1 = lambda a, s=side: 2.0 * F(s * a) / a**2  # noqa: E731
        re += integrate.quad(g1, A, end, limit=400, epsabs=1e-14 * L, epsrel=1e-11)[0]
        re -= integrate.quad(g1, A, end, weight="cos", wvar=L, limlst=200, limit=400, epsabs=1e-14 * L)[0]
    return complex(re, im) / (2.0 * math.pi * rho * g)


def strip_wave_resistance_2d(p0, length, speed, rho=1025.0, g=9.81):
    """Steady wave resistance per unit beam of an infinitely wide patch of uniform pressure p0 [Pa], length
    L [m], speed U > 0 [m/s], deep water [N/m]: R_2 = int p0 d zeta/dx dx = 2 p0^2 (1 - cos(g L/U^2))/(rho g)
    (from the residues at a = +-k0, k0 = g/U^2, of R_2 = (p0^2/(2 rho)) int a^2 Ha^2 delta(g|a| - U^2 a^2) da)."""
    return 2.0 * p0**2 * (1.0 - math.cos(g * length / speed**2)) / (rho * g)


def patch_wave_resistance_havelock(p0, length, beam, speed, rho=1025.0, g=9.81, *, n_gauss=8, refine=1.0,
                                   cutoff=1.0):
    """Havelock's wave resistance [N] of the rectangular patch of uniform pressure p0 [Pa] (length L, beam B
    [m]) moving steadily at U > 0 [m/s] over deep water: R = int_patch p0 d zeta/dx dA (positive = drag).
    From the residue of the steady problem on the Kelvin curve k = k0 sec^2(theta), k0 = g/U^2,

        R = (p0^2 k0^3/(pi rho g)) int_0^{pi/2} sec^5(theta) Hh(k0 sec, k0 sec^2 sin)^2 dtheta
          = (16 p0^2/(pi rho g k0)) int_0^inf sin^2(k0 L s/2) sin^2(k0 B u s/2) / (u^2 s) du,

    u = tan(theta), s = sqrt(1 + u^2). Composite Gauss-Legendre panels up to u_c = 60 cutoff (no wider than
    a quarter period of either sine), the rest with sin^2 sin^2 -> 1/4: (s_c/u_c - 1)/4."""
    k0 = g / speed**2
    L, B = float(length), float(beam)
    uc = 60.0 * cutoff
    edges = [0.0]
    u = 0.0
    while u < uc:
        s = math.sqrt(1.0 + u * u)
        rate = k0 * L * u / (2.0 * s) + k0 * B * (1.0 + 2.0 * u * u) / (2.0 * s)
        h = min(0.25, 0.5 * math.pi / 2.0 / rate) / refine
        u = min(u + h, uc)
        edges.append(u)
    x, wx = _panel_rule(edges, n_gauss)
    s = np.sqrt(1.0 + x * x)
    f2 = (0.5 * k0 * B * s) ** 2 * np.sinc(0.5 * k0 * B * x * s / math.pi) ** 2  # sin^2(k0 B u s/2)/u^2
    val = np.sum(wx * np.sin(0.5 * k0 * L * s) ** 2 * f2 / s)
    val += 0.25 * (math.sqrt(1.0 + uc * uc) / uc - 1.0)
    return 16.0 * p0**2 / (math.pi * rho * g * k0) * val


def patch_steady_elevation_reference(x, length, beam, speed, rho=1025.0, g=9.81, *, n_gauss=8, refine=1.0,
                                     cutoff=1.0):
    """Steady (w = 0, U > 0, deep water) free-surface elevation per unit pressure [m/Pa], averaged over the
    beam |y| < B/2, at longitudinal positions x [m] (scalar or array; x forward, patch centre at 0):

        zeta_bar(x)/p0 = -(1/(4 pi^2 rho g B)) int Ha(a) e^{i a x} J0(a) da,
        J0(a) = int Hb(b)^2 g k/(g k - U^2 a^2 - 2 i 0 U a) db,

    (-1/(rho g) under the patch as U -> 0). J0 is the inner integral of `patch_compliance_reference` at
    w = 0 (J0(-a) = conj J0(a), so twice the real part of the a > 0 half); the a-panels resolve e^{i a x};
    the part a > A by J0 ~ 2 pi B g/(g - U^2 a) + Delta (A/a)^2 with scipy's QAWF. Consistency:
    R = p0^2 B (zeta_bar(L/2) - zeta_bar(-L/2))/p0 is Havelock's resistance."""
    xs = np.atleast_1d(np.asarray(x, dtype=float))
    pt = Patch(0.0, length, beam, speed, math.inf, g, n_gauss, refine, cutoff)
    L, B = pt.L, pt.B
    kept, _, A = pt.a_range()
    sing = [0.0] + [c for c in kept if c > 0.0]
    freq = 0.5 * L + float(np.max(np.abs(xs)))
    a, wa = pt.outer_rule(0.0, A, sing, freq)
    J = np.array([pt.inner(ai)[0] for ai in a])
    ha = L * np.sinc(a * L / (2.0 * math.pi))
    val = np.real(np.sum((wa * ha * J)[None, :] * np.exp(1j * a[None, :] * xs[:, None]), axis=1))
    per = 2.0 * math.pi / L
    last = a >= A - per
    m = 2.0 * math.pi * B * pt.F0(a[last])
    delta = np.sum(wa[last] * (J[last] - m) * (a[last] / A) ** 2) / np.sum(wa[last])

    def jm(t):
        return 2.0 * math.pi * B * float(pt.F0(t)) + delta.real * (A / t) ** 2

    out = np.empty(xs.size)
    for i, xi in enumerate(xs):
        t = 0.0
        # Re{Ha e^{iax} J} = Re J (sin(a(L/2+x)) + sin(a(L/2-x)))/a - Im J (cos(a(L/2-x)) - cos(a(L/2+x)))/a
        for c in (0.5 * L + xi, 0.5 * L - xi):
            if abs(c) > 0.0:
                t += math.copysign(1.0, c) * integrate.quad(lambda s: jm(s) / s, A, np.inf, weight="sin",
                                                             wvar=abs(c), limlst=200)[0]
        im_part = lambda s: delta.imag * (A / s) ** 2 / s  # noqa: E731
        for c, sg in ((0.5 * L - xi, -1.0), (0.5 * L + xi, 1.0)):
            if abs(c) > 0.0:
                t += sg * integrate.quad(im_part, A, np.inf, weight="cos", wvar=abs(c), limlst=200)[0]
            else:
                t += sg * delta.imag / 2.0
        out[i] = val[i] + t
    res = -out / (2.0 * math.pi**2 * rho * g * B)
    return res if np.ndim(x) else float(res[0])


def patch_elevation_reference(x, omega, length, beam, speed, depth=math.inf, rho=1025.0, g=9.81, *, n_gauss=8,
                              refine=1.0, cutoff=1.0):
    """Free-surface elevation per unit pressure of the oscillating patch [m/Pa], averaged over the beam
    |y| < B/2, at longitudinal positions x [m] (scalar or array; x forward, patch centre at 0), e^{+i w t},
    w > 0 the encounter frequency, U >= 0, any depth (module docstring):

        zeta_bar(x)/p_hat = -(1/(4 pi^2 rho g B)) int Ha(a) e^{i a x} J(a) da,
        J(a) = int Hb(b)^2 F(a, b) db,  F = G(k)/(G(k) - (w - U a - i0)^2),

    J the inner integral of `patch_compliance_reference` (its a-mesh, with the panels also resolving
    e^{i a x}); the part |a| > A by J ~ 2 pi B F(a, 0) + Delta (A/a)^2 (Delta matched on each side) with
    scipy's QAWF. At U = 0 zeta_bar jumps by p_hat/(rho g) at x = +-L/2 and the value there is the mean of
    the two sides (the Fourier inversion's midpoint). Consistency: its mean over |x| < L/2 times L B is
    -C_w (`patch_compliance_reference`); w -> 0 at U > 0 joins `patch_steady_elevation_reference`
    (tests/hydro/test_cushion_patch_panel.py)."""
    xs = np.atleast_1d(np.asarray(x, dtype=float))
    if not omega > 0.0:
        raise ValueError("omega must be > 0")
    pt = Patch(omega, length, beam, speed, depth, g, n_gauss, refine, cutoff)
    L, B, U = pt.L, pt.B, pt.U
    kept, _, A = pt.a_range()
    freq = 0.5 * L + float(np.max(np.abs(xs)))
    per = 2.0 * math.pi / L
    sides = {}
    for side in (1.0, -1.0):
        if U == 0.0 and side < 0.0:
            sides[-1.0] = sides[1.0]
            continue
        sing = [0.0] + [side * c for c in kept if c * side > 0.0]
        a, wa = pt.outer_rule(0.0, A, sing, freq)          # |a|
        J = np.array([pt.inner(side * ai)[0] for ai in a])
        last = a >= A - per
        m = 2.0 * math.pi * B * pt.F0(side * a[last])
        delta = np.sum(wa[last] * (J[last] - m) * (a[last] / A) ** 2) / np.sum(wa[last])
        sides[side] = (a, wa, J, delta)
    out = np.empty(xs.size, dtype=complex)
    for i, xi in enumerate(xs):
        val = 0.0 + 0.0j
        for side, (a, wa, J, _) in sides.items():
            ha = L * np.sinc(a * L / (2.0 * math.pi))
            val += np.sum(wa * ha * J * np.exp(1j * side * a * xi))
        # tail a > A: Ha e^{+-iax} = S(a) +- i C(a), S = (sin(a c1) + sin(a c2))/a, C = (cos(a c2) - cos(a c1))/a,
        # c1 = L/2 + x, c2 = L/2 - x; J(+-a) ~ 2 pi B F0(+-a) + Delta_+- (A/a)^2
        dp, dm = sides[1.0][3], sides[-1.0][3]

        def jt(t, s, d):
            return 2.0 * math.pi * B * float(pt.F0(s * t)) + d * (A / t) ** 2

        jsum = lambda t: jt(t, 1.0, dp) + jt(t, -1.0, dm)  # noqa: E731
        jdif = lambda t: jt(t, 1.0, dp) - jt(t, -1.0, dm)  # noqa: E731
        c1, c2 = 0.5 * L + xi, 0.5 * L - xi
        tail = 0.0 + 0.0j
        for part, unit in ((np.real, 1.0), (np.imag, 1j)):
            for c in (c1, c2):                                        # S(a) (J+ + J-)
                if abs(c) > 0.0:
                    tail += unit * math.copysign(1.0, c) * integrate.quad(
                        lambda t: part(jsum(t)) / t, A, np.inf, weight="sin", wvar=abs(c), limlst=200)[0]
            for c, sg in ((c2, 1.0), (c1, -1.0)):                     # i C(a) (J+ - J-)
                f = lambda t: part(jdif(t)) / t  # noqa: E731
                if abs(c) > 0.0:
                    tail += 1j * unit * sg * integrate.quad(f, A, np.inf, weight="cos", wvar=abs(c), limlst=200)[0]
                else:
                    tail += 1j * unit * sg * integrate.quad(f, A, np.inf, limit=200)[0]
        out[i] = val + tail
    res = -out / (4.0 * math.pi**2 * rho * g * B)
    return res if np.ndim(x) else complex(res[0])
