"""The generic fitting machinery, exercised on an analytic stand-in model (test-only; it is NOT jaxses).

The stand-in is a 1-DOF heave oscillator in regular head waves with the same call signature as
jaxses.response: (M (i w_e)^2 + B i w_e + C) eta3 = C A, w_e = w + k U, k = w^2/g, plus a "cushion pressure"
p = rho g A (1 + i w_e tau) / (1 + w_e tau) with tau = leak * gain, and a mean "added resistance"
R = B w_e^2 |eta3|^2. Twin experiments, gradients, uncertainty and checkpoint/resume are tested on it, so
that these tests are fast and independent of the simulator; tests/test_calibration_jaxses.py repeats the
essential ones with the real simulator.
"""

import dataclasses
import itertools
import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from calibration.fit import CheckpointMismatch, FitOptions, fit
from calibration.parameters import ParameterSpec, get_parameter, make_specs, parse_parameter, set_parameters
from calibration.problem import ForwardModel, loss, loss_and_grad, make_problem, predict, residual_jacobian, residuals
from calibration.tankdata import TankData
from calibration.uncertainty import NonIdentifiableWarning, gauss_newton


class Env(eqx.Module):
    g: jax.Array
    rho_water: jax.Array


class Body(eqx.Module):
    mass: jax.Array
    damping: jax.Array
    stiffness: jax.Array


class Toy(eqx.Module):
    speed: jax.Array
    environment: Env
    body: Body
    leak: jax.Array
    gain: jax.Array
    unused: jax.Array
    experiment: str = eqx.field(static=True, default="free")
    name: str = eqx.field(static=True, default="TOY")


class ToyResponse(eqx.Module):
    heave: jax.Array
    cushion_pressure: jax.Array
    heave_force: jax.Array
    added_resistance: jax.Array
    k: jax.Array
    omega_e: jax.Array


def toy_vessel(**kw):
    f = lambda x: jnp.asarray(x, dtype=float)  # noqa: E731
    p = dict(mass=100.0, damping=40.0, stiffness=4000.0, leak=0.5, gain=1.0, unused=3.0)
    p.update(kw)
    return Toy(f(2.0), Env(f(9.81), f(1025.0)), Body(f(p["mass"]), f(p["damping"]), f(p["stiffness"])),
               f(p["leak"]), f(p["gain"]), f(p["unused"]))


def toy_response(v, omega, amplitude, settings=None):
    g = v.environment.g
    k = omega**2 / g
    we = omega + k * v.speed
    b = v.body
    heave = b.stiffness * amplitude / (-b.mass * we**2 + 1j * b.damping * we + b.stiffness)
    force = b.stiffness * amplitude * (1.0 + 0.1j * we)
    if v.experiment == "captive":
        heave = 0.0 * heave
    tau = v.leak * v.gain
    p = v.environment.rho_water * g * amplitude * (1 + 1j * we * tau) / (1 + we * tau)
    r_add = b.damping * we**2 * jnp.abs(heave) ** 2
    return ToyResponse(heave, p, force, r_add, k, we)


TRUE = {"body.damping": 40.0, "body.mass": 100.0, "leak": 0.5}
START = {"body.damping": 55.0, "body.mass": 90.0, "leak": 0.35}


def synthetic(vessel, noise=0.0, seed=1, rel_sigma=0.02):
    """Data with the analytic model: free heave (complex) + cushion-pressure RAO (amplitude only) + added
    resistance at 2 amplitudes x 8 frequencies, and captive heave force; sigma = rel_sigma * |value|."""
    rows = []
    for exp, qs in (("free", ("heave", "cushion_pressure_rao", "added_resistance")), ("captive", ("heave_force",))):
        for w in np.linspace(3.0, 9.0, 8):
            for a in (0.01, 0.02):
                for q in qs:
                    rows.append(dict(vessel="TOY", experiment=exp, speed=2.0, omega=w, amplitude=a, quantity=q,
                                     value=1.0, phase=0.0 if q in ("heave", "heave_force") else None,
                                     uncertainty=1.0))
    d = TankData.from_rows(rows, metadata={"true_parameters": TRUE})
    pr = make_problem(d, vessel, list(TRUE), model=toy_response)
    p = predict(pr, pr.z0)
    mean = np.array([q == "added_resistance" for q in d.quantity])
    sigma = rel_sigma * np.maximum(np.abs(p), 1e-3 * np.max(np.abs(p[mean]))) if noise else \
        rel_sigma * np.maximum(np.abs(p), 1e-8)
    rng = np.random.default_rng(seed)
    pn = p + noise * sigma * (rng.standard_normal(len(p)) + 1j * rng.standard_normal(len(p)))
    has_phase = np.isfinite(d.phase)
    value = np.where(mean, p.real + noise * sigma * rng.standard_normal(len(p)),
                     np.where(has_phase, np.abs(pn), np.abs(p) + noise * sigma * rng.standard_normal(len(p))))
    phase = np.where(has_phase, np.angle(pn), np.nan)
    return dataclasses.replace(d, value=value, phase=phase, uncertainty=sigma)


@pytest.fixture(scope="module")
def clean():
    return synthetic(toy_vessel())


@pytest.fixture(scope="module")
def noisy():
    return synthetic(toy_vessel(), noise=1.0, seed=2)


def test_parameters_transforms_and_paths():
    v = toy_vessel()
    s = parse_parameter("leak=0.1:2", 0.5)
    assert s.transform == "logit"
    z = s.unconstrained(0.5)
    assert abs(float(s.physical(z)) - 0.5) < 1e-14
    assert 0.1 < float(s.physical(40.0)) <= 2.0 and 0.1 <= float(s.physical(-40.0)) < 2.0
    assert parse_parameter("body.mass", 100.0).transform == "log"
    assert parse_parameter("fan.slope", -0.2).transform == "neglog"
    assert parse_parameter("x=free", 0.0).transform == "identity"
    with pytest.raises(ValueError, match="not strictly inside"):
        make_specs(v, ["leak=0.6:1"])
    with pytest.raises(KeyError, match="no field 'nope'"):
        make_specs(v, ["body.nope"])
    with pytest.raises(ValueError, match="bad parameter bounds"):
        parse_parameter("leak=0.1-2", 0.5)
    w = set_parameters(v, {"body.mass": 7.0, "leak": 0.2})
    assert float(get_parameter(w, "body.mass")) == 7.0 and float(get_parameter(v, "body.mass")) == 100.0
    # set_parameters under grad
    g = jax.grad(lambda m: get_parameter(set_parameters(v, {"body.mass": m}), "body.mass") ** 2)(3.0)
    assert float(g) == 6.0


