"""Calibration with the real simulator (jaxses.response) on the shipped synthetic data sets.

Fast by default: the shipped sets load and validate against their vessels. Marked slow (each compiles the
model named in the set's sidecar -- the linear one for the shipped sets -- under jax.jacfwd, 5-15 minutes on
two shared cores): the loss
gradient against central finite differences, the noise-free twin experiment (parameters recovered to 1e-4),
the shipped noisy sets fitted by `jaxses calibrate` within two standard errors of the documented truth, and
resume == uninterrupted.
"""

import functools
import json
import os

import jax.numpy as jnp
import numpy as np
import pytest

import calibration
import jaxses
from calibration.make_datasets import DATASETS, synthesize
from calibration.models import get_model
from calibration.parameters import get_parameter
from calibration.problem import evaluate, frequency_range, loss_and_grad, make_problem

DATA = os.path.join(os.path.dirname(calibration.__file__), "data")


@functools.cache
def _vessel(name):
    return calibration.load_vessel(name)


def _settings(data):
    """jaxses.Settings for the nonlinear model, None for the linear one (it has none)."""
    if data.metadata.get("model", "nonlinear") != "nonlinear":
        return None
    from jaxses import Settings

    return Settings(**data.metadata["settings"])


@pytest.mark.parametrize("name", sorted(DATASETS))
def test_shipped_dataset_loads_and_documents_its_truth(name):
    spec = DATASETS[name]
    vessel = _vessel(spec.vessel)
    rng = frequency_range(vessel)
    csv = calibration.load_csv(os.path.join(DATA, f"{name}.csv"), vessel_name=vessel.name, omega_range=rng)
    nc = calibration.load_netcdf(os.path.join(DATA, f"{name}.nc"), vessel_name=vessel.name, omega_range=rng)
    md = csv.metadata
    # a condition whose run stopped is dropped with all its rows and named in the sidecar
    dropped = {(d["omega"], d[spec.by]) for d in md.get("dropped_conditions", [])}
    level = csv.amplitude if spec.by == "amplitude" else csv.steepness
    assert not dropped & {(float(w), float(a)) for w, a in zip(csv.omega, level)}
    n_conditions = len(spec.omega) * len(spec.levels) - len(dropped)
    assert len(csv) == len(nc) == n_conditions * len(spec.quantities)
    np.testing.assert_allclose(csv.value, nc.value, rtol=1e-9)
    assert md["synthetic"] is True and "SYNTHETIC" in md["description"]
    assert set(md["true_parameters"]) == set(spec.factors)
    assert set(md["fit_parameters"]) == set(spec.params) == set(md["start_parameters"])
    assert set(spec.params) <= set(spec.factors)
    for n, f in spec.factors.items():
        assert md["true_parameters"][n] == pytest.approx(f * float(get_parameter(vessel, n)))  # a vessel parameter
    for n in spec.params:
        assert md["start_parameters"][n] == pytest.approx(float(get_parameter(vessel, n)))
    assert np.all(csv.uncertainty > 0) and set(csv.experiment) == {spec.experiment}
    # phases exactly where the spec says a tank measures them
    np.testing.assert_array_equal(np.isfinite(csv.phase), np.isin(csv.quantity, spec.phases))
    # the matrix's conditions, less the dropped ones (a frequency stopped at every level is absent)
    kept = {(float(w), float(a)) for a in spec.levels for w in spec.omega} - dropped
    assert {(float(w), float(a)) for w, a in zip(csv.omega, level)} == kept


def _small(name, n_omega=2):
    """The first level and n_omega frequencies of a shipped set (a cheap problem for gradient checks)."""
    spec = DATASETS[name]
    data = calibration.load_csv(os.path.join(DATA, f"{name}.csv"))
    lev = data.amplitude if spec.by == "amplitude" else data.steepness
    keep = np.isin(data.omega, spec.omega[:n_omega]) & (lev == spec.levels[-1])
    return data.select(keep)


