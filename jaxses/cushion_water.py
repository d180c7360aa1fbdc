"""The water under the cushion: the free surface's linear response to the cushion pressure (docs/design.md 3.2.1).

The cushion is modelled as a uniform pressure patch, the rectangle |x - x_c| < L/2, |y| < B/2 of the
cushion's length L and beam B, moving at the ship's speed U over open water of depth h (the side hulls'
blocking of the waves and the hull-cushion cross-couplings are not part of this model). Linear potential
flow, e^{+i w t}, w the encounter frequency. For p_c(t) = Re{p_hat e^{i w t}} the water surface under the
cushion moves by zeta, and the AIR volume of the cushion changes by

    Delta V(t) = Re{C(w) p_hat e^{i w t}},     C(w) = -(1/p_hat) int_patch zeta_hat dA      [m^3/Pa],

the water's compliance (C(0) = L B / (rho g) at U = 0: the static depression p_c/(rho g), the "static"
free-surface model). Its impulse response is (Cauchy-Poisson problem of each Fourier mode, k = (a, b),
|k| = k, T = tanh(k h), omega_k^2 = g k T, Hh(a, b) = 4 sin(a L/2) sin(b B/2) / (a b) the transform of the
patch):

    h(t) = 1/(4 pi^2 rho) int int Hh^2 (k T / omega_k) sin(omega_k t) cos(a U t) da db,   t > 0,

Delta V(t) = int_0^t h(tau) p_c(t - tau) dtau, i.e. C(w) = int_0^inf h(t) e^{-i w t} dt. Writing
sin(omega_k t) cos(a U t) as sin((omega_k + a U) t) summed over +-a, h is a sine transform

    h(t) = int_0^inf S(W) sin(W t) dW,     S(W) = mu(W) - mu(-W),
    mu(W) = 1/(4 pi^2 rho) int int Hh^2 (k T / omega_k) delta(W - omega_k - a U) da db,

of the Doppler-shifted spectrum S [m^3/Pa per rad/s] (S < 0 where a mode's encounter frequency changes
sign: the waves slower than the ship in their direction). Then, with the causal limit w -> w - i 0,

    C(w) = D + PV int_0^W_max S(W) W / (W^2 - w^2) dW - i (pi/2) S(w),

where D [m^3/Pa] is the quasi-static response of the modes beyond the spectrum's cut-off wavenumber k_max
(those with omega_k far above w): D = (L B - (1/(4 pi^2)) int int_{k < k_max} Hh^2 da db) / (rho g), exact
by Parseval's theorem. At U = 0, Im C < 0: the oscillating pressure does work on the water, which radiates it
away (at U > 0 only the total radiated power, with the patch's mean wave drag, is bound to be positive).

The water's beam-averaged elevation at the seal lines x = +-L/2 (bow +, stern -) per unit pressure comes
from the same modes with the weight Hh -> Ha Hb^2 e^{i a x}/B, Ha = 2 sin(a L/2)/a, Hb = 2 sin(b B/2)/b
(each mode's ship-frame impulse response is -(k T/(rho omega_k)) Hh sin(omega_k t) e^{i a U t}):

    e_+-(t) = -(1/(4 pi^2 rho B)) int int Ha Hb^2 (k T/omega_k) sin(W t +- a L/2) da db
            = int_0^inf (S_c(W) sin W t +- S_s(W) cos W t) dW,
    S_c = nu_c(W) - nu_c(-W),  S_s = nu_s(W) + nu_s(-W),
    nu_{c,s}(W) = -1/(4 pi^2 rho B) int int Ha Hb^2 (k T/omega_k) {cos, sin}(a L/2) delta(W - omega_k - a U) da db,

E_+-(w) its transform (`patch_edge_elevation`) and D_e = -(1/2 - (1/(4 pi^2 B)) int int_{k<k_max} Ha Hb^2
cos(a L/2) da db)/(rho g) the quasi-static modes beyond k_max (the whole integral is 1/2: a Fourier integral
at a jump). At U = 0 both edges are alike and E -> -1/(2 rho g) as w -> 0 (the mean of the static
depression's sides: the surface jumps by -p/(rho g) at the edge); at U > 0 the elevation is continuous and
E(0) is the steady cushion wave's (jaxses.cushion_steady).

Numerics (`patch_spectrum`): mu is built by depositing the quadrature weights of a polar grid in (k, theta)
onto a uniform grid in W (linear "cloud-in-cell" weights); the k grid is uniform in omega_k + U k, so that
one step moves any mode's encounter frequency by at most half a bin. S is taken piecewise linear on the bins,
which makes the sine transform (h) exact (`jaxses.radiation.fourier_pl`, a Filon rule) and the principal
value exact per segment (`patch_compliance`). Convergence in the grid and the cut-off, and the comparison
with an independent frequency-domain solution, are in tests/test_cushion_water.py.

Time domain (`cushion_water_model`): C(w) - D and the two E(w) - D_e are fitted by vector fitting, giving
states x' = A x + B p_c with Delta V = C x + D p_c and zeta_e = C_e x + D_e p_c (the volume's states first,
then the edges' own); the fits are checked against the spectrum over the model's frequency band. Run time
(JAX): `water_volume`, `water_edge_elevation`, `water_state_derivative`, `water_steady_state`,
`water_compliance`, `water_edge_transfer`.

Units: m, s, rad/s, Pa, kg/m^3; compliances m^3/Pa; S in m^3/Pa per (rad/s); h in m^3/(Pa s); edge
elevations E in m/Pa, S_c and S_s in m/Pa per (rad/s).
"""

