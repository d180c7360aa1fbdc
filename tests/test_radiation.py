"""Tests of jaxses.radiation (docs/design.md 3.1, verification ladder 5.1, 5.3, 5.4)."""

import math
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxses  # noqa: F401  (x64)
from jaxses import hydro_data, radiation

SHIPPED = Path(jaxses.__file__).parent / "vessels" / "hydroses_hulls.nc"


def _rel(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(np.asarray(b))))


def _block(B):
    """(n_w,) -> (n_w, 2, 2) with distinct entries (scaled copies)."""
    return np.stack([np.stack([B, 0.1 * B]), np.stack([0.1 * B, 50.0 * B])]).transpose(2, 0, 1)


# ---------------------------------------------------------------------------------------- closed forms


def test_kernel_gaussian_closed_form():
    # B = b0 exp(-(w - w0)^2 / s^2), negligible at w <= 0 (w0 = 5 s):
    # K(t) = (2/pi) b0 s sqrt(pi) exp(-s^2 t^2 / 4) cos(w0 t)
    b0, w0, s = 1.0e6, 1.5, 0.3
    w = np.linspace(0.1, 3.0, 40)
    t = np.arange(0.0, 40.0 + 1e-9, 0.05)
    K = radiation.retardation_kernel(w, _block(b0 * np.exp(-((w - w0) / s) ** 2)), t)
    Kex = (2 / np.pi) * b0 * s * np.sqrt(np.pi) * np.exp(-(s * t) ** 2 / 4) * np.cos(w0 * t)
    err = _rel(K[:, 0, 0], Kex)
    assert err < 1e-3, err
    assert _rel(K[:, 1, 1], 50 * Kex) < 1e-3
    assert _rel(K[:, 0, 1], 0.1 * Kex) < 1e-3


@pytest.fixture(scope="module")
def lorentz():
    # B = b0 / (1 + (w/a)^2)  <->  K(t) = b0 a exp(-a t), A(w) = A_inf - b0 a / (a^2 + w^2).
    # B decays as w^-2: the tail beyond w_max = 10 a carries 6 % of K(0); it tests the tail treatment.
    b0, a, ainf = 1.0e6, 0.3, 2.0e6
    w = np.linspace(0.02, 3.0, 60)
    t = np.arange(0.0, 60.0 + 1e-9, 0.05)
    B = b0 / (1 + (w / a) ** 2)
    A = ainf - b0 * a / (a**2 + w**2)
    return dict(b0=b0, a=a, ainf=ainf, w=w, t=t, B=B, A=A, Kex=b0 * a * np.exp(-a * t))


def test_kernel_lorentzian_power_tail(lorentz):
    L = lorentz
    K, n = radiation.retardation_kernel(L["w"], L["B"][:, None, None], L["t"], low="constant",
                                        return_tail_exponents=True)
    err = _rel(K[:, 0, 0], L["Kex"])
    assert abs(n[0, 0] - 2.0) < 0.05
    assert err < 1e-3, err
    # Without the tail the same kernel is off by several per cent: the tail model matters.
    K0 = radiation.retardation_kernel(L["w"], L["B"][:, None, None], L["t"], low="constant", tail="none")
    assert _rel(K0[:, 0, 0], L["Kex"]) > 2e-2


def test_ogilvie_added_mass_and_reconstruction(lorentz):
    L = lorentz
    t, Kex = L["t"], L["Kex"][:, None, None]
    ainf = radiation.added_mass_infinity(L["w"], L["A"][:, None, None], t, Kex)
    assert abs(ainf[0, 0] - L["ainf"]) / L["ainf"] < 1e-4
    A, B = radiation.coefficients_from_kernel(t, Kex, L["w"], ainf)
    assert _rel(B[:, 0, 0], L["B"]) < 1e-3
    assert np.max(np.abs(A[:, 0, 0] - L["A"])) / np.max(np.abs(L["A"] - L["ainf"])) < 1e-3