def test_loss_is_zero_at_truth_and_layout(clean):
    pr = make_problem(clean, toy_vessel(), list(TRUE), model=toy_response)
    assert float(loss(pr.z0, pr)) < 1e-20
    assert len(pr.groups) == 2  # (captive, 2.0) and (free, 2.0)
    assert residuals(pr.z0, pr).shape == (2 * len(clean),)
    # heave and heave_force rows carry a phase (2 components), the others 1
    assert pr.n_residuals == len(clean) + int(np.sum(np.isfinite(clean.phase)))


# toy_response declared linear in the amplitude (true of its heave, pressure and force)
_toy_linear = ForwardModel(toy_response, linear_in_amplitude=True)


def test_model_linear_in_amplitude_runs_once_per_frequency(clean):
    """A model flagged linear_in_amplitude is run once per frequency (A = 1) and scaled by each row's A:
    the same residuals and Jacobian as one run per (omega, A) condition, with half the conditions here
    (2 amplitudes); a mean (second-order) quantity is refused with its row named."""
    first = clean.select(clean.quantity != "added_resistance")
    per_condition = make_problem(first, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    per_frequency = make_problem(first, toy_vessel(), list(TRUE), model=_toy_linear, initial=START)
    assert [int(g.omega.shape[0]) for g in per_condition.groups] == [16, 16]
    assert [int(g.omega.shape[0]) for g in per_frequency.groups] == [8, 8]
    assert all(np.all(np.asarray(g.amplitude) == 1.0) for g in per_frequency.groups)
    z = per_condition.z0
    r0, r1 = np.asarray(residuals(z, per_condition)), np.asarray(residuals(z, per_frequency))
    assert np.max(np.abs(r1 - r0)) <= 1e-12 * np.max(np.abs(r0))
    j0, j1 = np.asarray(residual_jacobian(z, per_condition)), np.asarray(residual_jacobian(z, per_frequency))
    assert np.max(np.abs(j1 - j0)) <= 1e-12 * np.max(np.abs(j0))
    with pytest.raises(ValueError, match=r"row \d+: quantity 'added_resistance' is a mean"):
        make_problem(clean, toy_vessel(), list(TRUE), model=_toy_linear)


@pytest.mark.parametrize("optimizer", ["lbfgs", "lm"])
def test_twin_noise_free_recovers_parameters(clean, optimizer):
    pr = make_problem(clean, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    res = fit(pr, FitOptions(optimizer=optimizer, max_iter=200, gtol=1e-9))
    assert res.converged, res.best.reason
    for n, t in TRUE.items():
        assert abs(res.values[n] - t) / t < 1e-4, (n, res.values[n])
    assert res.iterations <= 100


def test_adam_gets_close(clean):
    pr = make_problem(clean, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    res = fit(pr, FitOptions(optimizer="adam", learning_rate=0.02, max_iter=600, gtol=1e-7))
    for n, t in TRUE.items():
        assert abs(res.values[n] - t) / t < 1e-3, (n, res.values[n])


LOCAL_MINIMUM_START = {"body.damping": 60.0, "body.mass": 80.0, "leak": 0.3}


@pytest.mark.parametrize("screen_per_start", [8, 0], ids=["screened", "random"])
def test_multistart_escapes_a_local_minimum(clean, screen_per_start):
    # from mass 80, damping 60 the first start falls into a local minimum of the resonance fit
    pr = make_problem(clean, toy_vessel(), list(TRUE), model=toy_response, initial=LOCAL_MINIMUM_START)
    one = fit(pr, FitOptions(optimizer="lm", max_iter=100, starts=1))
    many = fit(pr, FitOptions(optimizer="lm", max_iter=100, starts=4, seed=0, screen_per_start=screen_per_start))
    assert one.loss > 1.0
    assert many.loss < 1e-12 and len(many.starts) == 4
    assert abs(many.values["body.mass"] - 100.0) < 1e-6
    assert len(many.screen_losses) == 3 * screen_per_start


def test_best_start_prefers_a_converged_start_at_the_same_minimum():
    """calibration.fit.best_start: the lowest loss, unless it did not converge and a converged start lies within
    1e-6 (relative) of it; a converged start further up, or any start when the lowest converged, is not taken;
    only starts that leave out the fewest rows compete."""
    from calibration.fit import StartResult, best_start

    def start(loss, converged):
        return StartResult(z_initial=np.zeros(1), z=np.zeros(1), loss=loss, grad_norm=0.0, iterations=1,
                           converged=converged, reason="", loss_history=[], grad_history=[])

    lowest, same, other = start(33.58006316, False), start(33.58006319, True), start(35.0, True)
    assert best_start([other, lowest, same]) is same
    assert best_start([other, lowest]) is lowest                       # 1.4 higher: another minimum
    assert best_start([start(33.58006316, True), same]).loss == 33.58006316
    assert best_start([lowest, start(33.58006316 + 1e-4, True)]) is lowest  # 3e-6 relative: too far
    # a start that left rows out (calibration.fit, Conditions that stop) has a loss over fewer rows
    fewer_rows = dataclasses.replace(start(1.0, True), left_out=[3, 4])
    assert best_start([fewer_rows, other]) is other


@pytest.mark.parametrize("optimizer", ["lm", "lbfgs"])
def test_screened_starts_are_the_lowest_candidates(clean, optimizer):
    """Screened starts (calibration.fit, Starts): start 0 is z0; the others are the lowest-loss of the
    m (starts - 1) Halton candidates, which fill the box z0 +- 3 spread; their losses are L(z) evaluated
    afresh; the same seed gives the same candidates, another seed others."""
    from calibration.fit import screened_points, start_points

    pr = make_problem(clean, toy_vessel(), list(TRUE), model=toy_response, initial=LOCAL_MINIMUM_START)
    opt = FitOptions(optimizer=optimizer, starts=4, screen_per_start=8, spread=0.5, seed=3)
    zs, losses = start_points(pr, opt)
    pts, losses_again = screened_points(pr, opt)
    z0 = np.asarray(pr.z0)
    assert zs.shape == (4, z0.size) and pts.shape == (24, z0.size)
    np.testing.assert_array_equal(zs[0], z0)
    np.testing.assert_array_equal(losses, losses_again)
    direct = np.array([float(loss(jnp.asarray(z), pr)) for z in pts])
    np.testing.assert_allclose(losses, direct, rtol=1e-12)
    chosen = [int(np.flatnonzero(np.all(pts == z, axis=1))[0]) for z in zs[1:]]
    assert sorted(losses[chosen]) == sorted(np.sort(losses)[:3])
    offset = pts - z0
    assert np.all(np.abs(offset) <= 1.5)
    assert np.all(offset.min(axis=0) < -1.0) and np.all(offset.max(axis=0) > 1.0)  # the box is filled
    other, _ = screened_points(pr, dataclasses.replace(opt, seed=4))
    assert not np.allclose(other, pts)


def test_twin_noisy_within_two_standard_errors(noisy):
    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    res = fit(pr, FitOptions(optimizer="lm", max_iter=100))
    assert res.converged
    unc = gauss_newton(pr, res.z)
    for j, (n, t) in enumerate(TRUE.items()):
        assert abs(res.values[n] - t) <= 2 * unc.std_error[j], (n, res.values[n], unc.std_error[j])
    assert 0.5 < unc.chi2 / unc.dof < 1.6
    assert np.allclose(np.diag(unc.correlation), 1.0) and np.all(np.abs(unc.correlation) <= 1 + 1e-12)


def test_competing_minimum_is_reported(noisy):
    """competing_minima: another converged start within delta chi2 = 4 of the best but more than 2 se away is
    reported (message and NonIdentifiableWarning); one that is worse by more, or close to the best, is not."""
    import dataclasses

    from calibration.uncertainty import competing_minima

    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    res = fit(pr, FitOptions(optimizer="lm", max_iter=100))
    unc = gauss_newton(pr, res.z)
    j = pr.names.index("body.mass")
    x = dict(pr.physical(res.z))

    def start_at(n_se, dchi2):
        # a fake converged start: body.mass moved by n_se standard errors, its loss dchi2/2 above the best
        z = pr.unconstrained({**x, "body.mass": x["body.mass"] + n_se * unc.std_error[j]})
        return dataclasses.replace(res.best, z=z, loss=res.loss + 0.5 * dchi2, converged=True)

    for n_se, dchi2, flagged in ((3.0, 1.0, True), (3.0, 6.0, False), (1.0, 1.0, False)):
        r = dataclasses.replace(res, starts=[res.best, start_at(n_se, dchi2)])
        u = dataclasses.replace(unc, messages=[])
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", NonIdentifiableWarning)
            msgs = competing_minima(pr, r, u)
        assert bool(msgs) == flagged, (n_se, dchi2, msgs)
        assert len(caught) == len(msgs) and u.messages == msgs
        if flagged:
            assert "start 2" in msgs[0] and "body.mass" in msgs[0] and "+3.0 se" in msgs[0]


def _jittery_response(v, omega, amplitude, settings=None, size=1e-9):
    """toy_response with evaluation noise of relative size `size` in the values only (exact tangents), like a
    model with implicit solves converged to a tolerance."""
    r = toy_response(v, omega, amplitude)
    e = 1.0 + jax.lax.stop_gradient(size * jnp.sin(1e7 * (v.body.damping + v.body.mass + 10.0 * v.leak) + omega))
    return ToyResponse(r.heave * e, r.cushion_pressure * e, r.heave_force * e, r.added_resistance * e, r.k,
                       r.omega_e)


def _rejections(loss_history):
    """Per LM iteration k >= 1: was the trial point evaluated there rejected? (The current point's loss, which
    the history records, is then unchanged.)"""
    return [loss_history[k] == loss_history[k - 1] for k in range(1, len(loss_history))]


def _noisier_response(v, omega, amplitude, settings=None):
    return _jittery_response(v, omega, amplitude, size=1e-6)


def test_lm_stops_at_the_noise_floor_within_se_tol(noisy):
    """A model whose values are noisy to 1e-6 relative (the loss's noise ~1e-3, far above ftol * L): after the
    first rejected step, whose remaining Gauss-Newton step is far below se_tol = 0.01 standard errors, the fit
    stops there, converged, in fewer evaluations than the xtol test needs (se_tol 0), at the noise-free optimum
    to 0.01 standard errors; the noise-free model never stops on this test (it has no rejections there)."""
    exact = fit(make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, initial=START),
                FitOptions(optimizer="lm", max_iter=100))
    assert "noise floor" not in exact.best.reason, exact.best.reason
    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=_noisier_response, initial=START)
    res = fit(pr, FitOptions(optimizer="lm", max_iter=100))
    assert res.converged and "noise floor" in res.best.reason, res.best.reason
    rejections = _rejections(res.best.loss_history)
    assert rejections[-1] and not rejections[-2], res.best.loss_history  # stopped at the first rejection
    assert np.sqrt(2.0 * res.best.decrement_history[-1]) <= 0.01
    xtol_only = fit(pr, FitOptions(optimizer="lm", max_iter=100, se_tol=0.0))
    assert xtol_only.converged and "next Levenberg-Marquardt step" in xtol_only.best.reason
    assert res.iterations < xtol_only.iterations, (res.iterations, xtol_only.iterations)
    se = gauss_newton(pr, res.z, warn=False).std_error
    for j, n in enumerate(TRUE):
        assert abs(res.values[n] - exact.values[n]) <= 0.01 * se[j], (n, res.values[n], exact.values[n])


def test_lm_stops_when_the_model_noise_dominates(noisy):
    """Near the optimum a noisy model makes LM reject every step; the fit stops at the first rejection where
    the Gauss-Newton model predicts a decrease <= ftol * max(L, 1) (not after 12 rejections), and its result
    is the noise-free model's optimum to 1e-3 standard errors."""
    exact = fit(make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, initial=START),
                FitOptions(optimizer="lm", max_iter=100))
    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=_jittery_response, initial=START)
    res = fit(pr, FitOptions(optimizer="lm", max_iter=100))
    assert res.converged and "Gauss-Newton model predicts" in res.best.reason, res.best.reason
    assert res.best.grad_norm > 1e-6  # the gradient test could not have stopped it
    n_rejected = sum(_rejections(res.best.loss_history))
    assert n_rejected < 3, res.best.loss_history
    se = gauss_newton(pr, res.z, warn=False).std_error
    for j, n in enumerate(TRUE):
        assert abs(res.values[n] - exact.values[n]) <= 1e-3 * se[j], (n, res.values[n], exact.values[n])


