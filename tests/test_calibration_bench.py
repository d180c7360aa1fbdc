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


def test_profile_prepare_splits_the_evaluation(noisy, capsys):
    """The benchmark's split of one evaluation into the per-group `prepare` and the rest runs on a model
    with a prepare step and prints both parts."""
    import time

    import jax

    def model(v, omega, amplitude, settings, aux):
        return toy_response(v, omega, amplitude)

    pr = make_problem(noisy, toy_vessel(), list(TRUE), model=model, prepare=lambda v: v.body.mass * v.leak)

    def timed(fn, *args):
        jax.block_until_ready(fn(*args))
        t = time.perf_counter()
        jax.block_until_ready(fn(*args))
        return 0.0, time.perf_counter() - t

    bench_calibration.profile_prepare(pr, pr.z0, 1.0, 2.0, timed)
    out = capsys.readouterr().out
    assert "of which prepare" in out and "with the 3 tangents" in out and "the rest" in out