@pytest.fixture(scope="module")
def lorentz_forward(lorentz):
    """A forward-speed table A(w) = A_inf - C_inf/w^2 - b0 a/(a^2 + w^2), B = B_inf + b0/(1 + (w/a)^2)
    (closed form: K = b0 a exp(-a t)) and its radiation model: dict(w, A, B, X, cinf, binf, shape, m)."""
    L = lorentz
    w = L["w"]           # from 0.02 rad/s: K below the table is extrapolated (B constant), 0.1 would cost 3 % in C_inf
    cinf = np.array([[-2.0e5, 3.0e4], [-1.0e4, -8.0e5]])
    binf = np.array([[4.0e4, 1.0e3], [2.0e3, 9.0e4]])
    shape = np.array([[1.0, 0.1], [0.1, 2.0]])
    B = binf + (L["b0"] / (1 + (w / L["a"]) ** 2))[:, None, None] * shape
    A = L["ainf"] * shape - cinf / w[:, None, None] ** 2 - (L["b0"] * L["a"] / (L["a"] ** 2 + w**2))[:, None, None] * shape
    X = np.ones((w.size, 1, 2), complex)
    ds = hydro_data.make_hydro_dataset(w, A, B, X, wave_direction=["head"], forward_speed=5.0)
    m = radiation.radiation_model_from_dataset(ds, dt=0.05, t_max=60.0, order=6, damping_inf=binf)
    return dict(w=w, A=A, B=B, X=X, cinf=cinf, binf=binf, shape=shape, m=m)


def test_forward_speed_restoring_and_state_space(lorentz, lorentz_forward):
    """A forward-speed table A(w) = A_inf - C_inf/w^2 - b0 a/(a^2 + w^2), B = B_inf + b0/(1 + (w/a)^2)
    (closed form: K = b0 a exp(-a t)). radiation_model_from_dataset recovers A_inf and C_inf, and its state
    space (kernel poles plus the two C_inf integrators) reproduces the radiation impedance
    -w^2 A(w) + i w B(w) = -w^2 A_inf + i w B_inf + C_inf + i w H(i w), H(s) = C (s - A_ss)^-1 B_ss.
    Measured (weighted fit): A_inf to 2.9e-6, C_inf to 7.9e-5, impedance to 1.0e-6 (relative)."""
    L = lorentz
    F = lorentz_forward
    w, A, B, X, cinf, binf, shape, m = (F[k] for k in ("w", "A", "B", "X", "cinf", "binf", "shape", "m"))
    assert _rel(m.A_inf, L["ainf"] * shape) < 2e-3
    assert np.max(np.abs(np.asarray(m.C_inf) - cinf)) / np.max(np.abs(cinf)) < 2e-3
    assert m.n_integrators == 2
    Ass, Bss, Css = (np.asarray(x) for x in (m.ss_A, m.ss_B, m.ss_C))
    Z = np.stack([-wi**2 * np.asarray(m.A_inf) + 1j * wi * binf
                  + 1j * wi * (Css @ np.linalg.solve(1j * wi * np.eye(Ass.shape[0]) - Ass, Bss)) for wi in w])
    Zex = -w[:, None, None] ** 2 * A + 1j * w[:, None, None] * B
    err = np.max(np.abs(Z - Zex)) / np.max(np.abs(Zex))
    print("impedance error", err)
    assert err < 5e-3
    # zero speed: no restoring term, no integrator states
    ds0 = hydro_data.make_hydro_dataset(w, A + cinf / w[:, None, None] ** 2, B - binf, X, wave_direction=["head"])
    m0 = radiation.radiation_model_from_dataset(ds0, dt=0.05, t_max=60.0, order=6)
    assert m0.n_integrators == 0 and not np.any(np.asarray(m0.C_inf))