from __future__ import annotations

import hashlib
import math
import warnings
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from ._files import atomic_file, user_cache_dir


class PatchSpectrum(eqx.Module):
    """The Doppler-shifted spectra of a pressure patch (module docstring): nodes W (n,) [rad/s] from 0
    with uniform spacing; the volume's S (n,) [m^3/Pa per rad/s] (piecewise linear between the nodes,
    S(0) = 0) and its quasi-static remainder D [m^3/Pa] beyond k_max; the bow edge's elevation spectra
    S_c (edge_cos) and S_s (edge_sin) (n,) [m/Pa per rad/s] and their remainder D_e (edge_remainder)
    [m/Pa] (the stern edge has the same S_c and D_e and the opposite S_s); the inputs it was made for
    (static floats)."""

    omega: np.ndarray
    density: np.ndarray
    edge_cos: np.ndarray
    edge_sin: np.ndarray
    remainder: float = eqx.field(static=True)
    edge_remainder: float = eqx.field(static=True)
    length: float = eqx.field(static=True)
    beam: float = eqx.field(static=True)
    speed: float = eqx.field(static=True)
    depth: float = eqx.field(static=True)
    rho: float = eqx.field(static=True)
    g: float = eqx.field(static=True)
    k_max: float = eqx.field(static=True)


def _omega_k(k, depth, g):
    """Wave frequency omega_k = sqrt(g k tanh(k h)) [rad/s] of wavenumber k [1/m] (tanh = 1 for h = inf)."""
    t = 1.0 if math.isinf(depth) else np.tanh(k * depth)
    return np.sqrt(g * k * t)


def _group_velocity(k, depth, g):
    """d omega_k / d k [m/s]."""
    w = _omega_k(k, depth, g)
    if math.isinf(depth):
        return 0.5 * w / k
    t = np.tanh(k * depth)
    return g * (t + k * depth * (1.0 - t * t)) / (2.0 * w)


def check_patch(length, beam, speed, depth, rho, g, where="cushion water model"):
    """ValueError, its message starting with `where`, unless the pressure patch is physical: length, beam
    [m], rho [kg/m^3] and g [m/s^2] finite and > 0, speed [m/s] finite and >= 0, depth [m] > 0 (inf: deep
    water). Shared by this module and jaxses.cushion_steady; checked by their input tests."""
    for name, value in (("length", length), ("beam", beam), ("rho", rho), ("g", g)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f"{where}: {name} must be finite and > 0, got {value!r}")
    if not (np.isfinite(speed) and speed >= 0):
        raise ValueError(f"{where}: speed must be finite and >= 0 m/s, got {speed!r}")
    if not (depth > 0):
        raise ValueError(f"{where}: depth must be > 0 m (inf for deep water), got {depth!r}")


