"""Radiation forces in the time domain: Cummins (1962) equation with Ogilvie (1964) relations.

docs/design.md 3.1. The linear radiation force on the hull for the dofs ("heave", "pitch") is

    F_rad(t) = -A_inf eta''(t) - B_inf eta'(t) - C_inf (eta(t) - eta_0) - int_0^t K(t - tau) eta'(tau) dtau
                                       (Cummins 1962; the restoring term C_inf appears at forward speed only)

with the retardation (memory) kernel

    K(t) = (2/pi) int_0^inf (B(w) - B_inf) cos(w t) dw                                   (Ogilvie 1964)

and, conversely,

    A(w) = A_inf - C_inf / w^2 - (1/w) int_0^inf K(t) sin(w t) dt,   B(w) = B_inf + int_0^inf K(t) cos(w t) dt.

C_inf is a radiation restoring term that only forward speed produces (eta_0: the calm-water position about
which the coefficients are linear): in a forward-speed table A(w) grows like -C_inf / w^2 at low frequency,
e.g. the slender-body pitch term of Salvesen, Tuck & Faltinsen (1970), A55 ~ U^2 A33 / w^2, i.e.
C55_inf ~ -U^2 A33 (the Munk moment). At U = 0, C_inf = 0 and B_inf = 0.

Conventions (docs/design.md 2): x forward, y to port, z up, origin on the calm water above the CG;
dof order ("heave", "pitch"); heave up positive [m], pitch bow-down positive [rad] (right-handed about +y);
omega is the encounter frequency [rad/s]; complex amplitudes a(t) = Re{a_hat exp(+i w t)}.
Units of the (2, 2) coefficient blocks, entry [i, j] = force on dof i due to motion of dof j
(i = influenced, j = radiating):
    added mass A      [kg, kg m; kg m, kg m^2]
    damping B         [kg/s, kg m/s; kg m/s, kg m^2/s]
    kernel K(t)       [kg/s^2, kg m/s^2; kg m/s^2, kg m^2/s^2]

Set-up (NumPy, not differentiated): `retardation_kernel`, `added_mass_infinity`,
`coefficients_from_kernel`, `fit_state_space`, `radiation_model_from_dataset`.
Run time (JAX; jit/vmap/grad safe): `memory_force_direct`, `push_velocity`, `memory_force_state_space`,
`radiation_force_state_space`, `radiation_impedance`,
`memory_state_derivative`, `excitation_coefficients`, `added_mass_coefficients`,
`damping_coefficients`.  Python-side input check: `check_frequency_range`.

Numerical choices (stated here once, tested in tests/test_radiation.py):

* Frequency integrals (B -> K) and time integrals (K -> A, B) are done *exactly* for a piecewise-linear
  integrand (a Filon-type rule), so the coarse frequency grid of a panel code does not alias cos(w t) at
  large t. The tabulated B(w) is first interpolated onto a fine grid: a not-a-knot cubic spline by default,
  or monotone PCHIP / linear (``interpolation=``), which do not overshoot at sharp resonances.
* Low frequencies 0 <= w < w_min (``low="power"``, default): B = B(w_min) (w/w_min)^p per entry, p fitted
  log-log on the first 3 points, clipped to [1, 8] (B -> 0 at w = 0, the zero-speed deep-water limit of a
  3-D body); held constant where B changes sign or decreases there. A(w) near w_min is sensitive to this
  (a linear ramp instead of the fitted w^3 shifts A33(0.1) by 2 % on the HYDROSES table).
  Also ``low="zero"`` (linear to 0) and ``low="constant"``.
* High-frequency tail w > w_max (``tail="power"``, default): B(w) - B_inf = (B(w_max) - B_inf) (w_max/w)^n
  per entry, n fitted by a log-log least-squares fit on the last `n_tail_fit` (5) points, clipped to
  [2, 10] (n = 3 when the entry changes sign there or is zero). It is integrated on a geometric grid up
  to 1000 w_max; the remainder beyond is < 1e-3 of the tail integral for n >= 2 and is neglected.
  ``tail="none"`` sets B - B_inf = 0 beyond w_max.
* B_inf: zero at zero forward speed (default). At forward speed, `radiation_model_from_dataset` takes
  B_inf = B(w_max), the value at the highest tabulated frequency (then the power tail is identically 0).
* A_inf (and C_inf): each tabulated frequency gives A(w) + (1/w) int K sin(w t) dt. At zero speed that is
  A_inf, and the median over the table is taken (robust to under-resolved resonances). At forward speed it is
  A_inf - C_inf / w^2, fitted per entry by weighted least squares over the table (`infinite_frequency_terms`).
  In the state space C_inf enters as two integrator states x' = v, F = C_inf x (x = eta - eta_0 when the
  run starts from the calm equilibrium); the direct convolution adds C_inf (eta - eta_0) itself.
* Truncation: K is computed on t = 0, dt, ..., t_max; an optional cosine taper over the last
  `taper` fraction of [0, t_max] brings it smoothly to 0 at t_max (default 0: plain truncation).
* State space: each K_ij is fitted by the matrix-pencil method (Hua & Sarkar 1990) as a sum of `order`
  damped complex exponentials (real ones or conjugate pairs), unstable poles reflected into the left
  half plane, residues by linear least squares on the full kernel grid; realised as real block-diagonal
  (Ar, Br, Cr) with x' = Ar x + Br v, F_mem = Cr x ~ int_0^t K(t - tau) v(tau) dtau.
"""

from __future__ import annotations

import math
import warnings

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import scipy.interpolate