def test_damping_scale_leaves_the_forward_speed_restoring(lorentz_forward):
    """hulls.damping_scale s multiplies damping and memory, not the forward-speed restoring C_inf
    (docs/design.md 3.1). In the time domain: F = s (B_inf v + Cr_K x_K) + C_inf x_I exactly (s = 0 leaves
    the stiffness C_inf x_I); in the frequency domain the state space's transfer function
    s (B_inf + H_K(i w)) + C_inf/(i w) equals radiation_impedance + s B_inf from the tables (the fit's
    accuracy, measured 2.6e-6 of max|Z|) at s = 0.3."""
    F = lorentz_forward
    w, A, B, binf, m = (F[k] for k in ("w", "A", "B", "binf", "m"))
    n = m.n_states
    rng = np.random.default_rng(0)
    x = jnp.asarray(rng.normal(size=n))
    v = jnp.asarray([0.3, -0.02])
    Cr = np.asarray(m.ss_C)
    f0 = np.asarray(radiation.radiation_force_state_space(m, x, v, 0.0))
    np.testing.assert_allclose(f0, Cr[:, n - 2:] @ np.asarray(x)[n - 2:], rtol=1e-12)
    np.testing.assert_allclose(f0, np.asarray(m.C_inf) @ np.asarray(x)[n - 2:], rtol=1e-12)
    s = 0.3
    fs = np.asarray(radiation.radiation_force_state_space(m, x, v, s))
    np.testing.assert_allclose(fs, s * (binf @ np.asarray(v) + Cr[:, :n - 2] @ np.asarray(x)[:n - 2]) + f0,
                               rtol=1e-12)
    Ass, Bss = np.asarray(m.ss_A), np.asarray(m.ss_B)
    nk = n - 2
    wt = w[(w > 0.05) & (w < 2.9)]
    Z_ss = np.stack([s * (binf + Cr[:, :nk] @ np.linalg.solve(1j * wi * np.eye(nk) - Ass[:nk, :nk], Bss[:nk]))
                     + np.asarray(m.C_inf) / (1j * wi) for wi in wt])
    Z_tab = np.stack([np.asarray(radiation.radiation_impedance(m, wi, s)) + s * binf for wi in wt])
    err = np.max(np.abs(Z_ss - Z_tab)) / np.max(np.abs(Z_tab))
    print("impedance at s = 0.3: state space vs tables", err)
    assert err < 5e-3
    # s = 1: the table's own impedance i w (A - A_inf) + B, C_inf included through A(w)
    Z1 = np.asarray(radiation.radiation_impedance(m, wt[10], 1.0)) + binf
    Zex = 1j * wt[10] * (np.interp(wt[10], w, A[:, 0, 0]) - np.asarray(m.A_inf)[0, 0]) + np.interp(wt[10], w, B[:, 0, 0])
    assert abs(Z1[0, 0] - Zex) < 1e-12 * abs(Zex)


def test_taper_goes_to_zero():
    w = np.linspace(0.1, 3.0, 40)
    t = np.arange(0.0, 20.0 + 1e-9, 0.1)
    K = radiation.retardation_kernel(w, _block(np.exp(-((w - 1.0) / 0.1) ** 2)), t, taper=0.2)
    assert K[-1, 0, 0] == 0.0
    K0 = radiation.retardation_kernel(w, _block(np.exp(-((w - 1.0) / 0.1) ** 2)), t)
    n0 = int(0.8 * (t.size - 1))
    np.testing.assert_allclose(K[: n0 + 1], K0[: n0 + 1], rtol=0, atol=0)


def test_rejects_bad_frequency_grid():
    with pytest.raises(ValueError, match="omega"):
        radiation.retardation_kernel(np.array([1.0, 0.5, 2.0, 3.0, 4.0]), np.zeros((5, 2, 2)), np.arange(3.0))


# ---------------------------------------------------------------------------------- shipped HYDROSES data


@pytest.fixture(scope="module")
def hydroses():
    ds = hydro_data.load_hydro_dataset(SHIPPED)
    # At zero speed the gap resonances between the hulls ring for minutes: t_max = 800 s.
    model = radiation.radiation_model_from_dataset(ds, dt=0.05, t_max=800.0, order=40, wave_direction="head")
    return ds, model