def patch_spectrum(length, beam, speed, depth=math.inf, rho=1025.0, g=9.81, *, omega_max=None,
                   k_max=None, n_theta=None, d_omega=None) -> PatchSpectrum:
    """The spectrum S(W) and the remainder D of a uniform pressure patch L x B [m] moving at U [m/s] over
    depth h [m] (module docstring).

    Resolution (defaults scale with the patch; tau = sqrt(L/g)): `omega_max` [rad/s], the highest encounter
    frequency to be represented (default 25/tau); `k_max` [1/m], the spectrum's cut-off (default 3 k(omega_max),
    the deep-water wavenumber of omega_max times 3); `n_theta`, angles over [0, pi] (default
    max(2000, k_max (L + B))); `d_omega` [rad/s], the bin width (default 0.02/tau: the edge spectra
    oscillate in W, their error falls as d_omega^2 and is 0.7 % of 1/(rho g) at w tau = 6.6 with it).
    """
    length, beam, speed, rho, g = (float(v) for v in (length, beam, speed, rho, g))
    depth = float(depth)
    check_patch(length, beam, speed, depth, rho, g)
    tau = math.sqrt(length / g)
    omega_max = 25.0 / tau if omega_max is None else float(omega_max)
    k_max = 3.0 * omega_max**2 / g if k_max is None else float(k_max)
    n_theta = int(max(2000, math.ceil(k_max * (length + beam)))) if n_theta is None else int(n_theta)
    d_omega = 0.02 / tau if d_omega is None else float(d_omega)

    # k grid uniform in xi = omega_k + U k (midpoints), spacing d_omega / 2.
    kk = np.linspace(0.0, k_max, 20001)
    xi_k = _omega_k(kk, depth, g) + speed * kk
    d_xi = 0.5 * d_omega
    xi = np.arange(0.5 * d_xi, xi_k[-1], d_xi)
    k = np.interp(xi, xi_k, kk)
    dk = d_xi / (_group_velocity(k, depth, g) + speed)
    wk = _omega_k(k, depth, g)
    T = 1.0 if math.isinf(depth) else np.tanh(k * depth)
    weight_k = (k * T / wk) / (4.0 * np.pi**2 * rho) * k * dk      # W = Hh^2 * weight_k * dtheta
    d_theta = np.pi / n_theta
    theta = (np.arange(n_theta) + 0.5) * d_theta

    n_pos = int(math.ceil((xi[-1] + 2 * d_omega) / d_omega))
    deposit = np.zeros((3, 2 * n_pos + 2))     # volume, bow edge cos part, bow edge sin part
    h2_sum = 0.0
    edge_sum = 0.0
    for i0 in range(0, n_theta, 32):
        c = np.cos(theta[i0:i0 + 32])[:, None]
        s = np.sin(theta[i0:i0 + 32])[:, None]
        a, b = k[None, :] * c, k[None, :] * s
        ha = length * np.sinc(a * length / (2 * np.pi))
        hb2 = (beam * np.sinc(b * beam / (2 * np.pi))) ** 2
        h2 = ha**2 * hb2
        he = ha * hb2 / beam                                    # beam-averaged edge weight Ha Hb^2 / B
        h2_sum += 2.0 * d_theta * np.sum(h2 * (k * dk)[None, :])   # theta in [0, pi], twice for b < 0
        edge_sum += 2.0 * d_theta * np.sum(he * np.cos(0.5 * a * length) * (k * dk)[None, :])
        base = 2.0 * d_theta * weight_k[None, :]
        masses = (base * h2, -base * he * np.cos(0.5 * a * length), -base * he * np.sin(0.5 * a * length))
        x = (wk[None, :] + speed * a).ravel() / d_omega + n_pos
        j = np.floor(x).astype(np.int64)
        f = x - j
        for row, mass in enumerate(masses):
            mass = mass.ravel()
            deposit[row] += np.bincount(j, mass * (1.0 - f), minlength=deposit.shape[1])
            deposit[row] += np.bincount(j + 1, mass * f, minlength=deposit.shape[1])
    mu = deposit[:, :2 * n_pos + 1] / d_omega
    density = mu[0, n_pos:] - mu[0, n_pos::-1]
    edge_cos = mu[1, n_pos:] - mu[1, n_pos::-1]                # sin(W t) terms: odd in W
    edge_sin = mu[2, n_pos:] + mu[2, n_pos::-1]                # cos(W t) terms: even in W
    nodes = np.arange(n_pos + 1) * d_omega
    remainder = (length * beam - h2_sum / (4.0 * np.pi**2)) / (rho * g)
    edge_remainder = -(0.5 - edge_sum / (4.0 * np.pi**2)) / (rho * g)
    return PatchSpectrum(omega=nodes, density=density, edge_cos=edge_cos, edge_sin=edge_sin,
                         remainder=float(remainder), edge_remainder=float(edge_remainder), length=length,
                         beam=beam, speed=speed, depth=depth, rho=rho, g=g, k_max=k_max)


