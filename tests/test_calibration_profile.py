"""Profile-likelihood intervals (calibration.uncertainty.profile_likelihood) on the analytic stand-in model of
test_calibration_fit: they agree with the Gauss-Newton interval where the problem is nearly linear, and are
unbounded for a parameter the data do not determine (leak and gain enter only as their product)."""

import warnings

import numpy as np
import pytest
from scipy.stats import chi2 as chi2_dist

from calibration.fit import FitOptions, fit
from calibration.problem import make_problem
from calibration.uncertainty import NonIdentifiableWarning, gauss_newton, profile_likelihood

from test_calibration_fit import START, TRUE, synthetic, toy_response, toy_vessel


@pytest.fixture(scope="module")
def noisy():
    return synthetic(toy_vessel(), noise=1.0, seed=2)


def test_profile_interval_matches_gauss_newton_where_well_determined(noisy):
    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response, initial=START)
    res = fit(pr, FitOptions(optimizer="lm", max_iter=60, gtol=1e-9))
    unc = gauss_newton(pr, res.z)
    for j, name in enumerate(pr.names):
        prof = profile_likelihood(pr, res.z, name, n=11, span=3.0)
        x, se = unc.values[j], unc.std_error[j]
        assert prof.bounded and prof.converged.all()
        assert prof.chi2[5] == pytest.approx(unc.chi2, rel=1e-8)  # the middle point is the optimum
        assert np.all(prof.chi2 >= prof.chi2_best - 1e-8)
        assert prof.threshold - prof.chi2_best == pytest.approx(chi2_dist.ppf(0.95, 1))
        lo, hi = prof.interval
        # 1.96 se either side; the model is nonlinear in its parameters, so allow 15 % of the half-width
        assert lo == pytest.approx(x - 1.96 * se, abs=0.15 * 1.96 * se), name
        assert hi == pytest.approx(x + 1.96 * se, abs=0.15 * 1.96 * se), name
        assert "95% profile-likelihood interval" in prof.describe()


def test_profile_of_a_non_identifiable_parameter_is_unbounded(noisy):
    pr = make_problem(noisy, toy_vessel(), list(TRUE) + ["gain"], model=toy_response, initial=START)
    res = fit(pr, FitOptions(optimizer="lm", max_iter=60))
    with pytest.warns(NonIdentifiableWarning, match="near-singular"):
        gauss_newton(pr, res.z)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NonIdentifiableWarning)
        prof = profile_likelihood(pr, res.z, "gain", n=7)
    # leak follows gain (only leak * gain enters): the profile is flat over gain = e^-2 ... e^2 times the optimum
    assert prof.values.max() / prof.values.min() == pytest.approx(np.exp(4.0), rel=1e-9)
    assert np.ptp(prof.chi2) < 1e-3 * prof.chi2_best
    assert prof.interval == (None, None) and not prof.bounded
    assert "not limited by the data" in prof.describe()
    # a well-determined parameter of the same problem still has a bounded profile
    assert profile_likelihood(pr, res.z, "body.mass", n=7).bounded


def test_profile_refuses_unknown_parameter_and_even_grid(noisy):
    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response)
    with pytest.raises(ValueError, match="not a fitted parameter"):
        profile_likelihood(pr, pr.z0, "gain")
    with pytest.raises(ValueError, match="odd"):
        profile_likelihood(pr, pr.z0, "leak", n=10)
