"""`jaxses calibrate` (calibration.cli.main) end to end, on the analytic stand-in model of
test_calibration_fit (plugged in with --vessel/--model MODULE:FUNCTION), so it runs in seconds."""

import csv
import json
import os

import numpy as np

from calibration.cli import main
from calibration.tankdata import save_csv

from test_calibration_fit import START, TRUE, synthetic, toy_vessel

TOY = ["--vessel", "test_calibration_fit:toy_vessel", "--model", "test_calibration_fit:toy_response"]


def test_cli_fit_writes_results(tmp_path, capsys):
    data = tmp_path / "toy.csv"
    save_csv(synthetic(toy_vessel(), noise=1.0, seed=2), data)
    out = tmp_path / "out"
    rc = main([str(data), *TOY, "--params", *TRUE, "--initial", *[f"{k}={v}" for k, v in START.items()],
               "--optimizer", "lm", "--out", str(out), "--quiet"])
    assert rc == 0
    for f in ("report.txt", "report.json", "parameters.csv", "toy_fitted.toml", "fit_free_heave.png",
              "fit_captive_heave_force.png", "fit_free_added_resistance.png", "checkpoint.npz"):
        assert (out / f).exists(), f
    assert not [f for f in os.listdir(out) if f.endswith(".tmp")]
    rep = json.loads((out / "report.json").read_text())
    assert rep["converged"]
    for row in rep["parameters"]:
        assert row["true"] == TRUE[row["name"]]
        assert abs(row["deviation"]) <= 2.0
    with open(out / "parameters.csv") as f:
        rows = list(csv.DictReader(f))
    assert [r["name"] for r in rows] == list(TRUE)
    text = (out / "report.txt").read_text()
    assert "std error" in text and "body.mass" in text
    assert "fitted" in (out / "toy_fitted.toml").read_text()
    printed = capsys.readouterr().out
    assert "body.damping" in printed


def test_cli_resume_gives_same_result(tmp_path):
    data = tmp_path / "toy.csv"
    save_csv(synthetic(toy_vessel(), noise=1.0, seed=2), data)
    args = [str(data), *TOY, "--params", *TRUE, "--initial", *[f"{k}={v}" for k, v in START.items()],
            "--optimizer", "lbfgs", "--quiet", "--no-plots", "--checkpoint-every", "2"]
    assert main(args + ["--out", str(tmp_path / "a"), "--max-iter", "6"]) in (0, 3)
    # continue the same run for more iterations is a different problem definition -> refused
    assert main(args + ["--out", str(tmp_path / "a"), "--max-iter", "9", "--resume"]) == 1
    ref = main(args + ["--out", str(tmp_path / "b"), "--max-iter", "6"])
    a = json.loads((tmp_path / "a" / "report.json").read_text())
    b = json.loads((tmp_path / "b" / "report.json").read_text())
    assert ref in (0, 3)
    assert [r["value"] for r in a["parameters"]] == [r["value"] for r in b["parameters"]]


