"""`calibration.coverage` on a synthetic set of the analytic stand-in model of test_calibration_fit (plugged in
as the "linear" model and the vessel loader, so it runs in seconds): its noise draws are the ones
`make_datasets.synthesize` makes, its deviations are N(0, 1) for a well-posed set, and --starts fits each
draw by the best of several starts."""

import numpy as np
import pytest

from calibration import coverage, make_datasets, models
from calibration.fit import FitOptions, fit
from calibration.make_datasets import DATASETS, DatasetSpec, synthesize
from calibration.problem import make_problem
from calibration.uncertainty import gauss_newton

from test_calibration_fit import toy_response, toy_vessel

SPEC = DatasetSpec(
    name="toy_coverage", vessel="TOY", experiment="free", omega=tuple(np.linspace(3.0, 9.0, 8).tolist()),
    levels=(0.01, 0.02), by="amplitude", quantities=("heave", "cushion_pressure_rao"),
    factors={"body.damping": 1.2, "leak": 0.8}, units={}, phases=("heave",), settings={}, seed=5,
    model="linear")


@pytest.fixture()
def toy_set(monkeypatch):
    monkeypatch.setitem(models.MODELS, "linear", lambda: (toy_response, None))
    monkeypatch.setattr(make_datasets, "load_vessel", lambda name: toy_vessel())
    monkeypatch.setitem(DATASETS, SPEC.name, SPEC)
    return SPEC


def _deviations(data, vessel, starts=1):
    md = data.metadata
    pr = make_problem(data, vessel, SPEC.params, model=toy_response, initial=md["start_parameters"])
    res = fit(pr, FitOptions(optimizer="lm", max_iter=40, starts=starts))
    unc = gauss_newton(pr, res.z, warn=False)
    return np.array([(res.values[n] - md["true_parameters"][n]) / unc.std_error[j]
                     for j, n in enumerate(SPEC.params)]), unc.chi2


def test_coverage_draws_are_the_shipped_noise_and_cover_the_truth(toy_set):
    out = coverage.coverage(SPEC.name, draws=80, first_seed=100, verbose=False)
    # the documented seed in the coverage run is the set make_datasets writes: same noise, same fit
    data, vessel = synthesize(SPEC)
    dev, chi2 = _deviations(data, vessel)
    np.testing.assert_allclose(out["documented"]["deviation"], dev, rtol=1e-8, atol=1e-10)
    assert out["documented"]["chi2"] == pytest.approx(chi2, rel=1e-10)
    # a well-posed set with correct weights: deviations ~ N(0, 1) (80 draws: the mean's sd is 0.11)
    d = out["deviation"]
    assert d.shape == (80, 2) and out["converged"].all()
    assert np.all(np.abs(d.mean(axis=0)) < 0.4)
    assert np.all((d.std(axis=0, ddof=1) > 0.75) & (d.std(axis=0, ddof=1) < 1.25))
    assert abs(out["reduced_chi2"].mean() - 1.0) < 0.1
    assert "best of 1 start(s)" in coverage.summary(out)


def test_coverage_with_several_starts_fits_like_the_command_line(toy_set):
    out = coverage.coverage(SPEC.name, draws=3, first_seed=100, starts=3, verbose=False)
    assert out["starts"] == 3 and "best of 3 start(s)" in coverage.summary(out)
    clean, _, p = synthesize(SPEC, noise=False, with_prediction=True)
    data = coverage.draw_noise(clean, 100, p)
    dev, _ = _deviations(data, toy_vessel(), starts=3)
    np.testing.assert_allclose(out["deviation"][0], dev, rtol=1e-8, atol=1e-10)


def test_coverage_of_some_levels_from_the_truth(toy_set):
    """--levels keeps the rows of the named amplitudes from each draw of the whole matrix (the rows the shipped
    set has at that seed) and --start truth fits them from the true values: the same fit done by hand."""
    out = coverage.coverage(SPEC.name, draws=2, first_seed=100, levels=[0.02], start="truth", verbose=False)
    clean, vessel, p = synthesize(SPEC, noise=False, with_prediction=True)
    data = coverage.draw_noise(clean, 100, p)
    sub = data.select(np.isclose(np.asarray(data.amplitude, float), 0.02))
    assert 0 < len(sub) < len(data)
    truth = data.metadata["true_parameters"]
    pr = make_problem(sub, vessel, SPEC.params, model=toy_response, initial={n: truth[n] for n in SPEC.params})
    res = fit(pr, FitOptions(optimizer="lm", max_iter=40))
    unc = gauss_newton(pr, res.z, warn=False)
    dev = [(res.values[n] - truth[n]) / unc.std_error[j] for j, n in enumerate(SPEC.params)]
    np.testing.assert_allclose(out["deviation"][0], dev, rtol=1e-8, atol=1e-10)
    assert out["dof"] == unc.dof
    text = coverage.summary(out)
    assert "rows at amplitude [0.02] only" in text and "from the truth values" in text
    with pytest.raises(ValueError, match="levels: toy_coverage has amplitude"):
        coverage.coverage(SPEC.name, draws=1, levels=[0.03], verbose=False)
    with pytest.raises(ValueError, match="start must be"):
        coverage.coverage(SPEC.name, draws=1, start="somewhere", verbose=False)


def test_coverage_record_on_disk_splits_and_merges(toy_set, tmp_path):
    """--out keeps the record of every finished draw (atomically rewritten JSON); a study split over two
    processes by --first-seed and --draws and merged is the study run at once; records of different studies
    or with a seed twice do not merge."""
    whole = coverage.coverage(SPEC.name, draws=3, first_seed=100, verbose=False)
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    coverage.coverage(SPEC.name, draws=2, first_seed=100, verbose=False, out=a)
    coverage.coverage(SPEC.name, draws=1, first_seed=102, verbose=False, out=b)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.json", "b.json"]  # no temporary file left
    merged = coverage.merge([coverage.load(a), coverage.load(b)])
    np.testing.assert_array_equal(merged["seeds"], [100, 101, 102])
    for key in ("deviation", "reduced_chi2", "values", "loss", "iterations"):
        np.testing.assert_allclose(merged[key], whole[key], rtol=1e-12, err_msg=key)
    assert merged["values"].shape == (3, 2) and np.all(merged["loss"] > 0)
    assert coverage.summary(merged) == coverage.summary(whole)
    with pytest.raises(ValueError, match="seeds \\[100, 101\\] are in more than one record"):
        coverage.merge([coverage.load(a), coverage.load(a)])
    other = coverage.coverage(SPEC.name, draws=1, first_seed=103, start="truth", verbose=False)
    with pytest.raises(ValueError, match="differ in 'start'"):
        coverage.merge([coverage.load(a), other])
    assert coverage.main(["--merge", str(a), str(b)]) == 0


def test_summary_gives_the_deviations_sample_correlations(toy_set):
    out = coverage.coverage(SPEC.name, draws=40, first_seed=100, verbose=False)
    r = np.corrcoef(out["deviation"].T)[0, 1]
    assert f"(1,2) {r:+.2f}" in coverage.summary(out)