__all__ = [
    "retardation_kernel",
    "added_mass_infinity",
    "infinite_frequency_terms",
    "coefficients_from_kernel",
    "fit_state_space",
    "evaluate_state_space_kernel",
    "RadiationModel",
    "radiation_model_from_dataset",
    "cached_radiation_model",
    "table_digest",
    "memory_force_direct",
    "push_velocity",
    "memory_force_state_space",
    "memory_state_derivative",
    "radiation_force_state_space",
    "radiation_impedance",
    "excitation_frequency",
    "excitation_coefficients",
    "fourier_pl",
    "added_mass_coefficients",
    "damping_coefficients",
    "check_frequency_range",
]

DOFS = ("heave", "pitch")

# ------------------------------------------------------------------------------------------------------
# Exact Fourier integrals of piecewise-linear functions (NumPy, set-up time)
# ------------------------------------------------------------------------------------------------------


def _q(x):
    """q(x) = (x cos x - sin x) / x^2, with its series near 0 (odd, q ~ -x/3)."""
    x = np.asarray(x, dtype=float)
    out = np.empty_like(x)
    small = np.abs(x) < 1e-2
    xs = x[small]
    out[small] = -xs / 3.0 + xs**3 / 30.0 - xs**5 / 840.0
    xl = x[~small]
    out[~small] = (xl * np.cos(xl) - np.sin(xl)) / xl**2
    return out


def fourier_pl(x, f, y, kind, block=256):
    """int_{x[0]}^{x[-1]} f(x) cos(y x) dx (kind="cos") or sin(y x) dx for piecewise-linear f.

    Exact for f linear between the nodes x (Filon-type rule; no aliasing for any y). Used for the
    radiation kernel transforms here and the water compliance's sine transform (jaxses.cushion_water).

    Args:
        x: (n,) increasing nodes.
        f: (n, m) values at the nodes.
        y: (p,) transform variable (>= 0).
    Returns:
        (p, m) integrals.
    """
    x = np.asarray(x, float)
    f = np.asarray(f, float)
    y = np.asarray(y, float)
    h = np.diff(x)  # (s,)
    m = 0.5 * (x[1:] + x[:-1])
    fbar = 0.5 * (f[1:] + f[:-1])  # (s, m)
    slope = (f[1:] - f[:-1]) / h[:, None]  # (s, m)
    out = np.empty((y.size, f.shape[1]))
    for start in range(0, y.size, block):
        yy = y[start : start + block, None]  # (b, 1)
        xh = yy * h[None, :] * 0.5
        sinc = np.sinc(xh / np.pi)
        q = _q(xh)
        c = np.cos(yy * m[None, :])
        s = np.sin(yy * m[None, :])
        if kind == "cos":
            w1 = h[None, :] * c * sinc
            w2 = 0.5 * h[None, :] ** 2 * s * q
        elif kind == "sin":
            w1 = h[None, :] * s * sinc
            w2 = -0.5 * h[None, :] ** 2 * c * q
        else:
            raise ValueError(f"kind must be 'cos' or 'sin', got {kind!r}")
        out[start : start + block] = w1 @ fbar + w2 @ slope
    return out


def _as_entries(arr):
    """(n, ...) -> (n, m) and the trailing shape."""
    arr = np.asarray(arr, float)
    return arr.reshape(arr.shape[0], -1), arr.shape[1:]


def _tail_exponents(omega, dB, n_fit, n_default=3.0, n_min=2.0, n_max=10.0):
    """Power-law exponents n (per entry) of dB ~ c w^-n fitted on the last n_fit points."""
    w = omega[-n_fit:]
    out = np.full(dB.shape[1], n_default)
    for j in range(dB.shape[1]):
        d = dB[-n_fit:, j]
        if np.all(d > 0) or np.all(d < 0):
            slope = np.polyfit(np.log(w), np.log(np.abs(d)), 1)[0]
            out[j] = np.clip(-slope, n_min, n_max)
    return out


def _low_exponents(omega, B, n_fit=3, p_min=1.0, p_max=8.0):
    """Exponents p (per entry) of B ~ B(w_min) (w/w_min)^p for 0 < w < w_min, from the first n_fit points;
    p = 0 (constant) where the entry changes sign or does not grow from w_min."""
    out = np.zeros(B.shape[1])
    w = omega[:n_fit]
    for j in range(B.shape[1]):
        d = B[:n_fit, j]
        if np.all(d > 0) or np.all(d < 0):
            slope = np.polyfit(np.log(w), np.log(np.abs(d)), 1)[0]
            out[j] = np.clip(slope, p_min, p_max) if slope > 0 else 0.0
    return out


