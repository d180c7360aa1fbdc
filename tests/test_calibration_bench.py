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