def test_kernel_reproduces_shipped_coefficients(hydroses):
    """K(t) -> A(w), B(w) (Ogilvie), error relative to max_w |X_ii(w)|: < 1 % on [0.1, 2.5] rad/s.

    Above 2.5 rad/s the reconstruction of A is limited by the unknown B beyond the table (3 rad/s) and a
    narrowly resolved resonance near 2.66 rad/s: there the bound is 5 %."""
    ds, model = hydroses
    w = ds["omega"].values
    t = model.kernel_dt * np.arange(model.n_kernel)
    A, B = radiation.coefficients_from_kernel(t, np.asarray(model.kernel), w, np.asarray(model.A_inf),
                                              np.asarray(model.B_inf))
    A0, B0 = ds["added_mass"].values, ds["radiation_damping"].values
    core = w <= 2.5
    for i in range(2):
        eB = np.abs(B[:, i, i] - B0[:, i, i]) / np.max(np.abs(B0[:, i, i]))
        eA = np.abs(A[:, i, i] - A0[:, i, i]) / np.max(np.abs(A0[:, i, i]))
        print(f"dof {i}: [0.1, 2.5] max B error {eB[core].max():.2e}, A error {eA[core].max():.2e}; "
              f"whole table B {eB.max():.2e}, A {eA.max():.2e}")
        assert eB[core].max() < 1e-2 and eA[core].max() < 1e-2, (i, eB[core].max(), eA[core].max())
        assert eB.max() < 1e-2 and eA.max() < 5e-2, (i, eB.max(), eA.max())
    # Ogilvie's A_inf agrees with Capytaine's infinite-frequency added mass (stored in the file) to 3 %
    capy = np.asarray(ds.attrs["added_mass_infinity_capytaine"]).reshape(2, 2)
    for i in range(2):
        print(f"A_inf[{i},{i}]: Ogilvie {float(model.A_inf[i, i]):.4e}, Capytaine {capy[i, i]:.4e}")
        assert abs(float(model.A_inf[i, i]) - capy[i, i]) < 0.03 * capy[i, i]


def test_state_space_fit_of_shipped_kernel(hydroses):
    _, model = hydroses
    t = model.kernel_dt * np.arange(model.n_kernel)
    Kss = radiation.evaluate_state_space_kernel(np.asarray(model.ss_A), np.asarray(model.ss_B),
                                                np.asarray(model.ss_C), t)
    K = np.asarray(model.kernel)
    assert np.max(np.linalg.eigvals(np.asarray(model.ss_A)).real) < 0
    for i in range(2):
        e = _rel(Kss[:, i, i], K[:, i, i])
        print(f"state-space kernel fit, dof {i}: {e:.2e}")
        assert e < 5e-2, (i, e)


def _velocity(t):
    """A realistic (heave, pitch) velocity: a transient pulse plus a ramped-up sine [m/s, rad/s]."""
    ramp = 1 - jnp.exp(-t / 5.0)
    v3 = 0.5 * jnp.exp(-(((t - 10.0) / 2.0) ** 2)) + 0.3 * jnp.sin(0.8 * t) * ramp
    v5 = 0.004 * jnp.exp(-(((t - 15.0) / 3.0) ** 2)) + 0.002 * jnp.sin(1.3 * t + 0.4) * ramp
    return jnp.stack([v3, v5], axis=-1)


