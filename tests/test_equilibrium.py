"""Calm-water equilibrium (issue 2 item 4): balances to 1e-9, the paper's figures come out of the solve,
implicit gradients equal finite differences."""

import jax
import jax.numpy as jnp
import pytest

from jaxses.equilibrium import equilibrium, residuals
from jaxses.vessel import get_parameter, set_parameters
from jaxses.vessel_io import load_vessel

solve = jax.jit(equilibrium)


@pytest.fixture(scope="module")
def dutses():
    return load_vessel("DUTSES")


@pytest.fixture(scope="module")
def hydroses():
    return load_vessel("HYDROSES")


def test_dutses_captive_equilibrium_gives_paper_pressures(dutses):
    eq = solve(dutses)
    assert bool(eq.converged)
    r, _ = residuals(dutses, eq.eta, eq.p)
    assert float(jnp.max(jnp.abs(r[2:]))) < 1e-9
    assert float(eq.p_c) == pytest.approx(300.0, abs=0.05)   # paper Table 1
    assert float(eq.p_s) == pytest.approx(306.0, abs=0.05)
    # the fans feed exactly the leakage
    assert float(eq.q_fan_cushion + eq.q_bag_to_cushion) == pytest.approx(
        float(eq.q_leak_bow + eq.q_leak_stern), rel=1e-9)
    assert float(eq.q_fan_bag) == pytest.approx(float(eq.q_bag_to_cushion), rel=1e-9)


def test_hydroses_free_equilibrium_balances_weight_and_trim(hydroses):
    eq = solve(hydroses)
    assert bool(eq.converged)
    r, _ = residuals(hydroses, eq.eta, eq.p)
    assert float(jnp.max(jnp.abs(r))) < 1e-9   # F_z/W, M_y/(W L), flows/Q0
    assert float(eq.p_c) == pytest.approx(11110.0, rel=1e-3)  # paper Table 2
    assert float(eq.lift_to_weight) == pytest.approx(0.85, abs=0.005)  # paper 4.1
    assert abs(float(eq.heave)) < 0.5 and abs(float(eq.pitch)) < 0.01
    assert float(eq.gap_bow) > 0 and float(eq.gap_stern) > 0


_GRADIENT_PARAMETERS = ("leakage.bow_coefficient", "fan_cushion.slope", "stern_seal.length_aft",
                        "leakage.bag_orifice_area")


def test_equilibrium_gradient_matches_finite_difference(dutses):
    """jax.grad of the DUTSES calm-water p_c (implicit differentiation of the equilibrium solve) with respect
    to four calibratable parameters at once, one reverse pass, against central differences of the same solve
    for each parameter (rel 1e-5)."""
    x0 = {n: jnp.asarray(float(get_parameter(dutses, n))) for n in _GRADIENT_PARAMETERS}

    def p_c(x):
        return solve(set_parameters(dutses, x)).p_c

    g = jax.grad(p_c)(x0)
    for name in _GRADIENT_PARAMETERS:
        # Central differences with a small step: the gap smoothing (eps = 0.5 mm) curves p_c on the scale of
        # the 0.7 mm bag clearance, so a larger step has a truncation error above 1e-5 (seen at h = 1e-4 x0).
        h = 1e-6 * abs(float(x0[name]))
        fd = (float(p_c({**x0, name: x0[name] + h})) - float(p_c({**x0, name: x0[name] - h}))) / (2 * h)
        assert float(g[name]) == pytest.approx(fd, rel=1e-5), (name, float(g[name]), fd)


def test_leakage_smoothing_converges(dutses):
    """The calm equilibrium does not depend on the gap smoothing once its band |h| < eps (docs/design.md 3.3.1)
    misses both calm clearances (bag 0.7 mm, bow 3.5 mm): p_c equal to 1e-12 relative for eps = 0.5 mm ... 4 um
    (the smoothed gap is exact there). A band that reaches the bag's clearance (eps = 2 mm) changes it."""
    vals = [float(solve(set_parameters(dutses, {"leakage.gap_smoothing": eps})).p_c)
            for eps in [5e-4, 1e-4, 2e-5, 4e-6]]
    assert max(vals) - min(vals) <= 1e-12 * vals[0], vals
    wide = float(solve(set_parameters(dutses, {"leakage.gap_smoothing": 2e-3})).p_c)
    assert abs(wide / vals[0] - 1.0) > 1e-6, (wide, vals[0])