def test_cli_bad_data_names_line_and_column(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("vessel,experiment,speed,omega,amplitude,quantity,value,uncertainty\n"
                   "TOY,free,2.0,4.0,0.01,heave,0.01,0.001\n"
                   "TOY,free,2.0,5.0,0.01,heave,0.01,-0.001\n")
    rc = main([str(bad), *TOY, "--params", "body.mass", "--out", str(tmp_path / "o"), "--quiet"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "line 3" in err and "'uncertainty'" in err
    assert not (tmp_path / "o" / "report.txt").exists()
    rc = main([str(bad), *TOY, "--params", "body.nothing", "--out", str(tmp_path / "o"), "--quiet"])
    assert rc == 1


def toy_response_that_stops(v, omega, amplitude, settings=None):
    """The analytic stand-in, with no result (NaN) above 8.5 rad/s while body.mass < 95 kg: a model run that
    leaves its range at the start values (mass 90) but not at the truth (100)."""
    import jax.numpy as jnp

    from test_calibration_fit import toy_response

    r = toy_response(v, omega, amplitude, settings)
    stop = (omega > 8.5) & (v.body.mass < 95.0)
    return type(r)(*(jnp.where(stop, jnp.nan, x) for x in (r.heave, r.cushion_pressure, r.heave_force,
                                                           r.added_resistance, r.k, r.omega_e)))


def test_cli_names_the_conditions_of_a_nonfinite_loss(tmp_path, capsys):
    """With --no-leave-out-stopped, a fit whose start gives no finite prediction for some test conditions fails
    with an error that names each of them (experiment, omega, amplitude, rows) and the parameter values there,
    never a silent NaN."""
    data = tmp_path / "toy.csv"
    save_csv(synthetic(toy_vessel()), data)
    rc = main([str(data), "--vessel", "test_calibration_fit:toy_vessel", "--model",
               "test_calibration_cli:toy_response_that_stops", "--params", *TRUE, "--initial",
               *[f"{k}={v}" for k, v in START.items()], "--out", str(tmp_path / "o"), "--quiet",
               "--no-leave-out-stopped"])
    assert rc == 1
    err = capsys.readouterr().err
    assert "non-finite loss" in err and "body.mass = 90" in err
    named = [ln for ln in err.splitlines() if "omega = " in ln]
    # omega = 9 rad/s is the only frequency of the set above 8.5; both amplitudes, both experiments
    assert len(named) == 4 and all("omega = 9 rad/s" in ln for ln in named), named
    assert any("free, omega = 9 rad/s, amplitude = 0.01 (3 rows)" in ln for ln in named), named
    assert any("captive, omega = 9 rad/s, amplitude = 0.02 (1 rows)" in ln for ln in named), named
    assert not (tmp_path / "o" / "report.json").exists()


def test_cli_leaves_out_stopped_conditions_and_names_them(tmp_path, capsys):
    """By default the conditions that stop at the start are left out and taken back where they run (the
    report says when; none is left out at the end, no warning); where they stop at the fitted point too, the
    fit is of the other rows, and the report, its JSON and a warning name each condition left out."""
    data = tmp_path / "toy.csv"
    save_csv(synthetic(toy_vessel(), noise=1.0, seed=2), data)
    args = [str(data), "--vessel", "test_calibration_fit:toy_vessel", "--params", *TRUE, "--initial",
            *[f"{k}={v}" for k, v in START.items()], "--quiet", "--no-plots"]
    rc = main(args + ["--model", "test_calibration_cli:toy_response_that_stops", "--out", str(tmp_path / "a")])
    assert rc == 0
    rep = json.loads((tmp_path / "a" / "report.json").read_text())
    assert rep["converged"] and rep["left_out_conditions"] == [] and rep["warnings"] == []
    assert len(rep["notes"]) == 2 and "taken back" in rep["notes"][1]
    assert "4 conditions (8 rows: captive omega = 9 rad/s" in (tmp_path / "a" / "report.txt").read_text()
    assert rep["dof"] == rep["residual_components"] - 3 == 96 - 3  # 64 rows, 32 of them with a phase
    capsys.readouterr()

    rc = main(args + ["--model", "test_calibration_fit:toy_stopping_below_105", "--out", str(tmp_path / "b")])
    assert rc == 0
    err = capsys.readouterr().err
    assert "4 test conditions (8 rows) left out of the fit" in err
    rep = json.loads((tmp_path / "b" / "report.json").read_text())
    assert [(c["experiment"], c["omega"], c["amplitude"], c["rows"]) for c in rep["left_out_conditions"]] == \
        [("captive", 9.0, 0.01, 1), ("captive", 9.0, 0.02, 1), ("free", 9.0, 0.01, 3), ("free", 9.0, 0.02, 3)]
    assert any("left out of the fit" in w for w in rep["warnings"])
    text = (tmp_path / "b" / "report.txt").read_text()
    assert "WARNINGS" in text and "free, omega = 9 rad/s, amplitude = 0.01 (3 rows)" in text
    assert rep["residual_components"] == 96 - 12 and rep["dof"] == 96 - 12 - 3  # not the 9 rad/s rows


def test_cli_profile_writes_the_interval(tmp_path):
    """--profile NAME: the profile-likelihood interval of that parameter in report.txt and report.json; it
    brackets the fitted value and is close to +-1.96 Gauss-Newton standard errors (the toy is nearly linear
    there); an unknown name is refused before the fit."""
    data = tmp_path / "toy.csv"
    save_csv(synthetic(toy_vessel(), noise=1.0, seed=2), data)
    out = tmp_path / "out"
    args = [str(data), *TOY, "--params", *TRUE, "--initial", *[f"{k}={v}" for k, v in START.items()],
            "--quiet", "--no-plots", "--no-checkpoint"]
    assert main(args + ["--out", str(out), "--profile", "leak", "--profile-points", "7"]) == 0
    rep = json.loads((out / "report.json").read_text())
    (pf,) = rep["profiles"]
    row = next(r for r in rep["parameters"] if r["name"] == "leak")
    assert pf["name"] == "leak" and pf["level"] == 0.95 and all(pf["converged"])
    assert pf["lower"] < row["value"] < pf["upper"]
    for bound, sign in ((pf["lower"], -1), (pf["upper"], 1)):
        assert abs((bound - row["value"]) / row["std_error"] - sign * 1.96) < 0.3, (bound, row)
    text = (out / "report.txt").read_text()
    assert "profile-likelihood intervals" in text and "leak: 95% profile-likelihood interval [" in text
    assert main(args + ["--out", str(tmp_path / "x"), "--profile", "body.nothing"]) == 1
    assert not (tmp_path / "x" / "report.txt").exists()


def test_phase_unwrapping_for_plots():
    from calibration.report import nearest_branch, unwrap_phase

    true = np.linspace(-0.5, -9.0, 12)  # a phase lag growing past -2 pi along omega
    wrapped = np.angle(np.exp(1j * true))
    ph = unwrap_phase(wrapped)
    np.testing.assert_allclose(np.diff(ph), np.diff(true), atol=1e-12)
    assert abs(np.mean(ph)) <= np.pi
    np.testing.assert_allclose(ph - true, 2 * np.pi * np.round((ph - true)[0] / (2 * np.pi)), atol=1e-12)
    # data on another branch is moved onto the model curve's branch
    data = wrapped + 0.01
    np.testing.assert_allclose(nearest_branch(data, ph), ph + 0.01, atol=1e-12)


def test_defaults_come_from_fit_options():
    """Every `jaxses calibrate` option named like a FitOptions field defaults to FitOptions()'s value, except
    the overrides held in calibration.cli.CLI_FIT_OPTIONS, which must differ from FitOptions() (else stale)
    and whose help must name the library's value; --profile-level is profile_likelihood's level and
    --profile-points the named CLI_PROFILE_POINTS, fewer than profile_likelihood's n. Parses argv only."""
    import dataclasses
    import inspect

    from calibration.cli import CLI_FIT_OPTIONS, CLI_PROFILE_POINTS, build_parser
    from calibration.fit import FitOptions
    from calibration.uncertainty import profile_likelihood

    parser = build_parser()
    args = vars(parser.parse_args(["data.csv", "--vessel", "DUTSES", "--params", "leakage.bow_coefficient"]))
    library, fields = FitOptions(), [f.name for f in dataclasses.fields(FitOptions)]
    mirrored = [f for f in fields if f in args]
    assert {"optimizer", "max_iter", "gtol", "ftol", "xtol", "se_tol", "learning_rate", "starts", "spread", "seed",
            "screen_per_start", "checkpoint_every"} <= set(mirrored)
    for f in mirrored:
        assert args[f] == getattr(CLI_FIT_OPTIONS, f), (f, args[f], getattr(CLI_FIT_OPTIONS, f))
    overrides = [f for f in fields if getattr(CLI_FIT_OPTIONS, f) != getattr(library, f)]
    assert overrides == ["checkpoint_every"]  # a new override needs its reason in the help, checked here
    help_ = {a.dest: a.help for a in parser._actions}
    for f in overrides:
        assert f"FitOptions.{f} is {getattr(library, f)}" in help_[f]
    keywords = inspect.signature(profile_likelihood).parameters
    assert args["profile_level"] == keywords["level"].default
    assert args["profile_points"] == CLI_PROFILE_POINTS < keywords["n"].default
    assert f"profile_likelihood's {keywords['n'].default}" in help_["profile_points"]