def _principal_values(W, S, c):
    """PV int_0^{W_max} S(W)/(W - c) dW for each c (m,) of the piecewise-linear S on the nodes W (exact
    per segment: for S = s0 + s1 (W - a) on [a, b], (s0 + s1 (c - a)) log|(b - c)/(a - c)| + s1 (b - a))."""
    a, b = W[:-1], W[1:]
    sa, sb = S[:-1], S[1:]
    slope = (sb - sa) / (b - a)
    out = np.empty(len(c))
    for i, ci in enumerate(c):
        num = sa + slope * (ci - a)
        with np.errstate(divide="ignore", invalid="ignore"):
            logs = np.log(np.abs((b - ci) / (a - ci)))
        logs = np.where(np.isfinite(logs), logs, 0.0)   # a node at the pole: its two logs cancel
        out[i] = np.sum(num * logs + slope * (b - a))
    return out


def _frequencies(omega):
    w = np.atleast_1d(np.asarray(omega, float))
    if np.any(w < 0) or np.any(~np.isfinite(w)):
        raise ValueError("omega must be finite and >= 0 rad/s")
    return w


def patch_compliance(spectrum: PatchSpectrum, omega):
    """C(w) [m^3/Pa] (complex, e^{+i w t}) at encounter frequencies omega [rad/s] >= 0 (module docstring):
    D + PV int S(W) W/(W^2 - w^2) dW - i (pi/2) S(w), with the principal value exact for piecewise-linear S
    (W/(W^2 - w^2) = (1/(W - w) + 1/(W + w))/2)."""
    W, S = np.asarray(spectrum.omega), np.asarray(spectrum.density)
    w = _frequencies(omega)
    pv = 0.5 * (_principal_values(W, S, w) + _principal_values(W, S, -w))
    out = spectrum.remainder + pv - 0.5j * np.pi * np.interp(w, W, S, right=0.0)
    return out if np.ndim(omega) else out[0]


def patch_edge_elevation(spectrum: PatchSpectrum, omega):
    """E(w) (2, m) [m/Pa] (complex, e^{+i w t}): the beam-averaged water elevation at the bow (row 0,
    x = +L/2) and stern (row 1, x = -L/2) edges of the patch per unit cushion pressure, at encounter
    frequencies omega (m,) [rad/s] >= 0 (module docstring):

        E_+-(w) = D_e + PV int S_c W/(W^2 - w^2) dW - i (pi/2) S_c(w)
                  +- [ i w PV int S_s/(W^2 - w^2) dW + (pi/2) S_s(w) ],

    the transform of e(t) = int (S_c sin W t +- S_s cos W t) dW; exact for piecewise-linear S_c, S_s
    (i w/(W^2 - w^2) = (i/2)(1/(W - w) - 1/(W + w))). At U = 0, S_s = 0 and both edges are equal; as
    w -> 0 there E -> -1/(2 rho g), the mean of the static depression's two sides. Checked by
    tests/test_cushion_water.py (the edge-elevation tests)."""
    W = np.asarray(spectrum.omega)
    Sc, Ss = np.asarray(spectrum.edge_cos), np.asarray(spectrum.edge_sin)
    w = _frequencies(omega)
    even = (spectrum.edge_remainder + 0.5 * (_principal_values(W, Sc, w) + _principal_values(W, Sc, -w))
            - 0.5j * np.pi * np.interp(w, W, Sc, right=0.0))
    odd = (0.5j * (_principal_values(W, Ss, w) - _principal_values(W, Ss, -w))
           + 0.5 * np.pi * np.interp(w, W, Ss, right=0.0))
    out = np.stack([even + odd, even - odd])
    return out if np.ndim(omega) else out[:, 0]


def patch_kernel(spectrum: PatchSpectrum, t):
    """Impulse response h(t) = int S(W) sin(W t) dW [m^3/(Pa s)] at times t [s] >= 0 (module docstring);
    exact for the piecewise-linear S. The remainder D acts instantaneously and is not part of h."""
    from .radiation import fourier_pl

    t = np.asarray(t, float)
    return fourier_pl(spectrum.omega, np.asarray(spectrum.density)[:, None], np.atleast_1d(t), "sin")[:, 0].reshape(t.shape)