@pytest.mark.slow
def test_loss_gradient_equals_central_differences_jaxses():
    data = _small("dutses_captive")
    vessel = _vessel("DUTSES")
    md = data.metadata
    model, prepare = get_model(md["model"])
    # the set's truth factors: the sidecar's two fitted parameters and the stern coefficient (not fitted there,
    # calibration/data/README.md), so that every leakage coefficient's gradient is checked through the loss
    pr = make_problem(data, vessel, list(DATASETS["dutses_captive"].factors), settings=_settings(data), model=model,
                      prepare=prepare, initial=md["start_parameters"])
    z = jnp.asarray(pr.z0)
    value, grad = loss_and_grad(z, pr)  # reverse mode

    def f(zz):  # the loss through the forward-mode `evaluate` (the same compiled function at every point)
        r = evaluate(zz, pr)[1]
        return 0.5 * float(jnp.sum(r**2))

    jac, r, _ = evaluate(z, pr)
    errs = []
    for i in range(len(z)):
        # h = 1e-3 in z: the linear model's central differences in the state (calibration.models) leave an
        # evaluation noise of about 3e-10 of L, which dominates the reference below h ~ 3e-4 (relative errors
        # measured at h = 1e-3 are in the print below)
        h = 1e-3
        e = jnp.zeros_like(z).at[i].set(h)
        fd = (f(z + e) - f(z - e)) / (2 * h)
        errs.append(abs(float(grad[i]) - fd) / max(abs(fd), 1e-8 * float(value)))
    print("relative gradient errors vs central differences:", errs)
    assert max(errs) < 1e-5
    np.testing.assert_allclose(np.asarray(jac.T @ r), np.asarray(grad), rtol=1e-9)


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(DATASETS))
def test_shipped_set_is_what_its_script_makes(name):
    """`python -m calibration.make_datasets` remakes each shipped file with the current simulator: values,
    phases and uncertainties equal the shipped CSV (rel 1e-6, 1e-6 rad; a simulator change that moved
    the data, or a script that no longer runs, fails here)."""
    from calibration.tankdata import load

    made, _ = synthesize(DATASETS[name])
    shipped = load(os.path.join(DATA, f"{name}.csv"))
    assert len(made) == len(shipped)
    for field in ("value", "uncertainty"):
        a, b = np.asarray(getattr(made, field)), np.asarray(getattr(shipped, field))
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-9 * np.abs(b).max(), err_msg=f"{name} {field}")
    pa, pb = np.asarray(made.phase), np.asarray(shipped.phase)
    assert np.array_equal(np.isnan(pa), np.isnan(pb))
    d = np.angle(np.exp(1j * (pa[~np.isnan(pa)] - pb[~np.isnan(pb)])))
    assert np.all(np.abs(d) < 1e-6), (name, np.abs(d).max())


