"""`calibration.linear_bias` on the analytic stand-in model of test_calibration_fit: data made by a "nonlinear"
variant whose damping grows with the wave amplitude, B_eff = B (1 + beta A / A_ref), fitted per amplitude with
the linear stand-in (linear in A). The linear model with B_eff reproduces such data exactly, so the fitted
damping of each level is B_eff in closed form and the bias (B_eff - B) / se; with beta = 0 it is zero."""

import dataclasses

import equinox as eqx
import numpy as np
import pytest

from calibration.linear_bias import linear_bias, report
from calibration.problem import ForwardModel, make_problem, predict
from calibration.tankdata import TankData

from test_calibration_fit import toy_response, toy_vessel

TRUE = {"body.damping": 40.0, "body.mass": 100.0}
START = {"body.damping": 50.0, "body.mass": 90.0}
A_REF = 0.01
LEVELS = (0.01, 0.02, 0.04)


def amplitude_dependent(beta):
    """The stand-in with B_eff = B (1 + beta A / A_REF): a first harmonic that is not linear in A."""
    def response(v, omega, amplitude, settings=None):
        v = eqx.tree_at(lambda t: t.body.damping, v, v.body.damping * (1 + beta * amplitude / A_REF))
        return toy_response(v, omega, amplitude, settings)
    return response


def nonlinear_set(beta):
    """Exact output of the amplitude-dependent stand-in: heave (with phase) and the mean added resistance at
    8 frequencies x 3 amplitudes; sigma = 2 % of |heave| (10 % of the resistance)."""
    rows = [dict(vessel="TOY", experiment="free", speed=2.0, omega=w, amplitude=a, quantity=q, value=1.0,
                 phase=0.0 if q == "heave" else None, uncertainty=1.0)
            for a in LEVELS for w in np.linspace(3.0, 9.0, 8) for q in ("heave", "added_resistance")]
    d = TankData.from_rows(rows, metadata={"true_parameters": TRUE, "start_parameters": START})
    pr = make_problem(d, toy_vessel(), list(TRUE), model=amplitude_dependent(beta))
    p = predict(pr, pr.z0)
    mean = d.quantity == "added_resistance"
    sigma = np.where(mean, 0.1, 0.02) * np.abs(p)
    return dataclasses.replace(d, value=np.where(mean, p.real, np.abs(p)),
                               phase=np.where(mean, np.nan, np.angle(p)), uncertainty=sigma)


LINEAR = ForwardModel(toy_response, linear_in_amplitude=True)


def test_bias_of_an_amplitude_dependent_damping_is_its_closed_form():
    beta = 0.2
    data = nonlinear_set(beta)
    levels = linear_bias(data, toy_vessel(), list(TRUE), model=LINEAR)
    assert [b.level for b in levels] == list(LEVELS) and all(b.by == "amplitude" for b in levels)
    for b in levels:
        assert b.converged and b.rows == 8 and b.conditions == 8  # the mean rows are not fitted
        b_eff = TRUE["body.damping"] * (1 + beta * b.level / A_REF)
        assert b.values["body.damping"] == pytest.approx(b_eff, rel=1e-7)
        assert b.values["body.mass"] == pytest.approx(TRUE["body.mass"], rel=1e-7)
        assert b.bias["body.damping"] == pytest.approx((b_eff - TRUE["body.damping"]) / b.std_error["body.damping"],
                                                       rel=1e-6)
        assert abs(b.bias["body.mass"]) < 1e-4 and b.chi2 < 1e-10
    # the bias grows with the amplitude, as the damping does (in se of each level's fit)
    assert levels[0].bias["body.damping"] > 2 and levels[2].bias["body.damping"] > levels[0].bias["body.damping"]
    text = report(levels, TRUE)
    assert "amplitude 0.04 m: 8 conditions, 16 rows" not in text and "amplitude 0.04 m: 8 conditions, 8 rows" in text


def test_data_of_a_linear_model_have_no_bias():
    levels = linear_bias(nonlinear_set(0.0), toy_vessel(), list(TRUE), model=LINEAR)
    for b in levels:
        for n in TRUE:
            assert abs(b.bias[n]) < 1e-4
            assert b.values[n] == pytest.approx(TRUE[n], rel=1e-8)


def test_refuses_a_parameter_without_truth():
    with pytest.raises(ValueError, match="no true value"):
        linear_bias(nonlinear_set(0.0), toy_vessel(), ["body.damping", "leak"], model=LINEAR)


def test_a_parameter_the_data_do_not_depend_on_has_no_bias_in_se():
    truth = dict(TRUE, unused=3.0)
    levels = linear_bias(nonlinear_set(0.2), toy_vessel(), list(truth), truth=truth,
                         start=dict(START, unused=3.3), model=LINEAR, starts=1)
    for b in levels:
        assert np.isnan(b.bias["unused"]) and np.isfinite(b.bias["body.damping"])
    assert "unused" in report(levels, truth) and "not identified" in report(levels, truth)