def retardation_kernel(
    omega,
    damping,
    t,
    damping_inf=None,
    tail: str = "power",
    low: str = "power",
    taper: float = 0.0,
    n_tail_fit: int = 5,
    n_fine: int = 4000,
    interpolation: str = "spline",
    return_tail_exponents: bool = False,
):
    """Retardation kernel K(t) = (2/pi) int_0^inf (B(w) - B_inf) cos(w t) dw (Ogilvie 1964; docs/design.md 3.1).

    Args:
        omega: (n_w,) encounter frequencies [rad/s], > 0, increasing.
        damping: (n_w, ...) radiation damping B(w), usually (n_w, 2, 2) [kg/s, kg m/s, kg m^2/s].
        t: (n_t,) times [s], >= 0 (usually 0, dt, ..., t_max).
        damping_inf: B_inf, shape damping.shape[1:] (default 0: zero forward speed).
        tail: "power" (B - B_inf ~ c w^-n beyond w_max, n fitted on the last `n_tail_fit` points,
            clipped to [2, 10]) or "none" (B - B_inf = 0 beyond w_max). See the module docstring.
        low: extension below w_min: "power" (B = B(w_min) (w/w_min)^p, p fitted on the first 3 points,
            clipped to [1, 8]; constant if B changes sign or decreases there), "zero" (linear to B(0) = 0)
            or "constant" (B(w) = B(w_min)).
        taper: fraction of [0, t[-1]] at its end over which a half-cosine taper brings K to 0 (0: none).
        n_fine: number of points of the fine interpolation grid on [w_min, w_max] (plus the table nodes).
        interpolation: B between the tabulated frequencies: "spline" (not-a-knot cubic), "pchip"
            (monotone cubic, no overshoot at sharp resonances) or "linear".
        return_tail_exponents: also return the fitted exponents n (shape damping.shape[1:]).
    Returns:
        K: (n_t, ...) [kg/s^2, kg m/s^2, kg m^2/s^2] (and the exponents if asked).
    """
    omega = np.asarray(omega, float)
    t = np.asarray(t, float)
    if omega.ndim != 1 or omega.size < max(4, n_tail_fit) or np.any(np.diff(omega) <= 0) or omega[0] <= 0:
        raise ValueError("omega must be 1-D, positive, strictly increasing, with at least 4 (and n_tail_fit) points")
    B, shape = _as_entries(damping)
    if B.shape[0] != omega.size:
        raise ValueError(f"damping has {B.shape[0]} frequencies, omega has {omega.size}")
    if damping_inf is None:
        binf = np.zeros(B.shape[1])
    else:
        binf = np.broadcast_to(np.asarray(damping_inf, float), shape).reshape(-1)
    dB = B - binf[None, :]
    if interpolation == "linear":
        w_fine, f_fine = omega, dB
    else:
        if interpolation == "spline":
            interp = scipy.interpolate.CubicSpline(omega, dB, axis=0, bc_type="not-a-knot")
        elif interpolation == "pchip":
            interp = scipy.interpolate.PchipInterpolator(omega, dB, axis=0)
        else:
            raise ValueError(f"interpolation must be 'spline', 'pchip' or 'linear', got {interpolation!r}")
        w_fine = np.union1d(np.linspace(omega[0], omega[-1], n_fine), omega)
        f_fine = interp(w_fine)
    pieces_w = [w_fine]
    pieces_f = [f_fine]
    # Low-frequency extension [0, w_min]
    if low == "zero":
        pieces_w.insert(0, np.array([0.0]))
        pieces_f.insert(0, -binf[None, :].copy())
    elif low == "constant":
        pieces_w.insert(0, np.array([0.0]))
        pieces_f.insert(0, dB[:1].copy())
    elif low == "power":
        p_low = _low_exponents(omega, B)
        w_low = np.linspace(0.0, omega[0], 401)[:-1]
        f_low = B[0][None, :] * (w_low[:, None] / omega[0]) ** p_low[None, :] - binf[None, :]
        pieces_w.insert(0, w_low)
        pieces_f.insert(0, f_low)
    else:
        raise ValueError(f"low must be 'power', 'zero' or 'constant', got {low!r}")
    n_exp = np.full(B.shape[1], np.nan)
    if tail == "power":
        n_exp = _tail_exponents(omega, dB, n_tail_fit)
        w_tail = omega[-1] * np.geomspace(1.0, 1000.0, 1200)[1:]
        f_tail = dB[-1][None, :] * (omega[-1] / w_tail[:, None]) ** n_exp[None, :]
        pieces_w.append(w_tail)
        pieces_f.append(f_tail)
    elif tail != "none":
        raise ValueError(f"tail must be 'power' or 'none', got {tail!r}")
    w_all = np.concatenate(pieces_w)
    f_all = np.concatenate(pieces_f, axis=0)
    K = (2.0 / np.pi) * fourier_pl(w_all, f_all, t, "cos")
    if taper > 0:
        K = K * _taper_window(t, taper)[:, None]
    K = K.reshape((t.size,) + shape)
    if return_tail_exponents:
        return K, n_exp.reshape(shape)
    return K


def _taper_window(t, taper):
    t = np.asarray(t, float)
    t_max = t[-1]
    t0 = (1.0 - taper) * t_max
    win = np.ones_like(t)
    sel = t > t0
    win[sel] = 0.5 * (1.0 + np.cos(np.pi * (t[sel] - t0) / (t_max - t0)))
    return win


def coefficients_from_kernel(t, K, omega, added_mass_inf, damping_inf=None):
    """A(w), B(w) from the kernel (Ogilvie 1964; docs/design.md 3.1), K piecewise linear on t, zero beyond t[-1].

        A(w) = A_inf - (1/w) int_0^tmax K(t) sin(w t) dt,   B(w) = B_inf + int_0^tmax K(t) cos(w t) dt

    Args:
        t: (n_t,) times [s]; K: (n_t, ...) kernel [kg/s^2 ...]; omega: (n_w,) [rad/s] > 0;
        added_mass_inf: A_inf (shape K.shape[1:]) [kg ...]; damping_inf: B_inf (default 0) [kg/s ...].
    Returns:
        (A, B): (n_w, ...) each [kg ...], [kg/s ...].
    """
    Kf, shape = _as_entries(K)
    omega = np.asarray(omega, float)
    ainf = np.broadcast_to(np.asarray(added_mass_inf, float), shape).reshape(-1)
    binf = np.zeros(Kf.shape[1]) if damping_inf is None else np.broadcast_to(np.asarray(damping_inf, float), shape).reshape(-1)
    S = fourier_pl(t, Kf, omega, "sin")
    C = fourier_pl(t, Kf, omega, "cos")
    A = ainf[None, :] - S / omega[:, None]
    B = binf[None, :] + C
    return A.reshape((omega.size,) + shape), B.reshape((omega.size,) + shape)