def _simulate_memory(model, n_steps):
    """Direct (history buffer in lax.scan, plus the forward-speed restoring C_inf eta, zero at U = 0) and
    state-space (RK4 on x' = Ar x + Br v, which holds the C_inf integrators) memory forces, from rest."""
    dt = model.kernel_dt

    def step(carry, n):
        hist, x, eta = carry
        t = n * dt
        hist = radiation.push_velocity(hist, _velocity(t))
        f_dir = radiation.memory_force_direct(model.kernel, hist, dt) + model.C_inf @ eta
        f_ss = radiation.memory_force_state_space(model, x)
        # advance x and eta from t to t + dt (RK4 / Simpson with the analytic velocity)
        k1 = radiation.memory_state_derivative(model, x, _velocity(t))
        k2 = radiation.memory_state_derivative(model, x + 0.5 * dt * k1, _velocity(t + 0.5 * dt))
        k3 = radiation.memory_state_derivative(model, x + 0.5 * dt * k2, _velocity(t + 0.5 * dt))
        k4 = radiation.memory_state_derivative(model, x + dt * k3, _velocity(t + dt))
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        eta = eta + dt / 6 * (_velocity(t) + 4 * _velocity(t + 0.5 * dt) + _velocity(t + dt))
        return (hist, x, eta), (f_dir, f_ss)

    hist0 = jnp.zeros((model.n_kernel, 2))
    x0 = jnp.zeros(model.n_states)
    _, (fd, fs) = jax.lax.scan(step, (hist0, x0, jnp.zeros(2)), jnp.arange(n_steps))
    return fd, fs


def test_direct_vs_state_space_convolution(hydroses):
    _, model = hydroses
    fd, fs = jax.jit(_simulate_memory, static_argnums=1)(model, 3000)  # 150 s
    for i in range(2):
        e = _rel(fs[:, i], fd[:, i])
        print(f"direct vs state space, dof {i}: max diff / max |F| = {e:.2e}")
        assert e < 1e-2, (i, e)


def test_direct_vs_state_space_convolution_forward_speed(hydroses_rankine_model):
    """The shipped forward-speed table: direct convolution plus C_inf (eta - eta_0) equals the state space
    with its two C_inf integrators (measured: 4.2e-4 heave, 3.9e-5 pitch)."""
    fd, fs = jax.jit(_simulate_memory, static_argnums=1)(hydroses_rankine_model, 3000)  # 150 s
    for i in range(2):
        e = _rel(fs[:, i], fd[:, i])
        print(f"direct + C_inf eta vs state space, dof {i}: max diff / max |F| = {e:.2e}")
        assert e < 1e-2, (i, e)


# ----------------------------------------------------------------------------- excitation interpolation


@pytest.fixture(scope="module")
def small_model():
    w = np.linspace(0.2, 2.0, 10)
    B = _block(1e5 * np.exp(-((w - 1.0) / 0.4) ** 2))
    A = _block(1e5 + 0 * w)
    X = np.zeros((10, 2, 2), complex)
    X[:, 0, 0] = (1 + 2j) * w
    X[:, 0, 1] = -3j * w**2
    X[:, 1, :] = 7.0
    ds = hydro_data.make_hydro_dataset(w, A, B, X, wave_direction=["head", "following"])
    return radiation.radiation_model_from_dataset(ds, dt=0.1, t_max=30.0, order=6, wave_direction=math.pi)


def test_excitation_interpolation(small_model):
    m = small_model
    w = np.asarray(m.omega_table)
    np.testing.assert_allclose(radiation.excitation_coefficients(m, w[3]), [(1 + 2j) * w[3], -3j * w[3] ** 2])
    wm = 0.5 * (w[3] + w[4])
    np.testing.assert_allclose(radiation.excitation_coefficients(m, wm)[0], (1 + 2j) * wm)
    np.testing.assert_allclose(radiation.excitation_coefficients(m, wm)[1], -1.5j * (w[3] ** 2 + w[4] ** 2))
    # clamped outside the table, and vmappable
    np.testing.assert_allclose(radiation.excitation_coefficients(m, 10.0), np.asarray(m.excitation_table[-1]))
    Xs = jax.jit(jax.vmap(lambda we: radiation.excitation_coefficients(m, we)))(jnp.array(w))
    np.testing.assert_allclose(Xs, np.asarray(m.excitation_table))
    with pytest.raises(ValueError, match=r"\[0.2, 2\] rad/s"):
        radiation.check_frequency_range(m, [0.5, 2.5])
    radiation.check_frequency_range(m, [0.2, 2.0])
    np.testing.assert_allclose(radiation.damping_coefficients(m, w[2]), np.asarray(m.damping_table[2]))