def test_lm_stops_on_a_negligible_step_when_the_model_noise_dominates(noisy):
    """With the decrement and noise-floor tests off (ftol 0, se_tol 0), the noisy model's rejections double the
    damping until the next step is below xtol (|z| + xtol): converged on the step test (MNT Algorithm 3.16)
    before 12 rejections, at the noise-free optimum to 1e-3 standard errors; with xtol 0 as well it stalls
    (not converged)."""
    exact = fit(make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, initial=START),
                FitOptions(optimizer="lm", max_iter=100))
    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=_jittery_response, initial=START)
    res = fit(pr, FitOptions(optimizer="lm", max_iter=100, ftol=0.0, gtol=0.0, se_tol=0.0))
    assert res.converged and "next Levenberg-Marquardt step" in res.best.reason, res.best.reason
    hist = res.best.loss_history
    n_rejected_at_end = sum(1 for _ in itertools.takewhile(bool, reversed(_rejections(hist))))
    assert n_rejected_at_end < 12, hist
    se = gauss_newton(pr, res.z, warn=False).std_error
    for j, n in enumerate(TRUE):
        assert abs(res.values[n] - exact.values[n]) <= 1e-3 * se[j], (n, res.values[n], exact.values[n])
    stalled = fit(pr, FitOptions(optimizer="lm", max_iter=100, ftol=0.0, gtol=0.0, xtol=0.0, se_tol=0.0))
    assert not stalled.converged and "consecutive rejected" in stalled.best.reason, stalled.best.reason