@pytest.mark.slow
@pytest.mark.parametrize("name", ["dutses_captive", "dutses_captive_nonlinear", "hydroses_free_nonlinear"])
def test_twin_noise_free_recovers_parameters_jaxses(name):
    """The set's matrix at every other frequency, made without noise by the model that fits it, fitted from
    the sidecar's start: every parameter within 1e-4 of the truth. A truth factor the set does not fit
    (dutses_captive's stern coefficient, calibration/data/README.md) is held at its true value: held at the
    vessel's 0.61 instead of 0.488 it leaves the fit's minimum at L = 1.6e-3, the bow coefficient 8.0e-4 and
    the fan slope 2.6e-3 from the truth (measured; a model error, not a recovery failure). Conditions that
    stop at the start are left out until the fit reaches values where they run, then taken back
    (calibration.fit, Conditions that stop): none is left out at the end. Measured on 2 cores: dutses_captive
    (linear, 2 parameters) 9.8e-11 and 7.1e-10 in 9 iterations, 205 s; dutses_captive_nonlinear (8 conditions,
    4 parameters; the A = 0.04 m, 2 rad/s one stops, the cushion pressure below ambient, and is taken back at
    iteration 2) 8.4e-8 - 1.3e-6 in 5 iterations, 447 s alone; hydroses_free_nonlinear (12 conditions, 3
    parameters, with the stern bag's length; kA 0.10 at 0.8 rad/s stops, taken back at iteration 2) 6e-9 -
    6e-7 in 5, 16.6 minutes, measured before the gap smoothing's band (calibration/data/README.md)."""
    spec = DATASETS[name]
    data, vessel = synthesize(spec, noise=False)
    keep = np.isin(data.omega, spec.omega[::2])
    data = data.select(keep)
    model, prepare = get_model(spec.model)
    truth = data.metadata["true_parameters"]
    held = {n: v for n, v in truth.items() if n not in spec.params}
    if held:
        vessel = jaxses.set_parameters(vessel, held)
    pr = make_problem(data, vessel, spec.params, settings=_settings(data), model=model, prepare=prepare,
                      initial=data.metadata["start_parameters"])
    res = calibration.fit(pr, calibration.FitOptions(optimizer="lm", max_iter=60, gtol=1e-10))
    rel = {n: abs(res.values[n] - truth[n]) / abs(truth[n]) for n in spec.params}
    print(name, "twin noise-free relative errors:", rel, res.iterations, "iterations;", res.best.reason,
          res.best.notes)
    assert res.left_out == []
    assert max(rel.values()) < 1e-4


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(DATASETS))
def test_cli_fits_shipped_set_within_two_standard_errors(name, tmp_path):
    """`jaxses calibrate` as a naval architect would run it: the sidecar's parameters, LM, 6 starts (1 for a
    nonlinear set; a second minimum within delta chi^2 < 4 would be reported as a warning and fail here); every
    parameter within two standard errors of the truth and chi^2 a plausible chi^2(dof) draw."""
    from calibration.cli import main

    spec = DATASETS[name]
    out = tmp_path / name
    # a nonlinear set: one start (and the nonlinear model's own ftol, calibration.fit.SIMULATOR_FTOL); 35-120 s
    # per LM iteration on 2 cores, 7-8 iterations to the noise-floor stop, 12-20 min a set (calibration/data/README.md)
    starts = "6" if spec.model == "linear" else "1"
    rc = main([os.path.join(DATA, f"{name}.csv"), "--vessel", spec.vessel, "--params", *spec.params,
               "--optimizer", "lm", "--max-iter", "60", "--starts", starts, "--out", str(out), "--quiet"])
    assert rc == 0
    rep = json.loads((out / "report.json").read_text())
    assert rep["converged"] and rep["iterations"] <= 60
    assert rep["warnings"] == []  # every fitted parameter identifiable (else "within 2 se" says nothing)
    for row in rep["parameters"]:
        print(name, row["name"], row["value"], row["std_error"], row["true"], row["deviation"])
        assert row["true"] is not None and np.isfinite(row["std_error"]) and row["std_error"] > 0
        assert abs(row["deviation"]) <= 2.0
    # the stated uncertainties are the noise's: chi^2 must be a plausible draw of chi^2(dof) (central 99.9 %)
    from scipy.stats import chi2

    lo, hi = chi2.ppf([5e-4, 1 - 5e-4], rep["dof"])
    print(name, "chi2", rep["chi2"], "dof", rep["dof"], "99.9% interval", lo, hi)
    assert lo <= rep["chi2"] <= hi
    assert (out / f"{spec.vessel.lower()}_fitted.toml").exists()
    fitted = _vessel(str(out / f"{spec.vessel.lower()}_fitted.toml"))
    for row in rep["parameters"]:
        assert float(get_parameter(fitted, row["name"])) == pytest.approx(row["value"], rel=1e-12)