class CushionWater(eqx.Module):
    """The water under the cushion in the time domain (module docstring).

    ss_A (n, n) [1/s], ss_B (n,) [1], ss_C (n,) [m^3/(Pa s)]: x' = A x + B p_c, Delta V = C x + D p_c;
    instantaneous [m^3/Pa]: D; omega_table (m,) [rad/s] and compliance_table (m,) complex [m^3/Pa]: C(w)
    from the spectrum (what the "exact" linear model uses); fit_error [-]: max |C_ss(w) - C(w)| / max |C|
    over the band. The states are two blocks: the first n_volume for the volume (ss_C is zero on the
    rest), the rest for the edge elevations: edge_C (2, n) [m/(Pa s)] and edge_instantaneous (2,) [m/Pa]
    give the beam-averaged water elevation at the bow (row 0) and stern (row 1) seal lines,
    zeta_e = edge_C x + edge_instantaneous p_c [m] (`water_edge_elevation`); edge_table (2, m) complex
    [m/Pa]: E(w) on omega_table; edge_fit_error [-]: max over both rows of max |E_ss(w) - E(w)| / max |E|
    (both rows on one scale) over the band. length, beam, speed, depth (static): the patch it was made
    for [m, m, m/s, m].
    """

    ss_A: jnp.ndarray
    ss_B: jnp.ndarray
    ss_C: jnp.ndarray
    instantaneous: jnp.ndarray
    omega_table: jnp.ndarray
    compliance_table: jnp.ndarray
    edge_C: jnp.ndarray
    edge_instantaneous: jnp.ndarray
    edge_table: jnp.ndarray
    fit_error: float = eqx.field(static=True)
    edge_fit_error: float = eqx.field(static=True)
    n_volume: int = eqx.field(static=True)
    length: float = eqx.field(static=True)
    beam: float = eqx.field(static=True)
    speed: float = eqx.field(static=True)
    depth: float = eqx.field(static=True)

    @property
    def n_states(self) -> int:
        return self.ss_A.shape[0]


def _blocks(poles):
    """Real block-diagonal A (n, n) and input B (n,) for poles p (real ones, and one of each complex pair):
    a real pole is the state x' = p x + u; a pair p = a + i b the two states
    [x1, x2]' = [[a, -b], [b, a]] [x1, x2] + [u, 0] (the realisation of jaxses.radiation.fit_state_space)."""
    sizes = [1 if p.imag == 0 else 2 for p in poles]
    n = sum(sizes)
    A, B = np.zeros((n, n)), np.zeros(n)
    i = 0
    for p, m in zip(poles, sizes):
        if m == 1:
            A[i, i] = p.real
        else:
            A[i:i + 2, i:i + 2] = [[p.real, -abs(p.imag)], [abs(p.imag), p.real]]
        B[i] = 1.0
        i += m
    return A, B


def _poles_of(A):
    """The poles of a block-diagonal realisation made by `_blocks` (real, or Im > 0 for a pair)."""
    out, i, n = [], 0, A.shape[0]
    while i < n:
        if i + 1 < n and A[i + 1, i] != 0.0:
            out.append(complex(A[i, i], abs(A[i + 1, i])))
            i += 2
        else:
            out.append(complex(A[i, i], 0.0))
            i += 1
    return np.array(out)


def _basis(poles, omega):
    """G (m, n) complex: column j is the transfer function of state j, e_j^T (i w - A)^{-1} B, of the
    `_blocks` realisation; for a pair (s - a, b) / ((s - a)^2 + b^2), s = i w."""
    s = 1j * np.asarray(omega, float)[:, None]
    cols = []
    for p in poles:
        if p.imag == 0:
            cols.append(1.0 / (s[:, 0] - p.real))
        else:
            d = (s[:, 0] - p.real) ** 2 + p.imag**2
            cols += [(s[:, 0] - p.real) / d, abs(p.imag) / d]
    return np.stack(cols, axis=1)


def state_space_compliance(A, B, C, D, omega):
    """C_ss(w) = D + C (i w I - A)^{-1} B [m^3/Pa] of a block-diagonal realisation (NumPy) at omega [rad/s]."""
    A, C = np.asarray(A, float), np.asarray(C, float)
    out = D + _basis(_poles_of(A), np.atleast_1d(np.asarray(omega, float))) @ C
    return out if np.ndim(omega) else out[0]