def test_gauss_newton_std_errors_match_monte_carlo():
    """The spread of fits over noise realisations agrees with the Gauss-Newton standard errors (+-35%)."""
    v = toy_vessel()
    fits, devs = [], []
    for seed in range(24):
        d = synthetic(v, noise=1.0, seed=100 + seed)
        pr = make_problem(d, v, list(TRUE), model=toy_response)
        res = fit(pr, FitOptions(optimizer="lm", max_iter=50))
        fits.append([res.values[n] for n in TRUE])
        se_j = gauss_newton(pr, res.z, warn=False).std_error
        devs.append([(res.values[n] - t) / se_j[j] for j, (n, t) in enumerate(TRUE.items())])
    se = gauss_newton(pr, pr.z0, warn=False).std_error
    spread = np.std(np.array(fits), axis=0, ddof=1)
    np.testing.assert_allclose(spread, se, rtol=0.35)
    # coverage: about 95% of the fits lie within two standard errors of the truth
    assert np.mean(np.abs(np.array(devs)) <= 2.0) >= 0.85


def test_gradient_equals_central_differences(noisy):
    pr = make_problem(noisy, toy_vessel(), list(TRUE) + ["gain=0.2:5"], model=toy_response, initial=START)
    z = jnp.asarray(pr.z0) + 0.05
    value, grad = loss_and_grad(z, pr)
    for i in range(len(z)):
        h = 1e-5
        e = jnp.zeros_like(z).at[i].set(h)
        fd = (loss(z + e, pr) - loss(z - e, pr)) / (2 * h)
        assert abs(float(grad[i]) - float(fd)) <= 1e-6 * max(abs(float(fd)), 1e-3 * float(value)), i
    # the Jacobian used by Gauss-Newton and LM agrees with the reverse-mode gradient
    jac = residual_jacobian(z, pr)
    np.testing.assert_allclose(np.asarray(jac.T @ residuals(z, pr)), np.asarray(grad), rtol=1e-10)


def forward_only_toy(v, omega, amplitude, settings):
    """toy_response with the heave found by a while loop with a data-dependent trip count (a damped fixed-point
    iteration): JAX can differentiate it in forward mode only, like the simulator with adjoint=diffrax.ForwardMode()."""
    r = toy_response(v, omega, amplitude)

    def body(c):
        i, h = c
        return i + 1, h + 0.5 * (r.heave - h)

    _, heave = jax.lax.while_loop(lambda c: jnp.abs(c[1] - r.heave) > 1e-14 * jnp.abs(r.heave) + 1e-300, body,
                                  (0, 0.0 * r.heave))
    return dataclasses.replace(r, heave=heave)


def test_forward_mode_model_has_a_reverse_gradient(noisy):
    """A problem whose settings name the forward adjoint: loss_and_grad (reverse mode) and the optax
    optimisers use dL/dz = J^T r from a forward-mode pass (calibration.problem.loss), equal to the plain
    model's reverse-mode gradient; with the plain loss, reverse mode through the while loop fails."""
    import diffrax

    from jaxses import Settings

    params = list(TRUE) + ["gain=0.2:5"]
    plain = make_problem(noisy, toy_vessel(), params, model=toy_response, initial=START)
    fwd = make_problem(noisy, toy_vessel(), params, model=forward_only_toy,
                       settings=Settings(adjoint=diffrax.ForwardMode()), initial=START)
    z = jnp.asarray(plain.z0) + 0.05
    v0, g0 = loss_and_grad(z, plain)
    v1, g1 = loss_and_grad(z, fwd)
    assert abs(float(v1) - float(v0)) <= 1e-10 * float(v0)
    np.testing.assert_allclose(np.asarray(g1), np.asarray(g0), rtol=1e-8)
    with pytest.raises(ValueError, match="[Rr]everse-mode"):
        jax.grad(lambda zz: 0.5 * jnp.sum(residuals(zz, fwd) ** 2))(z)
    # L-BFGS (optax, reverse-mode gradients) takes the same path on both problems
    opts = FitOptions(optimizer="lbfgs", max_iter=20)
    a = fit(make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, initial=START), opts)
    b = fit(make_problem(noisy, toy_vessel(), list(TRUE), model=forward_only_toy,
                         settings=Settings(adjoint=diffrax.ForwardMode()), initial=START), opts)
    for n in TRUE:
        assert abs(b.values[n] - a.values[n]) <= 1e-6 * abs(a.values[n]), n