@pytest.mark.slow
def test_resume_equals_uninterrupted_jaxses(tmp_path):
    data = _small("dutses_captive")
    md = data.metadata
    model, prepare = get_model(md["model"])
    pr = make_problem(data, _vessel("DUTSES"), md["fit_parameters"], settings=_settings(data), model=model,
                      prepare=prepare, initial=md["start_parameters"])
    kw = dict(optimizer="lm", max_iter=6, gtol=0.0, ftol=0.0, checkpoint_every=2)
    ref = calibration.fit(pr, calibration.FitOptions(**kw))
    ck = str(tmp_path / "ck.npz")

    def stop(info):
        if info["iteration"] == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        calibration.fit(pr, calibration.FitOptions(**kw, checkpoint=ck), callback=stop)
    res = calibration.fit(pr, calibration.FitOptions(**kw, checkpoint=ck, resume=True))
    np.testing.assert_array_equal(res.z, ref.z)
    assert res.best.loss_history == ref.best.loss_history


def test_calibration_imports_jaxses_directly_and_no_private_names():
    """Every calibration module imports what it uses by its public name (no `from x import _name`, no
    indirection module looking jaxses up), so a helper has one home and one name."""
    import ast
    import pathlib

    offenders = []
    for f in sorted(pathlib.Path(calibration.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module != "__future__":
                offenders += [f"{f.name}: from {node.module or '.'} import {a.name}" for a in node.names
                              if a.name.startswith("_")]
    assert not offenders, offenders
    assert calibration.load_vessel is __import__("jaxses").load_vessel


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(n for n, s in DATASETS.items() if s.experiment == "free"))
def test_free_sets_are_made_about_a_stable_equilibrium(name):
    """A linear steady response is physical only about a stable equilibrium: every eigenvalue of the
    calm-water Jacobian of a free-sailing set's true vessel but its structural zeros (the coupling's
    reference states, the C_inf integrators' conserved offsets) has a negative real part (the DUTSES plates,
    without hull hydrodynamics, fail this when free: +0.15 +- 4.89i rad/s, so no DUTSES free set ships)."""
    import dataclasses

    import jax

    from calibration.make_datasets import true_values
    from jaxses import load_vessel, set_parameters
    from jaxses.dynamics import layout_of, make_forcing
    from jaxses.equilibrium import equilibrium
    from jaxses.hull_cushion import N_REFERENCE
    from jaxses.linear import calm_jacobian

    spec = DATASETS[name]
    vessel = load_vessel(spec.vessel)
    vessel = dataclasses.replace(set_parameters(vessel, true_values(spec, vessel)), experiment="free")
    eq = equilibrium(vessel)
    f = make_forcing(vessel, 1.0, 0.0, mode="free", bag_guess=eq.bag_solution)
    J = np.asarray(jax.jit(calm_jacobian)(vessel, f, eq))
    # Structural zero eigenvalues, no modes of the vessel: the hull-cushion coupling's reference states
    # (docs/design.md 3.2.3) are constants (zero rows of J; the others are the eigenvalues of the rest), and
    # each C_inf integrator x_I' = v repeats eta' = v, so x_I - eta is conserved (docs/design.md 3.1.2)
    layout = layout_of(vessel)
    keep = np.ones(J.shape[0], bool)
    keep[layout.i_coupling:layout.i_coupling + (N_REFERENCE if layout.n_coupling else 0)] = False
    assert not np.any(J[~keep])
    ev = np.linalg.eigvals(J[np.ix_(keep, keep)])
    rad = vessel.hulls.radiation
    conserved = np.argsort(np.abs(ev))[:0 if rad is None else rad.n_integrators]
    assert np.all(np.abs(ev[conserved]) < 1e-9), ev[conserved]
    ev = np.delete(ev, conserved)
    assert np.max(ev.real) < 0.0, ev[np.argsort(-ev.real)][:4]


@pytest.mark.slow
@pytest.mark.parametrize("name, omegas", [("DUTSES", (2.0, 4.0, 6.0)), ("HYDROSES", (0.3, 0.6, 1.0))])
def test_linear_model_by_differences_equals_forward_mode(name, omegas):
    """calibration.models.linear_model (J and F_hat by central differences of the right-hand side) equals
    the forward-mode linear model (jaxses.linear.linear_diagnostics, radiation "exact", the state matrix by
    jax.jacfwd) within 1e-6 of each quantity's amplitude: free (HYDROSES) heave, pitch, cushion and bag
    pressure; captive (DUTSES, the motions held) the pressures, heave force and pitch moment. Measured:
    DUTSES 1.2e-8 to 3.4e-8 (2-6 rad/s), HYDROSES 3e-11 to 2.9e-9 (0.3-1 rad/s)."""
    import jax

    from calibration.models import linear_model, linear_prepare
    from jaxses.dynamics import I_ETA3, I_ETA5, I_PC, I_PS
    from jaxses.linear import equilibrium_forcing, linear_diagnostics

    vessel = _vessel(name)
    point = jax.jit(linear_prepare)(vessel)
    eq = point.eq

    @jax.jit
    def both(w):
        fo = equilibrium_forcing(vessel, eq, w, 1.0)
        y, d = linear_diagnostics(vessel, fo, eq, radiation="exact")
        exact = jnp.stack([y[I_ETA3], y[I_ETA5], y[I_PC], y[I_PS], d.force_z, d.moment_y])
        r = linear_model(vessel, w, 1.0, None, point)
        diff = jnp.stack([r.heave, r.pitch, r.cushion_pressure, r.bag_pressure, r.heave_force, r.pitch_moment])
        return exact, diff

    captive = vessel.experiment == "captive"
    for w in omegas:
        exact, diff = (np.asarray(a) for a in both(w))
        keep = slice(2, 6) if captive else slice(0, 4)   # captive: the motions are held; free: no forces
        rel = np.abs(diff[keep] - exact[keep]) / np.abs(exact[keep])
        print(name, w, "relative differences", rel)
        assert np.all(rel < 1e-6), (name, w, rel)


def test_failed_conditions_are_dropped_by_name():
    """A condition whose model output is not finite (a stopped nonlinear run) loses all its rows, is named in
    the sidecar list with its reason, and leaves the noise scale of the other rows finite; a matrix where
    nothing is finite is refused (calibration.make_datasets.drop_failed_conditions)."""
    import dataclasses

    from calibration.make_datasets import drop_failed_conditions, template_rows
    from calibration.tankdata import TankData

    spec = dataclasses.replace(DATASETS["dutses_captive"], omega=(2.0, 3.0), levels=(0.01, 0.02), model="nonlinear")
    template = TankData.from_rows(template_rows(spec, 3.72))
    p = np.ones(len(template), complex)
    stopped = (template.omega == 2.0) & (template.amplitude == 0.02)
    p[np.nonzero(stopped)[0][1]] = np.nan  # one quantity of the run is enough to drop the condition
    kept, pk, dropped = drop_failed_conditions(spec, template, p)
    assert len(kept) == len(template) - stopped.sum() and np.all(np.isfinite(pk))
    assert [(d["omega"], d["amplitude"]) for d in dropped] == [(2.0, 0.02)]
    assert "no finite result" in dropped[0]["reason"]
    # with the simulation's own words (calibration.make_datasets.stop_reasons gives them for a nonlinear set)
    said = lambda conds: [f"stopped at omega = {w:g}, A = {a:g}" for w, a in conds]  # noqa: E731
    assert drop_failed_conditions(spec, template, p, said)[2][0]["reason"] == "stopped at omega = 2, A = 0.02"
    with pytest.raises(RuntimeError, match="no finite result at any condition"):
        drop_failed_conditions(spec, template, np.full(len(template), np.nan + 0j))


def test_response_fields_have_one_home():
    """The first-harmonic names live in jaxses.sweep.FIRST_HARMONICS: each is a field of jaxses.Response,
    calibration's LinearResponse has exactly them (then omega_e, k), and the harmonic tank-data quantities
    read exactly them, so the linear and the nonlinear model answer the same rows; the mean quantities read
    other Response fields. No simulation."""
    import dataclasses

    from calibration.models import LinearResponse
    from calibration.tankdata import QUANTITIES
    from jaxses import Response
    from jaxses.sweep import FIRST_HARMONICS

    response = [f.name for f in dataclasses.fields(Response)]
    assert set(FIRST_HARMONICS) <= set(response)
    assert [f.name for f in dataclasses.fields(LinearResponse)] == [*FIRST_HARMONICS, "omega_e", "k"]
    assert {q.attribute for q in QUANTITIES.values() if q.kind == "harmonic"} == set(FIRST_HARMONICS)
    means = {q.attribute for q in QUANTITIES.values() if q.kind == "mean"}
    assert means <= set(response) and not means & set(FIRST_HARMONICS)


@pytest.mark.slow
def test_nonlinear_fit_graph_gives_lapack_no_batch_it_splits():
    """The residual + Jacobian graph of the nonlinear DUTSES set (14 conditions, 4 parameters; lowered, not
    compiled: about a minute) has no batched LAPACK call that jaxlib would split over XLA's thread pool
    (tests/lapack_batches.py). With the conditions vmapped it had two, the warm starts' 14 complex 58 x 58
    factorisations and the linearisation's 14 x 120 bag matrices, and `jaxses calibrate` of this set hung
    in its first evaluation with both pool threads waiting in them (jaxses.sweep, module docstring)."""
    from lapack_batches import lapack_calls, split_calls

    data = calibration.load_csv(os.path.join(DATA, "dutses_captive_nonlinear.csv"))
    md = data.metadata
    model, prepare = get_model(md["model"])
    pr = make_problem(data, _vessel("DUTSES"), md["fit_parameters"], settings=_settings(data), model=model,
                      prepare=prepare, initial=md["start_parameters"])
    text = evaluate.lower(pr.z0, pr).as_text()
    calls = lapack_calls(text)
    print(len(calls), "LAPACK calls; largest batch x cost", max(b * c for _, b, c in calls))
    assert calls and split_calls(text) == []


@pytest.mark.slow
def test_nonlinear_jacobian_equals_central_differences():
    """The forward-mode residual Jacobian of the nonlinear model (`evaluate`, step control at
    calibration.problem.FORWARD_MODE_RTOL) against central differences (h = 1e-3 in z) for the shipped nonlinear
    set's omega = 2 rad/s, A = 0.01 m condition at the point where its first complete CLI fit (at rtol 1e-5)
    stopped, the finger 3.26 se long (calibration/data/README.md):
    every column within 1e-3 relative (measured 2.2e-5 - 2.3e-4). At the simulator's default rtol 1e-5 the same
    columns were wrong by 0.7-10 (a bag-pressure row 105.7 against 1.2): diffrax controls the steps on the
    solution, not on its tangents. About 5 minutes on 2 cores."""
    data = calibration.load_csv(os.path.join(DATA, "dutses_captive_nonlinear.csv"))
    data = data.select((data.omega == 2.0) & (data.amplitude == 0.01))
    md = data.metadata
    model, prepare = get_model("nonlinear")
    pr = make_problem(data, _vessel("DUTSES"), md["fit_parameters"], settings=_settings(data), model=model,
                      prepare=prepare)
    z = jnp.asarray(pr.unconstrained([0.8187396, 0.4659292, -0.000210559, 0.1026221]))
    jac, r, _ = (np.asarray(a) for a in evaluate(z, pr))
    assert np.all(np.isfinite(r))
    h = 1e-3
    for j, name in enumerate(pr.names):
        e = np.zeros(len(z))
        e[j] = h
        fd = (np.asarray(evaluate(z + e, pr)[1]) - np.asarray(evaluate(z - e, pr)[1])) / (2 * h)
        err = np.linalg.norm(fd - jac[:, j]) / np.linalg.norm(fd)
        print(name, "relative difference", err)
        assert err < 1e-3, (name, err)