def test_following_heading_selected():
    w = np.linspace(0.2, 2.0, 10)
    X = np.zeros((10, 2, 2), complex)
    X[:, 0, :] = 1.0
    X[:, 1, :] = 2.0
    ds = hydro_data.make_hydro_dataset(w, _block(1 + w), _block(np.exp(-w)), X, wave_direction=["head", "following"])
    m = radiation.radiation_model_from_dataset(ds, dt=0.1, t_max=10.0, order=4, wave_direction="following")
    np.testing.assert_allclose(np.asarray(m.excitation_table), 2.0)
    assert m.wave_direction == 0.0


# ------------------------------------------------------------------------------------------- gradients


def _fd(f, x, eps):
    x = np.asarray(x, float)
    g = np.zeros_like(x)
    for k in np.ndindex(x.shape):
        e = np.zeros_like(x)
        e[k] = eps
        g[k] = (f(x + e) - f(x - e)) / (2 * eps)
    return g


def test_grad_memory_force_direct(small_model):
    m = small_model
    rng = np.random.default_rng(0)
    hist = rng.normal(size=(m.n_kernel, 2))
    c = jnp.array([1.0, 2e-3])
    f = lambda h, K: jnp.dot(c, radiation.memory_force_direct(K, h, m.kernel_dt))
    gh, gK = jax.grad(f, argnums=(0, 1))(jnp.asarray(hist), m.kernel)
    # finite differences on a few entries of each input
    for k in [0, 1, 5, m.n_kernel - 1]:
        for j in range(2):
            e = np.zeros_like(hist)
            e[k, j] = 1e-3
            fd = (f(hist + e, m.kernel) - f(hist - e, m.kernel)) / 2e-3
            assert abs(gh[k, j] - fd) <= 1e-5 * max(1.0, abs(fd))
    K = np.asarray(m.kernel)
    for k in [0, 3, m.n_kernel - 1]:
        e = np.zeros_like(K)
        e[k, 1, 0] = 1.0
        fd = (f(hist, K + e) - f(hist, K - e)) / 2.0
        assert abs(gK[k, 1, 0] - fd) <= 1e-5 * max(1.0, abs(fd))


def _ss_response(m, amp, omega, n_steps=200):
    """Memory force after n_steps of forward Euler on the state space for v = amp sin(omega t)."""
    dt = m.kernel_dt

    def step(x, n):
        v = amp * jnp.sin(omega * n * dt)
        return x + dt * radiation.memory_state_derivative(m, x, v), None

    x, _ = jax.lax.scan(step, jnp.zeros(m.n_states), jnp.arange(n_steps))
    return radiation.memory_force_state_space(m, x)


