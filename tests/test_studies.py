"""The study scripts of docs/studies: each parses its arguments (--help), and the estimator of
nonlinear_loss_noise (scatter about a quadratic; the loss noise predicted from the components' noise) on
synthetic data with a known noise."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

STUDIES = Path(__file__).resolve().parents[1] / "docs" / "studies"


def _module(name):
    spec = importlib.util.spec_from_file_location(name, STUDIES / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_scatter_recovers_a_known_noise_about_a_quadratic():
    noise = _module("nonlinear_loss_noise")
    rng = np.random.default_rng(0)
    hs = 1e-5 * np.arange(-10, 11)
    s = np.array([1e-7, 3e-6, 2e-4])
    smooth = 5.0 + 3e3 * hs[:, None] + 4e7 * hs[:, None] ** 2
    ests = np.array([noise.scatter(hs, smooth + s * rng.standard_normal((len(hs), 3)))[0] for _ in range(400)])
    # the unbiased variance estimate about the fitted quadratic: mean of s^2 within 4 % (400 x 18 dof)
    np.testing.assert_allclose(np.mean(ests**2, axis=0), s**2, rtol=0.04)
    # the smooth part's change over the sweep is the quadratic's: 3e3 * 2e-4 (the h^2 term is symmetric)
    _, change = noise.scatter(hs, smooth)
    np.testing.assert_allclose(change, 0.6, rtol=1e-9)


def test_loss_noise_is_twice_the_weighted_component_noise():
    """L = sum (r_i + e_i)^2 with independent e_i ~ N(0, s_i): sd(L) = 2 sqrt(sum r_i^2 s_i^2) to first order
    in s_i (the formula the study's 'predicted' column uses)."""
    rng = np.random.default_rng(1)
    r = rng.standard_normal(54)
    s = 1e-3 * rng.uniform(0.2, 2.0, 54)
    L = np.sum((r + s * rng.standard_normal((20000, 54))) ** 2, axis=1)
    assert np.std(L) == pytest.approx(2 * np.sqrt(np.sum(r**2 * s**2)), rel=0.03)


@pytest.mark.parametrize("script, option", [("nonlinear_loss_noise.py", "--rtol")])
def test_study_parses_its_arguments(script, option):
    root = STUDIES.parents[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, str(STUDIES / script), "--help"], capture_output=True, text=True,
                          cwd=root, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.startswith("usage:") and option in proc.stdout