def added_mass_infinity(omega, added_mass, t, K, weights="uniform", return_all=False):
    """Infinite-frequency added mass by Ogilvie (1964): A_inf = A(w) + (1/w) int_0^tmax K(t) sin(w t) dt.

    Each tabulated frequency gives an estimate; they are averaged (``weights="uniform"``), weighted by
    w (``"omega"``), or their median is taken (``"median"``, robust to the outliers at under-resolved
    resonances and at the ends of the table, used by `radiation_model_from_dataset`). docs/design.md 3.1.

    Args:
        omega: (n_w,) [rad/s]; added_mass: (n_w, ...) [kg ...]; t: (n_t,) [s]; K: (n_t, ...) [kg/s^2 ...].
        return_all: also return the (n_w, ...) per-frequency estimates (their spread is a consistency check).
    Returns:
        A_inf: (...) [kg, kg m, kg m^2].
    """
    omega = np.asarray(omega, float)
    Am, shape = _as_entries(added_mass)
    Kf, _ = _as_entries(K)
    S = fourier_pl(t, Kf, omega, "sin")
    est = Am + S / omega[:, None]
    if weights == "uniform":
        wts = np.ones_like(omega)
    elif weights == "omega":
        wts = omega.copy()
    elif weights != "median":
        raise ValueError(f"weights must be 'uniform', 'omega' or 'median', got {weights!r}")
    if weights == "median":
        ainf = np.median(est, axis=0)
    else:
        ainf = (wts[:, None] * est).sum(0) / wts.sum()
    ainf = ainf.reshape(shape)
    if return_all:
        return ainf, est.reshape((omega.size,) + shape)
    return ainf


def infinite_frequency_terms(omega, added_mass, t, K, return_residual=False):
    """A_inf and the forward-speed radiation restoring C_inf by least squares over the table (Ogilvie 1964
    with a restoring term; module docstring):

        A(w) + (1/w) int_0^tmax K(t) sin(w t) dt = A_inf - C_inf / w^2     for every tabulated w.

    Args: as `added_mass_infinity`. Returns (A_inf, C_inf), each (...) [kg ...], [N/m, N/rad; N, N m/rad].
    Entry (i, j) is fitted with weights 1 / sqrt(|A_ii(w) A_jj(w)|) (relative misfit); with return_residual
    also the largest weighted misfit over the table, per entry.
    """
    omega = np.asarray(omega, float)
    Am, shape = _as_entries(added_mass)
    Kf, _ = _as_entries(K)
    est = Am + fourier_pl(t, Kf, omega, "sin") / omega[:, None]
    G = np.stack([np.ones_like(omega), -1.0 / omega**2], axis=1)
    # relative weights: entry (i, j) at w weighted by 1 / sqrt(|A_ii(w) A_jj(w)|), so that the large
    # low-frequency values (~ C_inf / w^2) do not decide the fit alone
    A3 = Am.reshape((omega.size,) + (shape if len(shape) == 2 else (1, 1)))
    diag = np.abs(np.diagonal(A3, axis1=1, axis2=2)) + 1e-300      # (n_w, n) |A_ii(w)|
    coef = np.empty((2, Am.shape[1]))
    res = np.empty(Am.shape[1])
    for e in range(Am.shape[1]):
        i, j = np.unravel_index(e, A3.shape[1:])
        wt = 1.0 / np.sqrt(diag[:, i] * diag[:, j])
        coef[:, e] = np.linalg.lstsq(G * wt[:, None], est[:, e] * wt, rcond=None)[0]
        res[e] = np.max(np.abs(G @ coef[:, e] - est[:, e]) * wt)
    ainf, cinf = coef[0].reshape(shape), coef[1].reshape(shape)
    if return_residual:
        return ainf, cinf, res.reshape(shape)
    return ainf, cinf


# ------------------------------------------------------------------------------------------------------
# State-space realisation (matrix pencil), NumPy set-up
# ------------------------------------------------------------------------------------------------------


def _matrix_pencil(y, dt, order):
    """Poles p (continuous time, 1/s) of y_n ~ sum_k r_k exp(p_k n dt) by the matrix pencil method."""
    n = y.size
    L = n // 2
    Y = np.lib.stride_tricks.sliding_window_view(y, L + 1)  # (n - L, L + 1) Hankel
    _, _, Vh = np.linalg.svd(Y, full_matrices=False)
    V = Vh[:order].T  # (L + 1, order)
    V1, V2 = V[:-1], V[1:]
    z = np.linalg.eigvals(np.linalg.pinv(V1) @ V2)
    z = z.astype(complex)
    # Snap nearly-real eigenvalues to real so conjugate pairing is exact.
    z = np.where(np.abs(z.imag) < 1e-12 * np.abs(z), z.real + 0j, z)
    return np.log(z) / dt


def _pair_poles(p):
    """Keep real poles and one of each conjugate pair (Im > 0)."""
    real = p[np.abs(p.imag) < 1e-9 * np.maximum(np.abs(p), 1e-300)].real
    cplx = p[p.imag > 1e-9 * np.maximum(np.abs(p), 1e-300)]
    return real, cplx


def _basis(t, real, cplx):
    """Real basis functions for y(t) = sum a_r e^{p t} + sum 2 Re{r e^{p t}}: (n_t, n_basis)."""
    cols = [np.exp(np.outer(t, real))]
    e = np.exp(np.outer(t, cplx))
    cols += [2 * e.real, -2 * e.imag]  # r = a + i b -> 2 Re{r e} = 2a Re e - 2b Im e
    return np.concatenate(cols, axis=1)