def test_grad_state_space_and_excitation(small_model):
    m = small_model
    amp = jnp.array([0.3, 0.01])
    f = lambda a, w: _ss_response(m, a, w)[0]
    ga, gw = jax.grad(f, argnums=(0, 1))(amp, 0.9)
    fda = _fd(lambda a: float(f(jnp.asarray(a), 0.9)), np.asarray(amp), 1e-4)
    fdw = (f(amp, 0.9 + 1e-6) - f(amp, 0.9 - 1e-6)) / 2e-6
    np.testing.assert_allclose(ga, fda, rtol=1e-5, atol=1e-9 * np.max(np.abs(fda)))
    np.testing.assert_allclose(gw, fdw, rtol=1e-5)
    # gradients w.r.t. the model's matrices (a pytree) and under vmap
    gm = jax.grad(lambda mm: _ss_response(mm, amp, 0.9)[1])(m)
    e = np.zeros(np.shape(m.ss_C))
    e[1, 0] = 1e-3
    mp = jax.tree_util.tree_map(lambda x: x, m)
    fp = _ss_response(eqx_replace(m, ss_C=m.ss_C + e), amp, 0.9)[1]
    fm = _ss_response(eqx_replace(m, ss_C=m.ss_C - e), amp, 0.9)[1]
    np.testing.assert_allclose(gm.ss_C[1, 0], (fp - fm) / 2e-3, rtol=1e-5)
    del mp
    gv = jax.vmap(jax.grad(lambda w: f(amp, w)))(jnp.array([0.5, 0.9, 1.4]))
    np.testing.assert_allclose(gv[1], gw, rtol=1e-12)
    # excitation: d Re X_heave / d omega_e away from nodes (linear interpolation: exact slope)
    g = jax.grad(lambda w: jnp.real(radiation.excitation_coefficients(m, w)[0]))(0.75)
    fd = (jnp.real(radiation.excitation_coefficients(m, 0.75 + 1e-6)[0])
          - jnp.real(radiation.excitation_coefficients(m, 0.75 - 1e-6)[0])) / 2e-6
    np.testing.assert_allclose(g, fd, rtol=1e-5)


def eqx_replace(m, **kw):
    import equinox as eqx

    return eqx.tree_at(lambda mm: [getattr(mm, k) for k in kw], m, list(kw.values()))


def test_model_is_a_pytree_under_jit(small_model):
    """A RadiationModel goes through jax.jit as a pytree whose arrays are traced leaves: one trace serves a
    model with other kernel and A_inf values, and the result scales with them. Through that compiled call
    the memory force of a harmonic velocity history v(t) = cos(omega t) e_j, at t = 0, is
    int_0^tmax K(s) cos(omega s) ds e_j = (B(omega) - B_inf) e_j (Ogilvie 1964, jaxses.radiation's module
    docstring): the table's damping column j at its inner nodes 0.4-1.8 rad/s, to 1e-3 of the column's
    max |B| (measured at most 3.8e-4, at the 1 rad/s peak; the trapezoid rule at dt = 0.1 s and the kernel
    of the 10-point table)."""
    m = small_model
    traces = []

    def force(mm, h):
        traces.append(None)  # runs only while tracing
        return radiation.memory_force_direct(mm.kernel, h, mm.kernel_dt) + mm.A_inf @ h[0]

    f = jax.jit(force)
    t = np.arange(m.n_kernel) * float(m.kernel_dt)
    w = np.asarray(m.omega_table)
    B = np.asarray(m.damping_table) - np.asarray(m.B_inf)
    assert np.all(np.asarray(m.B_inf) == 0.0)  # zero forward speed
    for i in range(1, w.size - 1):
        for j in range(2):
            h = np.zeros((m.n_kernel, 2))
            h[:, j] = np.cos(w[i] * t)
            memory = np.asarray(f(m, jnp.asarray(h))) - np.asarray(m.A_inf)[:, j]
            np.testing.assert_allclose(memory, B[i, :, j], rtol=0, atol=1e-3 * np.max(np.abs(B[:, :, j])))
    h = jnp.ones((m.n_kernel, 2))
    doubled = eqx_replace(m, kernel=2.0 * m.kernel, A_inf=2.0 * m.A_inf)
    np.testing.assert_allclose(f(doubled, h), 2.0 * f(m, h), rtol=1e-14)
    assert len(traces) == 1


def test_model_warns_when_kernel_too_short():
    w = np.linspace(0.2, 2.0, 60)
    B = _block(1e5 * np.exp(-((w - 1.0) / 0.05) ** 2))  # narrow resonance: K rings for ~ 2/0.05 s
    ds = hydro_data.make_hydro_dataset(w, _block(1e5 + 0 * w), B, np.ones((60, 1, 2)), wave_direction=["head"])
    with pytest.warns(UserWarning, match="increase t_max"):
        radiation.radiation_model_from_dataset(ds, dt=0.1, t_max=5.0, order=4)