def _weighted_lstsq(M, rhs, wt):
    """Real x minimising |wt (M x - rhs)| for complex M (m, n), rhs (m,): least squares on the stacked
    real and imaginary parts, columns scaled to unit norm (QR)."""
    Mr = np.concatenate([(wt[:, None] * M).real, (wt[:, None] * M).imag])
    rr = np.concatenate([(wt * rhs).real, (wt * rhs).imag])
    norms = np.linalg.norm(Mr, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    q, r = np.linalg.qr(Mr / norms)
    return np.linalg.solve(r, q.T @ rr) / norms


def fit_residues(A, omega, f, weights=None):
    """The output row c (n,) minimising |weights (c (i w - A)^{-1} B - f)| over omega (m,) [rad/s] for a
    block-diagonal realisation A (n, n) of `vector_fit` (its B: ones on the first state of each block),
    the poles fixed: a further output of the same states. f (m,) complex, weights (m,) >= 0 (default 1)."""
    w = np.asarray(omega, float)
    wt = np.ones_like(w) if weights is None else np.asarray(weights, float)
    return _weighted_lstsq(_basis(_poles_of(np.asarray(A, float)), w), np.asarray(f, complex), wt)


def vector_fit(omega, f, n_pairs, *, n_iter=20, weights=None, min_rel_damping=1e-3):
    """A strictly proper real rational fit f(w) ~ C (i w - A)^{-1} B by vector fitting (Gustavsen &
    Semlyen 1999): start from n_pairs lightly damped complex pole pairs spread over (0, max omega], relocate
    the poles n_iter times as the zeros of the weighting function sigma(s) = 1 + c~ (s - A)^{-1} B of the
    linearised least-squares problem sigma f = C (s - A)^{-1} B, reflecting unstable poles and keeping
    Re p <= -min_rel_damping |p|; then the residues C by least squares with the poles fixed. omega (m,)
    [rad/s], f (m,) complex, or (r, m) for r responses of one unit fitted with common poles (all rows
    scaled by the one largest value, so each row's error counts on that common scale), weights (m,) >= 0
    (default 1). Returns (A (n, n), B (n,), C (n,) or (r, n))."""
    w = np.asarray(omega, float)
    f = np.asarray(f, complex)
    rows = np.atleast_2d(f)
    rows = rows / np.max(np.abs(rows))
    r = rows.shape[0]
    wt = np.ones_like(w) if weights is None else np.asarray(weights, float)
    top = w.max()
    poles = np.array([complex(-0.02 * b, b) for b in np.linspace(top / (2 * n_pairs), top, n_pairs)])

    for _ in range(n_iter):
        G = _basis(poles, w)
        m, n = G.shape
        M = np.zeros((r * m, (r + 1) * n), complex)
        for j in range(r):
            M[j * m:(j + 1) * m, j * n:(j + 1) * n] = G
            M[j * m:(j + 1) * m, r * n:] = -rows[j][:, None] * G
        c_sigma = _weighted_lstsq(M, rows.ravel(), np.tile(wt, r))[r * n:]
        A, B = _blocks(poles)
        z = np.linalg.eigvals(A - np.outer(B, c_sigma))
        re = -np.maximum(np.abs(z.real), min_rel_damping * np.abs(z))
        z = re + 1j * z.imag
        real = z[np.abs(z.imag) <= 1e-9 * np.abs(z)].real.astype(complex)
        poles = np.concatenate([real, z[z.imag > 1e-9 * np.abs(z)]])
    A, B = _blocks(poles)
    G = _basis(poles, w)
    C = np.stack([_weighted_lstsq(G, fj, wt) for fj in np.atleast_2d(f)])
    return A, B, (C if f.ndim == 2 else C[0])


def cushion_water_model(length, beam, speed, depth=math.inf, rho=1025.0, g=9.81, *, omega_max=None,
                        n_pairs=12, n_pairs_edge=14, spectrum: PatchSpectrum | None = None,
                        max_fit_error=0.01, max_edge_fit_error=0.02) -> CushionWater:
    """The time-domain model of the water under a cushion L x B [m] at U [m/s] over depth h [m].

    C(w) - D from the spectrum on w = 0 and 400 frequencies over (0, omega_max] (default 25/tau,
    tau = sqrt(L/g)) is fitted by `n_pairs` complex pole pairs (`vector_fit`; the w = 0 row, the steady
    state, weighted 10 times); the edge elevations E(w) - D_e of both seal lines (`patch_edge_elevation`)
    by `n_pairs_edge` further pairs common to the two (a fit on the volume's poles reproduces them to
    8-20 % only: the edges see the single waves that the volume averages out); where that edge fit misses
    `max_edge_fit_error`, it is repeated with 4 and then 8 more pairs. Each fit is compared with
    the spectrum on another 200 frequencies over the band and a UserWarning names the error when it
    exceeds `max_fit_error` (volume) or `max_edge_fit_error` (edges; fractions of the largest value).
    `spectrum`: a precomputed `patch_spectrum` (else made with this omega_max). Checked by
    tests/test_cushion_water.py (the state-space fit tests).
    """
    spec = spectrum if spectrum is not None else patch_spectrum(length, beam, speed, depth, rho, g,
                                                                omega_max=omega_max)
    tau = math.sqrt(spec.length / spec.g)
    omega_max = 25.0 / tau if omega_max is None else float(omega_max)
    D, De = spec.remainder, spec.edge_remainder
    w_fit = np.concatenate([[0.0], np.linspace(omega_max / 400, omega_max, 400)])
    weights = np.where(w_fit == 0.0, 10.0, 1.0)
    A, B, C = vector_fit(w_fit, patch_compliance(spec, w_fit) - D, n_pairs, weights=weights)
    w = np.linspace(omega_max / 200, omega_max, 200) - omega_max / 400
    w[0] = omega_max / 1000
    exact = patch_compliance(spec, w)
    err = float(np.max(np.abs(state_space_compliance(A, B, C, D, w) - exact)) / np.max(np.abs(exact)))
    exact_e = patch_edge_elevation(spec, w)
    target_e = patch_edge_elevation(spec, w_fit) - De
    for extra in (0, 4, 8):  # more edge pairs only where the first fit misses its limit
        Ae, Be, Ce = vector_fit(w_fit, target_e, n_pairs_edge + extra, weights=weights)
        fitted_e = np.stack([state_space_compliance(Ae, Be, c, De, w) for c in Ce])
        err_e = float(np.max(np.abs(fitted_e - exact_e)) / np.max(np.abs(exact_e)))
        if err_e <= max_edge_fit_error:
            break
    what = f"cushion water model (L = {spec.length:g} m, B = {spec.beam:g} m, U = {spec.speed:g} m/s)"
    for name, e, limit, knob in (("C(omega)", err, max_fit_error, "n_pairs"),
                                 ("the seal-line elevations E(omega)", err_e, max_edge_fit_error, "n_pairs_edge")):
        if e > limit:
            warnings.warn(f"{what}: the state-space fit reproduces {name} to {100 * e:.2g} % of its largest "
                          f"value only (limit {100 * limit:g} %); raise {knob}", UserWarning, stacklevel=2)
    n, ne = A.shape[0], Ae.shape[0]
    A_all = np.zeros((n + ne, n + ne))
    A_all[:n, :n], A_all[n:, n:] = A, Ae
    w_table = np.concatenate([w_fit, [omega_max * 1.5, omega_max * 2.0]])
    return CushionWater(ss_A=jnp.asarray(A_all), ss_B=jnp.asarray(np.concatenate([B, Be])),
                        ss_C=jnp.asarray(np.concatenate([C, np.zeros(ne)])),
                        instantaneous=jnp.asarray(D), omega_table=jnp.asarray(w_table),
                        compliance_table=jnp.asarray(patch_compliance(spec, w_table), dtype=jnp.complex128),
                        edge_C=jnp.asarray(np.concatenate([np.zeros((2, n)), Ce], axis=1)),
                        edge_instantaneous=jnp.asarray(np.array([De, De])),
                        edge_table=jnp.asarray(patch_edge_elevation(spec, w_table), dtype=jnp.complex128),
                        fit_error=err, edge_fit_error=err_e, n_volume=n,
                        length=spec.length, beam=spec.beam, speed=spec.speed, depth=spec.depth)


# ----------------------------------------------------------------------------------------------------
# Run time (JAX)


def water_volume(model: CushionWater, x, p_c):
    """Air-volume change Delta V = C x + D p_c [m^3] from the states x (n,) and p_c [Pa]."""
    return model.ss_C @ x + model.instantaneous * p_c


def water_state_derivative(model: CushionWater, x, p_c):
    """x' = A x + B p_c."""
    return model.ss_A @ x + model.ss_B * p_c


def water_steady_state(model: CushionWater, p_c):
    """The states at rest under a constant p_c [Pa]: x = -A^{-1} B p_c."""
    return -jnp.linalg.solve(model.ss_A, model.ss_B) * p_c


def water_edge_elevation(model: CushionWater, x, p_c):
    """The water's beam-averaged elevation at the bow and stern seal lines (2,) [m] due to the cushion
    pressure, zeta_e = edge_C x + edge_instantaneous p_c, from the states x (n,) and p_c [Pa] (at rest under
    a steady p_c: the steady cushion wave's elevation there, docs/design.md 3.2.2)."""
    return model.edge_C @ x + model.edge_instantaneous * p_c


def water_edge_transfer(model: CushionWater, omega_e):
    """E(omega_e) (2,) [m/Pa] (bow, stern) by linear interpolation of the table (clamped beyond it)."""
    re = jnp.stack([jnp.interp(omega_e, model.omega_table, jnp.real(r)) for r in model.edge_table])
    im = jnp.stack([jnp.interp(omega_e, model.omega_table, jnp.imag(r)) for r in model.edge_table])
    return re + 1j * im


def water_compliance(model: CushionWater, omega_e):
    """C(omega_e) [m^3/Pa] by linear interpolation of the table (clamped beyond its last frequency)."""
    re = jnp.interp(omega_e, model.omega_table, jnp.real(model.compliance_table))
    im = jnp.interp(omega_e, model.omega_table, jnp.imag(model.compliance_table))
    return re + 1j * im


# ----------------------------------------------------------------------------------------------------
# Cache (set-up time)

_SPECTRUM_VERSION = 2
_MEMORY_CACHE: dict = {}


def cache_dir() -> Path:
    """Where computed spectra are kept: jaxses' user cache folder (`jaxses._files.user_cache_dir`)."""
    return user_cache_dir()


SHIPPED_SPECTRA = Path(__file__).resolve().parent / "vessels" / "cushion_water"


def _spectrum_inputs(length, beam, speed, depth, rho, g, omega_max):
    """The inputs that decide a patch spectrum, as floats, with the spectrum's version."""
    return tuple(float(v) for v in (length, beam, speed, depth, rho, g)) + (
        None if omega_max is None else float(omega_max), _SPECTRUM_VERSION)


def spectrum_key(length, beam, speed, depth=math.inf, rho=1025.0, g=9.81, *, omega_max=None) -> str:
    """The cache key of a patch spectrum: a hash of its inputs (floats) and of the spectrum's version."""
    return _key(_spectrum_inputs(length, beam, speed, depth, rho, g, omega_max))


def _key(inputs) -> str:
    return hashlib.sha256(repr(inputs).encode()).hexdigest()[:20]


def _read_spectrum(path: Path, inputs) -> PatchSpectrum | None:
    try:
        with np.load(path) as z:
            # the nodes W_j = j dW (`patch_spectrum`) are stored as their step and count
            omega = z["omega"] if "omega" in z else np.arange(int(z["n_nodes"])) * float(z["d_omega"])
            return PatchSpectrum(omega=omega, density=z["density"], edge_cos=z["edge_cos"],
                                 edge_sin=z["edge_sin"], remainder=float(z["remainder"]),
                                 edge_remainder=float(z["edge_remainder"]), length=inputs[0], beam=inputs[1],
                                 speed=inputs[2], depth=inputs[3],
                                 rho=inputs[4], g=inputs[5], k_max=float(z["k_max"]))
    except (OSError, KeyError, ValueError):
        return None                          # missing or unreadable: recompute (and overwrite the cache)


def write_spectrum(spec: PatchSpectrum, path: Path) -> None:
    """Write a spectrum to `path` (.npz) atomically (jaxses._files.atomic_file)."""
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, d_omega=spec.omega[1], n_nodes=len(spec.omega), density=spec.density, edge_cos=spec.edge_cos, edge_sin=spec.edge_sin,
                 remainder=spec.remainder, edge_remainder=spec.edge_remainder, k_max=spec.k_max)