def test_amplitude_only_ignores_phases(noisy):
    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, use_phase=False)
    assert pr.n_residuals == len(noisy)
    res = fit(pr, FitOptions(optimizer="lm"))
    assert res.converged


def test_not_identifiable_is_reported(clean):
    v = toy_vessel()
    # `unused` does not enter the model at all
    pr = make_problem(clean, v, list(TRUE) + ["unused"], model=toy_response)
    with pytest.warns(NonIdentifiableWarning, match="unused.*zero sensitivity"):
        unc = gauss_newton(pr, pr.z0)
    assert not unc.identifiable[-1] and np.isinf(unc.std_error[-1]) and unc.identifiable[:3].all()
    # leak and gain enter only as their product: a singular combination
    pr = make_problem(clean, v, list(TRUE) + ["gain"], model=toy_response)
    with pytest.warns(NonIdentifiableWarning, match="near-singular.*leak.*gain|near-singular.*gain.*leak"):
        unc = gauss_newton(pr, pr.z0)
    assert not unc.identifiable[2] and not unc.identifiable[3] and unc.identifiable[:2].all()


class _Stop(Exception):
    pass


@pytest.mark.parametrize("optimizer", ["lbfgs", "adam", "lm"])
def test_resume_equals_uninterrupted(tmp_path, noisy, optimizer):
    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    kw = dict(optimizer=optimizer, max_iter=25, starts=2, gtol=1e-12, ftol=0.0, learning_rate=0.05,
              checkpoint_every=4)
    first, second = (11, 10) if optimizer != "lm" else (3, 2)
    ref = fit(pr, FitOptions(**kw))

    ck = str(tmp_path / f"{optimizer}.npz")

    def interrupt_at(start, iteration, exc):
        def cb(info):
            if info["start"] == start and info["iteration"] == iteration:
                raise exc
        return cb

    # Ctrl-C in the first start: the checkpoint is written on the way out
    with pytest.raises(KeyboardInterrupt):
        fit(pr, FitOptions(**kw, checkpoint=ck), callback=interrupt_at(0, first, KeyboardInterrupt()))
    # a hard failure in the second start: only the last periodic (or start-of-run) checkpoint survives
    with pytest.raises(_Stop):
        fit(pr, FitOptions(**kw, checkpoint=ck, resume=True), callback=interrupt_at(1, second, _Stop()))
    assert not [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    res = fit(pr, FitOptions(**kw, checkpoint=ck, resume=True))
    assert len(res.starts) == 2
    for a, b in zip(ref.starts, res.starts):
        np.testing.assert_array_equal(a.z, b.z)
        assert a.loss == b.loss and a.iterations == b.iterations
        assert a.loss_history == b.loss_history
    # a finished checkpoint resumes to the same result at once
    again = fit(pr, FitOptions(**kw, checkpoint=ck, resume=True))
    np.testing.assert_array_equal(again.z, ref.z)


def test_checkpoint_of_another_problem_is_refused(tmp_path, noisy):
    ck = str(tmp_path / "c.npz")
    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    fit(pr, FitOptions(optimizer="lm", max_iter=3, checkpoint=ck, checkpoint_every=1))
    other = make_problem(noisy, toy_vessel(), ["body.mass", "leak"], model=toy_response)
    with pytest.raises(CheckpointMismatch, match="different"):
        fit(other, FitOptions(optimizer="lm", max_iter=3, checkpoint=ck, resume=True))
    with pytest.raises(CheckpointMismatch):
        fit(pr, FitOptions(optimizer="lm", max_iter=4, checkpoint=ck, resume=True))


def test_bounds_hold_during_fit(clean):
    # an upper bound below the truth: the fit ends on the bound side, never beyond it
    pr = make_problem(clean, toy_vessel(), ["body.damping=1:35", "body.mass", "leak"], model=toy_response,
                      initial={"body.damping": 30.0})
    res = fit(pr, FitOptions(optimizer="lbfgs", max_iter=60))
    assert 1.0 < res.values["body.damping"] < 35.0
    assert res.values["body.damping"] > 34.0


# ----------------------------------------------------------------------------------------------------
# Levenberg-Marquardt on problems with known answers: a linear least-squares fit (closed form) and
# Rosenbrock's function as least squares, r = (10 (x2 - x1^2), 1 - x1), minimum (1, 1) (Madsen, Nielsen &
# Tingleff 2004, section 3.2; Nocedal & Wright 2006, section 10.3).


class Plain(eqx.Module):
    speed: jax.Array
    a: jax.Array
    b: jax.Array
    experiment: str = eqx.field(static=True, default="free")
    name: str = eqx.field(static=True, default="PLAIN")


class PlainResponse(eqx.Module):
    heave: jax.Array
    k: jax.Array


def _plain_problem(model, omegas, values, start):
    rows = [dict(vessel="PLAIN", experiment="free", speed=0.0, omega=float(w), amplitude=0.01, quantity="heave",
                 value=float(y), phase=0.0, uncertainty=1.0) for w, y in zip(omegas, values)]
    f = lambda x: jnp.asarray(x, dtype=float)  # noqa: E731
    v = Plain(f(0.0), f(start[0]), f(start[1]))
    # unbounded parameters with unit scale: z = x, so the residuals of a linear model are linear in z
    return make_problem(TankData.from_rows(rows), v, [ParameterSpec("a"), ParameterSpec("b")], model=model)


def _line(v, omega, amplitude):
    return PlainResponse((v.a + v.b * omega) + 0j, omega**2 / 9.81)


def _rosenbrock(v, omega, amplitude):
    r = jnp.where(omega < 2.0, 10.0 * (v.b - v.a**2), 1.0 - v.a)
    return PlainResponse(r + 0j, omega**2 / 9.81)


def test_lm_solves_linear_least_squares_in_one_step():
    """Residuals linear in z: with a small start damping (lm_tau 1e-10) the first step is the Gauss-Newton
    step, which is the exact minimiser, and the Gauss-Newton decrement at the new point stops the fit: one
    iteration (two evaluations), whose result is the closed form (normal equations) to 1e-8 (the step is
    damped by 1e-10: measured 8e-10). The default lm_tau 1e-6 takes 2 (measured 2026-12-17, 3e-11 from the
    closed form); the LM before Nielsen's damping (start damping 1e-3, no decrement test at accepted points)
    took 5 with gtol 0. (max_step 10: the start is 2.5 away, beyond the default trust radius.)"""
    w = np.linspace(0.5, 3.0, 7)
    rng = np.random.default_rng(0)
    y = 2.0 + 3.0 * w + 0.1 * rng.standard_normal(w.size)
    exact = np.linalg.lstsq(np.stack([np.ones_like(w), w], axis=1), y, rcond=None)[0]
    pr = _plain_problem(_line, w, y, (0.5, 0.5))
    res = fit(pr, FitOptions(optimizer="lm", lm_tau=1e-10, max_step=10.0, gtol=0.0))
    assert res.converged and res.iterations == 1, (res.iterations, res.best.reason)
    assert "Gauss-Newton model predicts" in res.best.reason
    np.testing.assert_allclose([res.values["a"], res.values["b"]], exact, rtol=1e-8)
    res = fit(pr, FitOptions(optimizer="lm", max_step=10.0, gtol=0.0))
    assert res.converged and res.iterations <= 2, (res.iterations, res.best.loss_history)
    np.testing.assert_allclose([res.values["a"], res.values["b"]], exact, rtol=1e-9)


def _cube(v, omega, amplitude):
    return PlainResponse(v.a**3 + v.b * omega + 0j, omega**2 / 9.81)


def test_lm_rejection_raises_the_damping_to_the_weakest_eigenvalue():
    """a^3 + b w fitted from (0.5, 0): the first Gauss-Newton step overshoots (a -> 11) and is rejected. With
    the damping raised to at least lambda_min of the scaled J^T J after a rejection the fit's first accepted
    point comes after 3 rejections (13 evaluations in all); with Nielsen's doubling alone from mu_0 = 1e-6 the
    next trial steps repeat the rejected one to within mu / lambda_min, and it took 7 (20 evaluations;
    measured with the floor removed). The optimum (2, 1) to 1e-6 either way."""
    w = np.array([0.5, 1.0, 2.0, 3.0])
    pr = _plain_problem(_cube, w, 8.0 + 1.0 * w, (0.5, 0.0))
    res = fit(pr, FitOptions(optimizer="lm", max_iter=100, max_step=100.0))
    h = res.best.loss_history
    rejected_first = _rejections(h).index(False)
    assert res.converged, res.best.reason
    np.testing.assert_allclose([res.values["a"], res.values["b"]], [2.0, 1.0], atol=1e-6)
    assert rejected_first <= 3, h


def test_lm_rosenbrock_iterations_and_optimum():
    """Rosenbrock as least squares from (-1.2, 1): the minimum (1, 1) to 1e-8 and SciPy's least_squares
    (trf, exact Jacobian) optimum to 1e-8; iterations (accepted and rejected trial points) <= 35: 26 with
    the default lm_tau 1e-6 and the damping raised to lambda_min after a rejection (6 rejections; without
    that floor 30, 9 rejections), against 25 function evaluations of SciPy trf; the narrow curved valley
    (and max_step 0.5) keeps any damped Gauss-Newton method near these counts, so this guards against a
    broken damping, not for speed."""
    import scipy.optimize

    pr = _plain_problem(_rosenbrock, [1.0, 3.0], [0.0, 0.0], (-1.2, 1.0))
    res = fit(pr, FitOptions(optimizer="lm", max_iter=100, gtol=1e-10, ftol=1e-20))
    x = [res.values["a"], res.values["b"]]
    ls = scipy.optimize.least_squares(lambda x: [10 * (x[1] - x[0] ** 2), 1 - x[0]], [-1.2, 1.0],
                                      jac=lambda x: [[-20 * x[0], 10.0], [-1.0, 0.0]])
    msg = (res.iterations, ls.nfev, res.best.reason)
    assert res.converged, msg
    np.testing.assert_allclose(x, [1.0, 1.0], atol=1e-8)
    np.testing.assert_allclose(x, ls.x, atol=1e-8)
    assert res.iterations <= 35, msg


def test_parameter_lookup_is_jaxses_own():
    """calibration.parameters looks parameters up with jaxses.get_parameter / jaxses.set_parameters (one
    dotted-name rule): the same leaf, the same error for a missing field, the same replaced tree; it only adds
    that a fitted parameter is a scalar."""
    import jaxses

    v = toy_vessel()
    for name in ("body.mass", "environment.g", "leak", "speed"):
        assert get_parameter(v, name) is jaxses.get_parameter(v, name)
    for bad in ("body.nope", "nope.mass"):
        with pytest.raises(KeyError) as ours:
            get_parameter(v, bad)
        with pytest.raises(KeyError) as theirs:
            jaxses.get_parameter(v, bad)
        assert str(ours.value) == str(theirs.value)
    a = set_parameters(v, {"body.mass": 7.0, "leak": 0.25})
    b = jaxses.set_parameters(v, {"body.mass": 7.0, "leak": 0.25})
    assert bool(eqx.tree_equal(a, b))
    with pytest.raises(KeyError, match="not a scalar"):
        get_parameter(eqx.tree_at(lambda t: t.leak, v, jnp.ones(3)), "leak")


def test_amplitude_from_steepness_uses_the_finite_depth_wavenumber():
    """A row given by its steepness kA is simulated at A = kA / k with k = jaxses.waves.wavenumber at the
    vessel's depth (here h = 2 m, where k differs from omega^2/g by up to 30 %)."""
    from jaxses.waves import wavenumber

    class DepthEnv(eqx.Module):
        g: jax.Array
        rho_water: jax.Array
        depth: float = eqx.field(static=True, default=2.0)

    v = dataclasses.replace(toy_vessel(), environment=DepthEnv(jnp.asarray(9.81), jnp.asarray(1025.0)))
    omega = np.array([1.0, 2.0, 3.0])
    d = TankData.from_rows([dict(vessel="TOY", experiment="free", speed=2.0, omega=w, steepness=0.02,
                                 quantity="heave", value=0.01, uncertainty=0.001) for w in omega], depth=2.0)
    pr = make_problem(d, v, ["leak"], model=toy_response)
    k = np.asarray(wavenumber(jnp.asarray(omega), 2.0, 9.81))
    assert np.max(np.abs(k / (omega**2 / 9.81) - 1.0)) > 0.1
    np.testing.assert_allclose(np.asarray(pr.groups[0].row_amplitude), 0.02 / k, rtol=1e-14)


def test_ftol_defaults_to_the_model_s_own(noisy):
    """FitOptions(ftol=None), the default, is resolved per problem (calibration.fit.default_ftol): 1e-12 for a
    model without evaluation noise, SIMULATOR_FTOL = 1e-9 for one differentiated in forward mode (the
    time-domain simulator, whose loss is smooth to about 1e-8); the fit records the value it used, and a
    given ftol is kept."""
    from calibration.fit import LINEAR_FTOL, SIMULATOR_FTOL, default_ftol

    noisy = noisy.select(noisy.quantity != "added_resistance")
    plain = make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    fwd = make_problem(noisy, toy_vessel(), list(TRUE), model=ForwardModel(toy_response, forward_mode=True),
                       initial=START)
    assert (default_ftol(plain), default_ftol(fwd)) == (LINEAR_FTOL, SIMULATOR_FTOL) == (1e-12, 1e-9)
    assert FitOptions().ftol is None
    assert fit(fwd, FitOptions(max_iter=3)).options.ftol == SIMULATOR_FTOL
    assert fit(plain, FitOptions(max_iter=3)).options.ftol == LINEAR_FTOL
    assert fit(fwd, FitOptions(max_iter=3, ftol=1e-5)).options.ftol == 1e-5
    with pytest.raises(ValueError, match="ftol"):
        FitOptions(ftol=-1.0)


def test_forward_model_declares_what_plain_functions_do_not(noisy):
    """A model's properties come from its ForwardModel record, not from attributes on a function: a plain
    function is a model with both flags off (an attribute on it is not read); forward_mode=True makes the
    problem run with the forward adjoint; linear_in_amplitude=True evaluates one condition per frequency at
    A = 1 (test_model_linear_in_amplitude_runs_once_per_frequency checks the residuals) and step control at
    most rtol 1e-8, atol 1e-10 (calibration.problem.FORWARD_MODE_RTOL); the shipped models
    declare theirs; anything else is refused by name."""
    import diffrax

    from calibration.models import get_model
    from calibration.problem import forward_mode

    def flagged(v, omega, amplitude, settings=None):
        return toy_response(v, omega, amplitude, settings)

    flagged.linear_in_amplitude = True                 # the old contract: no longer read
    noisy = noisy.select(noisy.quantity != "added_resistance")
    assert all(not g.linear_in_amplitude for g in make_problem(noisy, toy_vessel(), list(TRUE), model=flagged).groups)

    plain = make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    assert plain.model == ForwardModel(toy_response) and not forward_mode(plain)
    assert all(not g.linear_in_amplitude for g in plain.groups)
    fwd = make_problem(noisy, toy_vessel(), list(TRUE), model=ForwardModel(toy_response, forward_mode=True),
                       initial=START)
    assert forward_mode(fwd) and isinstance(fwd.settings.adjoint, diffrax.ForwardMode)
    # the step control of a forward-mode fit is at most FORWARD_MODE_RTOL / ATOL (the tangents' error is
    # not controlled); tighter settings stay
    from calibration.problem import FORWARD_MODE_ATOL, FORWARD_MODE_RTOL
    from jaxses import Settings

    assert (fwd.settings.rtol, fwd.settings.atol) == (FORWARD_MODE_RTOL, FORWARD_MODE_ATOL) == (1e-8, 1e-10)
    tight = make_problem(noisy, toy_vessel(), list(TRUE), model=ForwardModel(toy_response, forward_mode=True),
                         settings=Settings(rtol=1e-10, atol=1e-12, n_periods=5), initial=START)
    assert (tight.settings.rtol, tight.settings.atol, tight.settings.n_periods) == (1e-10, 1e-12, 5)
    lin = make_problem(noisy, toy_vessel(), list(TRUE), model=ForwardModel(toy_response, linear_in_amplitude=True),
                       initial=START)
    assert all(g.linear_in_amplitude for g in lin.groups)
    assert np.all(np.asarray(lin.groups[0].amplitude) == 1.0)
    assert get_model("linear")[0].linear_in_amplitude and not get_model("linear")[0].forward_mode
    assert get_model("nonlinear")[0].forward_mode and not get_model("nonlinear")[0].linear_in_amplitude
    with pytest.raises(ValueError, match="model must be a ForwardModel or a function"):
        make_problem(noisy, toy_vessel(), list(TRUE), model="linear", initial=START)


def _stops(v, omega, limit):
    """True where the stand-in 'stops' (test-only): above 8.5 rad/s while body.mass < limit [kg]."""
    return (omega > 8.5) & (v.body.mass < limit)


def toy_stopping_below_95(v, omega, amplitude, settings=None):
    """toy_response with no result (NaN) above 8.5 rad/s while body.mass < 95 kg: leaves its range at the
    start (mass 90), not at the truth (100)."""
    r = toy_response(v, omega, amplitude, settings)
    return jax.tree_util.tree_map(lambda x: jnp.where(_stops(v, omega, 95.0), jnp.nan, x), r)


def toy_stopping_below_105(v, omega, amplitude, settings=None):
    """As toy_stopping_below_95 but below 105 kg: the truth (100) too leaves its range above 8.5 rad/s."""
    r = toy_response(v, omega, amplitude, settings)
    return jax.tree_util.tree_map(lambda x: jnp.where(_stops(v, omega, 105.0), jnp.nan, x), r)


def test_stopped_conditions_are_left_out_and_taken_back(clean):
    """calibration.fit, Conditions that stop: from the start (mass 90) the 9 rad/s conditions have no result;
    they are left out, the start fits the rest, reaches mass > 95 where they run, takes them back and ends
    at the noise-free truth, with every row in the loss, the same optimum as the model that never stops.
    Where they stop also at the truth (below 105 kg) they stay out and are named; their rows carry no
    weight (the optimum is that of the data without them) and dof counts only the rows in the loss."""
    from calibration.problem import conditions_of

    full = make_problem(clean, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    ref = fit(full, FitOptions(optimizer="lm", max_iter=100, gtol=1e-10))
    pr = make_problem(clean, toy_vessel(), list(TRUE), model=toy_stopping_below_95, initial=START)
    assert not np.isfinite(float(loss(pr.z0, pr)))
    res = fit(pr, FitOptions(optimizer="lm", max_iter=100, gtol=1e-10))
    assert res.converged and res.left_out == [], res.best.notes
    assert len(res.best.notes) == 2
    assert "4 conditions (8 rows: captive omega = 9 rad/s, A = 0.01 m; captive omega = 9 rad/s, A = 0.02 m; " \
        "free omega = 9 rad/s, A = 0.01 m; free omega = 9 rad/s, A = 0.02 m) left out" in res.best.notes[0], \
        res.best.notes
    assert "run here and were taken back" in res.best.notes[1], res.best.notes
    for n, t in TRUE.items():
        assert abs(res.values[n] - t) / t < 1e-8 and abs(res.values[n] - ref.values[n]) / t < 1e-8
    # refused as before where asked
    from calibration.fit import NonFiniteLoss

    with pytest.raises(NonFiniteLoss):
        fit(pr, FitOptions(optimizer="lm", max_iter=100, leave_out_stopped=False))

    stays = make_problem(clean, toy_vessel(), list(TRUE), model=toy_stopping_below_105, initial=START)
    out = fit(stays, FitOptions(optimizer="lm", max_iter=100, gtol=1e-10))
    nine = np.flatnonzero(clean.omega > 8.5)
    assert out.converged and out.left_out == sorted(nine.tolist())
    assert [(c["experiment"], c["amplitude"], c["rows"]) for c in conditions_of(clean, out.left_out)] == \
        [("captive", 0.01, 1), ("captive", 0.02, 1), ("free", 0.01, 3), ("free", 0.02, 3)]
    assert "left out at the end" in out.best.notes[-1]
    kept = make_problem(clean.select(clean.omega < 8.5), toy_vessel(), list(TRUE), model=toy_response,
                        initial=START)
    alone = fit(kept, FitOptions(optimizer="lm", max_iter=100, gtol=1e-10))
    for n in TRUE:
        assert abs(out.values[n] - alone.values[n]) / TRUE[n] < 1e-8
    fitted = out.problem(stays)
    assert fitted.n_residuals == kept.n_residuals < full.n_residuals
    assert float(loss(jnp.asarray(out.z), fitted)) < 1e-16


def test_resume_with_left_out_conditions_equals_uninterrupted(tmp_path, noisy):
    """A checkpoint holds the rows in the loss: a fit interrupted after leaving the 9 rad/s conditions out
    resumes to the uninterrupted result, bit for bit."""
    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=toy_stopping_below_95, initial=START)
    kw = dict(optimizer="lm", max_iter=40, gtol=1e-12, checkpoint_every=1)
    ref = fit(pr, FitOptions(**kw))
    ck = str(tmp_path / "c.npz")

    def cb(info):
        # after iteration 1, with the conditions out: they are taken back at iteration 2 (an accepted point)
        if info["iteration"] >= 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        fit(pr, FitOptions(**kw, checkpoint=ck), callback=cb)
    res = fit(pr, FitOptions(**kw, checkpoint=ck, resume=True))
    assert len(ref.best.notes) == 2 and "iteration 2:" in ref.best.notes[1], ref.best.notes
    np.testing.assert_array_equal(res.z, ref.z)
    assert res.best.notes == ref.best.notes and res.left_out == ref.left_out
    np.testing.assert_array_equal(res.best.loss_history, ref.best.loss_history)  # the first is NaN in both


_A40 = jnp.asarray(np.random.default_rng(0).standard_normal((40, 40))) + 40.0 * jnp.eye(40)


def toy_with_a_solve(v, omega, amplitude, settings=None):
    """toy_response whose heave passes through a complex 40 x 40 solve (as the simulator's warm start does;
    identity in value: the solve of M x = M 1 is 1)."""
    r = toy_response(v, omega, amplitude, settings)
    m = omega * _A40 + 1j * jnp.eye(40)
    x = jnp.linalg.solve(m, m @ jnp.ones(40, dtype=complex))
    return eqx.tree_at(lambda q: q.heave, r, r.heave * jnp.mean(x))


def test_conditions_on_a_cpu_give_lapack_no_batch_it_splits(clean):
    """The calibration's conditions are mapped as jaxses maps runs (jaxses.sweep.map_runs: one after another on
    a CPU), so the residual + Jacobian graph has no batched LAPACK call that jaxlib would split over its thread
    pool, where two at once deadlock a two-core machine (tests/lapack_batches.py); its 32 conditions vmapped
    would give 32 x 3 x 40^3 FLOP in one call."""
    from lapack_batches import lapack_calls, split_calls

    from calibration.problem import evaluate

    pr = make_problem(clean, toy_vessel(), list(TRUE), model=toy_with_a_solve, initial=START)
    text = evaluate.lower(pr.z0, pr).as_text()
    assert any(c[2] == 3 * 40**3 for c in lapack_calls(text))  # the solve is there
    assert split_calls(text) == []
    ref = make_problem(clean, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    np.testing.assert_allclose(residuals(pr.z0, pr), residuals(ref.z0, ref), rtol=1e-9, atol=1e-9)