def fit_state_space(t, K, order=8, n_fit_samples=400, max_fit_dt=0.25, min_rel_damping=1e-3, rel_skip=1e-8):
    """Real state-space realisation of the kernel: x' = Ar x + Br v, F_mem = Cr x ~ int_0^t K(t-s) v(s) ds.

    Cummins (1962) memory term, docs/design.md 3.1. Each entry K_ij(t) (i influenced, j radiating) is fitted by
    the matrix-pencil method as sum_k r_k exp(p_k t) with `order` terms (real poles, or complex-conjugate
    pairs counted twice), poles with Re p >= 0 are reflected to the left half plane (Re p <=
    -min_rel_damping |p|), and the residues are refitted by least squares on the full kernel grid. A real
    pole is one state (x' = p x + v_j, F_i += r x); a pair is two states (z = xr + i xi, z' = p z + v_j,
    F_i += 2 Re{r z}). Entries with max|K_ij| < rel_skip * max|K_ii| get no states.

    Args:
        t: (n_t,) uniform times from 0 [s]; K: (n_t, 2, 2) [kg/s^2 ...]; order: terms per entry.
        n_fit_samples, max_fit_dt: the pencil runs on K decimated to about n_fit_samples samples, but with
            a sample step of at most max_fit_dt [s] (Nyquist pi/max_fit_dt above the kernel's frequencies).
    Returns:
        (Ar (n_s, n_s) [1/s], Br (n_s, 2) [1], Cr (2, n_s) [kg/s^2 ...]) as float64 NumPy arrays.
    """
    t = np.asarray(t, float)
    K = np.asarray(K, float)
    nd = K.shape[1]
    if K.shape != (t.size, nd, nd):
        raise ValueError(f"K must have shape (n_t, n, n) matching t, got {K.shape}")
    dt = t[1] - t[0]
    step = max(1, min(int(round(t.size / n_fit_samples)), int(math.floor(max_fit_dt / dt + 1e-9))))
    scale = np.array([np.max(np.abs(K[:, i, i])) for i in range(nd)])
    blocks_A, cols_B, rows_C = [], [], []
    for i in range(nd):
        for j in range(nd):
            y = K[:, i, j]
            ref = math.sqrt(scale[i] * scale[j])
            if np.max(np.abs(y)) <= rel_skip * ref or np.max(np.abs(y)) == 0.0:
                continue
            p = _matrix_pencil(y[::step], dt * step, min(order, y[::step].size // 3))
            # Reflect unstable / undamped poles.
            mag = np.abs(p)
            re = np.minimum(p.real, -min_rel_damping * mag)
            p = re + 1j * p.imag
            real, cplx = _pair_poles(p)
            G = _basis(t, real, cplx)
            coef, *_ = np.linalg.lstsq(G, y, rcond=None)
            nr = real.size
            ar = coef[:nr]
            a = coef[nr : nr + cplx.size]
            b = coef[nr + cplx.size :]
            for pk, rk in zip(real, ar):
                blocks_A.append(np.array([[pk]]))
                cb = np.zeros((1, nd)); cb[0, j] = 1.0
                cols_B.append(cb)
                rc = np.zeros((nd, 1)); rc[i, 0] = rk
                rows_C.append(rc)
            for pk, ak, bk in zip(cplx, a, b):
                blocks_A.append(np.array([[pk.real, -pk.imag], [pk.imag, pk.real]]))
                cb = np.zeros((2, nd)); cb[0, j] = 1.0
                cols_B.append(cb)
                rc = np.zeros((nd, 2)); rc[i, 0] = 2 * ak; rc[i, 1] = -2 * bk
                rows_C.append(rc)
    if not blocks_A:
        return np.zeros((0, 0)), np.zeros((0, nd)), np.zeros((nd, 0))
    n_s = sum(b.shape[0] for b in blocks_A)
    Ar = np.zeros((n_s, n_s))
    k = 0
    for blk in blocks_A:
        m = blk.shape[0]
        Ar[k : k + m, k : k + m] = blk
        k += m
    Br = np.concatenate(cols_B, axis=0)
    Cr = np.concatenate(rows_C, axis=1)
    return Ar, Br, Cr


def evaluate_state_space_kernel(Ar, Br, Cr, t):
    """Impulse response K_ss(t) = Cr expm(Ar t) Br of a realisation, shape (n_t, 2, 2) [kg/s^2 ...]."""
    t = np.asarray(t, float)
    lam, V = np.linalg.eig(Ar) if Ar.size else (np.zeros(0), np.zeros((0, 0)))
    if Ar.size == 0:
        return np.zeros((t.size, Cr.shape[0], Br.shape[1]))
    Vi = np.linalg.inv(V)
    CV = Cr @ V
    ViB = Vi @ Br
    e = np.exp(np.outer(t, lam))  # (n_t, n_s)
    out = np.einsum("ik,tk,kj->tij", CV, e, ViB)
    return out.real


# ------------------------------------------------------------------------------------------------------
# The model (pytree) and its run-time functions (JAX)
# ------------------------------------------------------------------------------------------------------


class RadiationModel(eqx.Module):
    """Linear radiation and excitation model of the hulls for dofs ("heave", "pitch"); docs/design.md 3.1.

    Fields (all float64 JAX arrays unless noted; entry [i, j] = force on dof i from motion of dof j):
        A_inf: (2, 2) infinite-frequency added mass [kg, kg m; kg m, kg m^2].
        B_inf: (2, 2) constant damping term of Cummins' equation [kg/s ...] (0 at U = 0; B(w_max) at U > 0).
        C_inf: (2, 2) forward-speed radiation restoring [N/m, N/rad; N, N m/rad] (0 at U = 0); it is
            already part of the state space (two integrator states), listed here for the direct convolution.
        kernel: (n_k, 2, 2) retardation kernel K(k dt), k = 0..n_k-1 [kg/s^2 ...].
        kernel_dt: float, static: time step dt of `kernel` [s] (the direct-convolution step).
        ss_A (n_s, n_s) [1/s], ss_B (n_s, 2) [1], ss_C (2, n_s) [kg/s^2 ...]: state-space kernel.
        omega_table: (n_w,) encounter frequencies [rad/s], increasing.
        excitation_table: (n_w, 2) complex excitation per unit wave amplitude [N/m, N m/m] for one heading,
            F(t) = Re{X A exp(i w_e t)} with zeta(x, t) = A cos(w_e t + k x) (head seas) at the origin.
        added_mass_table, damping_table: (n_w, 2, 2) the frequency-domain A(w), B(w) they came from.
        wave_direction: float, static [rad] (pi = head seas, 0 = following).
        forward_speed: float, static [m/s].
    """

    A_inf: jnp.ndarray
    B_inf: jnp.ndarray
    C_inf: jnp.ndarray
    kernel: jnp.ndarray
    ss_A: jnp.ndarray
    ss_B: jnp.ndarray
    ss_C: jnp.ndarray
    omega_table: jnp.ndarray
    excitation_table: jnp.ndarray
    added_mass_table: jnp.ndarray
    damping_table: jnp.ndarray
    kernel_dt: float = eqx.field(static=True)
    wave_direction: float = eqx.field(static=True, default=math.pi)
    forward_speed: float = eqx.field(static=True, default=0.0)

    @property
    def n_kernel(self) -> int:
        return self.kernel.shape[0]

    @property
    def n_states(self) -> int:
        return self.ss_A.shape[0]

    @property
    def n_integrators(self) -> int:
        """The last 2 states of the state space are the C_inf integrators (x = eta - eta_0) at U > 0."""
        return 0 if self.forward_speed == 0.0 or self.ss_A.shape[0] == 0 else 2


def radiation_model_from_dataset(
    ds,
    dt: float,
    t_max: float,
    order: int = 40,
    wave_direction="head",
    tail: str = "power",
    taper: float = 0.0,
    damping_inf=None,
    interpolation: str = "spline",
    n_tail_fit: int = 5,
    check_rtol: float = 0.05,
    low: str | None = None,
) -> RadiationModel:
    """Build a `RadiationModel` from a hydro Dataset (jaxses.hydro_data conventions); docs/design.md 3.1.

    K is computed on t = 0, dt, ..., t_max (n_k = round(t_max/dt) + 1), A_inf by Ogilvie's relation
    (`added_mass_infinity`, median over the table), the state space by `fit_state_space(order)`.
    B_inf: `damping_inf` if given; else 0 at forward_speed == 0, else B at the highest frequency.

    Args:
        ds: xarray Dataset (see jaxses.hydro_data.validate_hydro_dataset).
        dt: kernel time step [s]; t_max: kernel length [s]; order: exponentials per kernel entry
            (HYDROSES at U = 0: dt = 0.05, t_max = 800 s, order 40 -> 80 states, kernel fit 0.04 %).
        wave_direction: "head", "following" or radians (pi = head) for the excitation table.
        tail, taper, interpolation, n_tail_fit, low: passed to `retardation_kernel`; low defaults to "power"
            at zero speed (B -> 0 as w -> 0 for a 3-D body) and to "constant" at forward speed, where the damping
            does not vanish at low encounter frequency.
        check_rtol: warn (UserWarning) if B rebuilt from the truncated K, or the state-space kernel, is off
            by more than this fraction of max |B_ii| / max |K_ii|.
    """
    from jaxses import hydro_data

    ds = hydro_data.validate_hydro_dataset(ds)
    omega = ds["omega"].values
    A = ds["added_mass"].transpose("omega", "influenced_dof", "radiating_dof").sel(
        influenced_dof=list(DOFS), radiating_dof=list(DOFS)).values
    B = ds["radiation_damping"].transpose("omega", "influenced_dof", "radiating_dof").sel(
        influenced_dof=list(DOFS), radiating_dof=list(DOFS)).values
    U = float(ds.attrs.get("forward_speed", 0.0))
    if damping_inf is None:
        damping_inf = np.zeros((2, 2)) if U == 0.0 else B[-1]
    damping_inf = np.asarray(damping_inf, float)
    n_k = int(round(t_max / dt)) + 1
    t = dt * np.arange(n_k)
    if low is None:
        low = "power" if U == 0.0 else "constant"
    K = retardation_kernel(omega, B, t, damping_inf=damping_inf, tail=tail, taper=taper,
                           interpolation=interpolation, n_tail_fit=n_tail_fit, low=low)
    if U == 0.0:
        A_inf = added_mass_infinity(omega, A, t, K, weights="median")
        C_inf = np.zeros((2, 2))
    else:
        A_inf, C_inf = infinite_frequency_terms(omega, A, t, K)
    Ar, Br, Cr = fit_state_space(t, K, order=order)
    # Self-checks (warnings, not errors): the truncated kernel must give back B(w) (and at U > 0 A(w)), the
    # fit must match K.
    A_rec, B_rec = coefficients_from_kernel(t, K, omega, A_inf, damping_inf)
    Kss = evaluate_state_space_kernel(Ar, Br, Cr, t)
    for i, name in enumerate(DOFS):
        scale_B = np.max(np.abs(B[:, i, i])) or 1.0
        e_B = np.max(np.abs(B_rec[:, i, i] - B[:, i, i])) / scale_B
        if e_B > check_rtol:
            warnings.warn(f"radiation kernel ({name}): K(t) truncated at t_max = {t_max:g} s reproduces B(w) only to "
                          f"{e_B:.1%} of max|B|; increase t_max (sharp resonances ring long; HYDROSES at U = 0 needs "
                          "~800 s) or taper", UserWarning, stacklevel=2)
        scale_K = np.max(np.abs(K[:, i, i])) or 1.0
        e_K = np.max(np.abs(Kss[:, i, i] - K[:, i, i])) / scale_K
        if e_K > check_rtol:
            warnings.warn(f"radiation state space ({name}): fit error {e_K:.1%} of max|K| with order {order}; "
                          "increase order", UserWarning, stacklevel=2)
    if U != 0.0:
        A_rec = A_rec - C_inf[None] / omega[:, None, None] ** 2
        w2 = omega[:, None, None] ** 2
        Z = np.abs(-w2 * A + 1j * omega[:, None, None] * B)          # radiation impedance |F / eta|
        for i, name in enumerate(DOFS):
            e_A = np.max(w2[:, 0, 0] * np.abs(A_rec[:, i, i] - A[:, i, i])) / (np.max(Z[:, i, i]) or 1.0)
            if e_A > check_rtol:
                warnings.warn(f"radiation ({name}): A_inf - C_inf/w^2 - (1/w) int K sin reproduces the forward-speed "
                              f"w^2 A(w) only to {e_A:.1%} of the largest radiation impedance |-w^2 A + i w B|",
                              UserWarning, stacklevel=2)
        # C_inf as two integrator states x' = v (x = eta - eta_0 from the calm equilibrium), F_mem += C_inf x
        n_s = Ar.shape[0]
        Ar = np.block([[Ar, np.zeros((n_s, 2))], [np.zeros((2, n_s)), np.zeros((2, 2))]])
        Br = np.concatenate([Br, np.eye(2)], axis=0)
        Cr = np.concatenate([Cr, C_inf], axis=1)
    beta = hydro_data.wave_direction_to_radians(wave_direction)
    X = hydro_data.select_heading(ds["excitation_force"], beta).transpose("omega", "influenced_dof").sel(
        influenced_dof=list(DOFS)).values
    return RadiationModel(
        A_inf=jnp.asarray(A_inf),
        B_inf=jnp.asarray(damping_inf),
        C_inf=jnp.asarray(C_inf),
        kernel=jnp.asarray(K),
        ss_A=jnp.asarray(Ar),
        ss_B=jnp.asarray(Br),
        ss_C=jnp.asarray(Cr),
        omega_table=jnp.asarray(omega),
        excitation_table=jnp.asarray(X, dtype=jnp.complex128),
        added_mass_table=jnp.asarray(A),
        damping_table=jnp.asarray(B),
        kernel_dt=float(dt),
        wave_direction=float(beta),
        forward_speed=U,
    )


def memory_force_direct(kernel, velocity_history, dt):
    """Convolution int_0^{t_max} K(s) v(t - s) ds by the trapezoid rule (Cummins 1962; docs/design.md 3.1).

    Layout: ``velocity_history[k] = v(t - k dt)``, k = 0..n_k-1, index 0 = the current time; the caller
    keeps this fixed-length buffer and shifts it every step inside `lax.scan` (`push_velocity`); before
    the start the buffer holds zeros (rest). ``kernel[k] = K(k dt)``.

    Args:
        kernel: (n_k, 2, 2) [kg/s^2, kg m/s^2, kg m^2/s^2].
        velocity_history: (n_k, 2) [m/s, rad/s].
        dt: time step [s] (the kernel's).
    Returns:
        (2,) memory force [N, N m] — the term on the left of Cummins' equation (subtract it on the right).
    """
    w = jnp.ones(kernel.shape[0]).at[0].set(0.5).at[-1].set(0.5) * dt
    return jnp.einsum("k,kij,kj->i", w, kernel, velocity_history)


def push_velocity(velocity_history, velocity):
    """Shift the history buffer one step: new[0] = velocity (2,), new[k] = old[k-1]; the oldest drops."""
    return jnp.concatenate([velocity[None, :], velocity_history[:-1]], axis=0)


def memory_force_state_space(model: RadiationModel, x):
    """Memory force F_mem = Cr x [N, N m] from the auxiliary states x (n_s,) (Cummins 1962; docs/design.md 3.1)."""
    return model.ss_C @ x


def memory_state_derivative(model: RadiationModel, x, velocity):
    """x' = Ar x + Br v for the auxiliary states x (n_s,), v = (heave, pitch) velocity [m/s, rad/s]."""
    return model.ss_A @ x + model.ss_B @ velocity


def radiation_force_state_space(model: RadiationModel, x, velocity, damping_scale):
    """The radiation force of Cummins' equation less its inertial term, as it enters the right-hand side
    with the subtracted sign (docs/design.md 3.1):

        F = s (B_inf v + Cr_K x_K) + C_inf x_I     [N, N m],

    x_K the kernel's states, x_I the two C_inf integrator states (x_I = eta - eta_0; present at U > 0 only,
    `RadiationModel.n_integrators`), v (2,) [m/s, rad/s], s = hulls.damping_scale [-]. The damping scale
    multiplies the damping and the memory, not the forward-speed restoring C_inf (a stiffness). A model
    without state space (the direct convolution, the exact linear model) gives s B_inf v.
    Checked by tests/test_radiation.py::test_damping_scale_leaves_the_forward_speed_restoring."""
    n_k = model.n_states - model.n_integrators
    f_k = model.ss_C[:, :n_k] @ x[:n_k]
    f_i = model.ss_C[:, n_k:] @ x[n_k:]
    return damping_scale * (model.B_inf @ velocity + f_k) + f_i


def radiation_impedance(model: RadiationModel, omega_e, damping_scale):
    """Z(omega_e) (2, 2) [kg/s, kg m/s; kg m/s, kg m^2/s]: the frequency-domain counterpart of
    `radiation_force_state_space` less s B_inf, from the tables (Ogilvie 1964; docs/design.md 3.1, 3.7):

        F_hat = (Z + s B_inf) v_hat,  Z = s [i w (A(w) - A_inf) + B(w) - B_inf - C_inf / (i w)] + C_inf / (i w),

    w = omega_e > 0 [rad/s]; A(w) - A_inf holds -C_inf / w^2 at forward speed, so at s = 1 Z is
    i w (A - A_inf) + B - B_inf. Tables interpolated linearly (clamped outside). Checked against the state
    space by tests/test_radiation.py::test_damping_scale_leaves_the_forward_speed_restoring."""
    A = added_mass_coefficients(model, omega_e)
    B = damping_coefficients(model, omega_e)
    restoring = model.C_inf / (1j * omega_e)
    return damping_scale * (1j * omega_e * (A - model.A_inf) + (B - model.B_inf) - restoring) + restoring


def _interp_table(omega_table, table, omega_e):
    """Linear interpolation of table (n_w, ...) in omega (clamped to the end values outside)."""
    flat = table.reshape(table.shape[0], -1)
    interp = lambda col: jnp.interp(omega_e, omega_table, col)
    return jnp.stack([interp(flat[:, k]) for k in range(flat.shape[1])], axis=-1).reshape(
        jnp.shape(omega_e) + table.shape[1:])


def excitation_frequency(model: RadiationModel, omega, omega_e):
    """The frequency the excitation table is indexed by: the encounter frequency omega_e for a table computed
    at forward speed, the wave frequency omega for a zero-speed table (looked up at the true wavelength: the
    excitation of a slender hull depends on k, and omega_e^2/g would overstate k by (omega_e/omega)^2)."""
    return omega if model.forward_speed == 0.0 else omega_e


def excitation_coefficients(model: RadiationModel, omega_e):
    """Complex excitation X(omega_e) (2,) [N/m, N m/m] by linear interpolation of Re and Im in omega.

    Convention: F(t) = Re{X A exp(i w_e t)} for the model's heading, phase referenced to the origin
    (docs/design.md 2). Differentiable in omega_e and the table. Outside the table the end values are used
    (clamped: no error is possible under jit); call `check_frequency_range` on the Python side first.
    """
    xr = _interp_table(model.omega_table, jnp.real(model.excitation_table), omega_e)
    xi = _interp_table(model.omega_table, jnp.imag(model.excitation_table), omega_e)
    return xr + 1j * xi


def added_mass_coefficients(model: RadiationModel, omega_e):
    """A(omega_e) (2, 2) [kg ...] by linear interpolation of the table (clamped outside)."""
    return _interp_table(model.omega_table, model.added_mass_table, omega_e)


def damping_coefficients(model: RadiationModel, omega_e):
    """B(omega_e) (2, 2) [kg/s ...] by linear interpolation of the table (clamped outside)."""
    return _interp_table(model.omega_table, model.damping_table, omega_e)


def check_frequency_range(model: RadiationModel, omega_e) -> None:
    """Raise ValueError if any omega_e [rad/s] lies outside the model's table (Python side, not jit)."""
    w = np.asarray(omega_e, float)
    lo, hi = float(model.omega_table[0]), float(model.omega_table[-1])
    if w.size and (np.min(w) < lo or np.max(w) > hi):
        raise ValueError(
            f"encounter frequency outside the hydrodynamic table [{lo:.4g}, {hi:.4g}] rad/s "
            f"(got min {np.min(w):.4g}, max {np.max(w):.4g}); extend the table or restrict the sweep")


# The radiation models of this process, by their input text (`cached_radiation_model`).
_RADIATION_MODELS: dict = {}


def table_digest(ds) -> str:
    """sha1 of a hull table's content: its frequencies, forward speed and every data variable's name,
    dims and values (attributes such as its date left out)."""
    import hashlib

    h = hashlib.sha1(repr(float(ds.attrs.get("forward_speed", 0.0))).encode())
    h.update(np.ascontiguousarray(ds["omega"].values, dtype=float).tobytes())
    for name in sorted(ds.data_vars):
        h.update(f"{name}{ds[name].dims}".encode())
        h.update(np.ascontiguousarray(ds[name].values).tobytes())
    return h.hexdigest()


def cached_radiation_model(ds, options: dict) -> RadiationModel:
    """`radiation_model_from_dataset(ds, **options)` fitted once per machine (`jaxses._fitted_models`:
    kept in memory, then looked up among the fits shipped for the shipped vessels and in the user cache),
    under the table's content (`table_digest`), the options and `radiation_model_from_dataset`'s defaults.
    Checked by tests/test_fitted_models.py."""
    from ._fitted_models import cached_fit, defaults_text

    text = f"{table_digest(ds)}|{sorted(options.items())!r}|{defaults_text(radiation_model_from_dataset)}"
    return cached_fit("radiation", text, RadiationModel, lambda: radiation_model_from_dataset(ds, **options),
                      _RADIATION_MODELS)