def cached_cushion_water(length, beam, speed, depth=math.inf, rho=1025.0, g=9.81, *, omega_max=None) -> CushionWater:
    """`cushion_water_model` computed once per machine, at two levels. The fitted model is kept in memory
    and on disk (`jaxses._fitted_models.cached_fit`: the fits shipped for the shipped vessels, then the user
    cache, under a hash of the inputs and of `cushion_water_model`'s defaults). The spectrum it is fitted to
    is looked up first among the spectra shipped for the shipped vessels (`SHIPPED_SPECTRA`/<key>.npz, made
    by `python -m jaxses.vessels.generate_cushion_water`), then in `cache_dir()`/cushion_water/<key>.npz,
    the key `spectrum_key` of the inputs; a new spectrum is written there atomically (a half-written file
    never stands under the key). Checked by tests/test_cushion_water.py (the cache tests) and
    tests/test_fitted_models.py."""
    from ._fitted_models import cached_fit, defaults_text

    inputs = _spectrum_inputs(length, beam, speed, depth, rho, g, omega_max)
    check_patch(*inputs[:6])

    def fit():
        key = _key(inputs)
        path = cache_dir() / "cushion_water" / f"{key}.npz"
        spec = None
        for candidate in (SHIPPED_SPECTRA / f"{key}.npz", path):
            if spec is None and candidate.is_file():
                spec = _read_spectrum(candidate, inputs)
        if spec is None:
            spec = patch_spectrum(*inputs[:6], omega_max=omega_max)
            try:
                write_spectrum(spec, path)
            except OSError:
                pass                             # a read-only cache folder: compute each time
        return cushion_water_model(*inputs[:6], omega_max=omega_max, spectrum=spec)

    text = f"{inputs!r}|{defaults_text(cushion_water_model)}"
    return cached_fit("cushion_water", text, CushionWater, fit, _MEMORY_CACHE)
