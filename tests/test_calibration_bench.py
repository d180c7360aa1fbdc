"""The calibration benchmark's choice of the parameters the data determine (`--params determined`), on the
analytic stand-in model of test_calibration_fit: leak and gain enter only as their product, so one of them is
dropped and the rest kept."""

import os
import sys

import pytest

from calibration.problem import make_problem

from test_calibration_fit import TRUE, synthetic, toy_response, toy_vessel

sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "benchmarks"))
import bench_calibration  # noqa: E402


@pytest.fixture(scope="module")
def noisy():
    return synthetic(toy_vessel(), noise=1.0, seed=2)


def test_determined_drops_the_degenerate_parameter(noisy, capsys):
    pr = make_problem(noisy, toy_vessel(), list(TRUE) + ["gain", "unused"], model=toy_response)
    kept = bench_calibration.determined(pr, 1e3, 0.1)
    assert set(kept) in ({"body.damping", "body.mass", "leak"}, {"body.damping", "body.mass", "gain"})
    out = capsys.readouterr().out
    assert "drop unused" in out and "determined by the data" in out
    # a well-posed problem keeps everything
    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=toy_response)
    assert bench_calibration.determined(pr, 1e3, 0.1) == list(TRUE)


def test_prepare_split_times_and_prints(noisy, capsys):
    """The benchmark's split of one evaluation into the per-group `prepare` and the rest: its functions run on
    a model with a prepare step (the tangent one gives d prepare / dz), and the split prints both parts."""
    import jax.numpy as jnp
    import numpy as np

    def model(v, omega, amplitude, settings, aux):
        return toy_response(v, omega, amplitude)

    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=model, prepare=lambda v: v.body.mass * v.leak)
    fns = bench_calibration.prepare_functions(pr)
    z = jnp.asarray(pr.z0)
    value = np.asarray(fns["prepare"](z, pr))
    jac = np.asarray(fns["prepare_tangents"](z, pr))
    x = pr.physical(z)
    np.testing.assert_allclose(value, x["body.mass"] * x["leak"], rtol=1e-12)  # one value per group (2)
    h = 1e-6
    fd = np.stack([(np.asarray(fns["prepare"](z.at[k].add(h), pr)) - np.asarray(fns["prepare"](z.at[k].add(-h), pr)))
                   / (2 * h) for k in range(3)], axis=1)
    np.testing.assert_allclose(jac, fd, rtol=1e-7, atol=1e-9 * np.abs(fd).max())
    assert np.all(jac[:, pr.names.index("body.damping")] == 0.0)
    best = {"forward": 1.0, "evaluate": 2.0, "prepare": 0.25, "prepare_tangents": 0.5}
    bench_calibration.print_split(best, dict.fromkeys(best, 1.0), 3)
    out = capsys.readouterr().out
    assert "forward 250.00 ms, with the 3 tangents 500.00 ms (2.00x" in out
    assert "forward 750.00 ms, with tangents 1500.00 ms (2.00x)" in out


def test_figures_of_a_run_for_the_results_record():
    """The calibration benchmark's record figures: best times in ms, evaluations = iterations + 1, the
    baseline's time over the fit's (best/best and the median of the rounds' ratios), JSON-serialisable."""
    import json
    import types

    import numpy as np

    best = {"forward": 0.010, "evaluate": 0.015}
    res = types.SimpleNamespace(iterations=4, loss=np.float64(32.02), converged=np.bool_(True))
    ls = types.SimpleNamespace(nfev=6, fun=np.array([3.0, 4.0]))
    walls = {"lm": [0.2, 0.1, 0.3], "scipy": [0.6, 0.5, 0.9]}
    fig = bench_calibration.figures_of(best, {"forward": 100.04, "evaluate": 300.0}, {"lm": res}, walls, ls, 30)
    assert fig["best_ms"] == {"forward": 10.0, "evaluate": 15.0} and fig["compile_s"]["forward"] == 100.0
    assert fig["forwards_per_evaluation"] == 1.5
    assert fig["fits"]["lm"] == {"iterations": 4, "evaluations": 5, "best_s": 0.1, "median_s": 0.2, "loss": 32.02,
                                 "converged": True, "ratio_best": 5.0, "ratio_median": 3.0}
    assert fig["scipy"] == {"iterations": 6, "residual_evaluations": 30, "best_s": 0.5, "median_s": 0.6,
                            "loss": 12.5}
    json.dumps(fig)
