"""jaxses.sweep: the nonlinear response drives the simulation with the linear model's forcing."""

import dataclasses
import types

import jax.numpy as jnp
import pytest

from jaxses import sweep
from jaxses.linear import equilibrium_forcing
from jaxses.vessel_io import load_vessel


class _Caught(Exception):
    pass


@pytest.mark.parametrize("experiment", ["free", "captive"])
def test_response_and_calm_reference_use_the_equilibrium_forcing(experiment, monkeypatch):
    """`response` and `calm_diagnostics` build their forcing with jaxses.linear.equilibrium_forcing, the one
    experiment-to-mode mapping of the wave-response paths (the calibration's linear model reads the same
    forcing's mode): same mode, hold, wave and bag warm start."""
    vessel = dataclasses.replace(load_vessel("DUTSES"), experiment=experiment)
    eq = types.SimpleNamespace(eta=jnp.array([0.01, 0.002]), p=None, bag_solution=jnp.array([0.3, 0.1]))
    seen = {}

    def stop(name):
        def f(*args):
            seen[name] = args[1] if name == "simulate" else args[2][2]
            raise _Caught
        return f

    monkeypatch.setattr(sweep, "simulate", stop("simulate"))
    with pytest.raises(_Caught):
        sweep.response(vessel, 3.0, 0.02, eq=eq)
    monkeypatch.setattr(sweep, "diagnostics", stop("diagnostics"))
    monkeypatch.setattr(sweep, "state_at_rest", lambda *a: None)
    with pytest.raises(_Caught):
        sweep.calm_diagnostics(vessel, eq)
    for name, (w, a) in (("simulate", (3.0, 0.02)), ("diagnostics", (1.0, 0.0))):
        want = equilibrium_forcing(vessel, eq, w, a)
        got = seen[name]
        assert got.mode == want.mode == experiment
        assert float(got.wave.omega) == w and float(got.wave.amplitude) == a
        assert float(got.wave.k) == float(want.wave.k)
        assert jnp.array_equal(got.hold, want.hold) and jnp.array_equal(got.bag_guess, eq.bag_solution)


def test_runs_on_a_cpu_give_lapack_no_batch_it_splits():
    """`sweep.map_runs` on a CPU maps the runs one after another, so no batched LAPACK call appears that
    jaxlib would split over XLA's thread pool (two such calls at once deadlock a two-core machine:
    jaxses.sweep, module docstring; tests/lapack_batches.py); vmapped ("all") the same runs give one (so
    the check can fail)."""
    import jax
    import numpy as np
    from lapack_batches import split_calls

    a = jnp.asarray(np.random.default_rng(0).standard_normal((40, 40))) + 40.0 * jnp.eye(40)

    def one(w):  # a complex 40 x 40 solve per run, as the warm start's K y = F
        return jnp.linalg.solve(w * a + 1j * jnp.eye(40), jnp.ones(40, dtype=complex))

    ws = jnp.linspace(1.0, 2.0, 14)

    def lowered(batch_size):
        return jax.jit(lambda x: sweep.map_runs(one, x, batch_size)).lower(ws).as_text()

    assert jax.default_backend() == "cpu"
    assert split_calls(lowered("auto")) == []
    assert split_calls(lowered("all"))  # 14 x 3 x 40^3 FLOP in one zgetrf
    np.testing.assert_allclose(jax.jit(lambda x: sweep.map_runs(one, x))(ws),
                               jax.jit(lambda x: sweep.map_runs(one, x, "all"))(ws), rtol=1e-12)


@pytest.mark.parametrize("name", [pytest.param("DUTSES", marks=pytest.mark.slow), "HYDROSES"])
def test_a_run_s_graph_gives_lapack_no_batch_it_splits(name):
    """One nonlinear run of each shipped vessel (its graph lowered, not compiled) has no batched LAPACK call
    that jaxlib would split over XLA's thread pool (tests/lapack_batches.py): the linearisation of the warm
    start takes its 2 n + 4 right-hand sides in chunks (jaxses.linear.DIFFERENCE_CHUNK). HYDROSES (n = 311)
    had two such calls (626 bag matrices at once) before; DUTSES (n = 58) is marked slow (the nonlinear
    calibration graph's slow test covers it too)."""
    import equinox as eqx
    from lapack_batches import lapack_calls, split_calls

    import jaxses

    vessel = load_vessel(name)
    eq = jaxses.equilibrium(vessel)
    w = 0.6 if name == "HYDROSES" else 4.0
    run = eqx.filter_jit(lambda omega, a: jaxses.response(vessel, omega, a, jaxses.Settings(), eq=eq))
    text = run.lower(jnp.asarray(w), jnp.asarray(0.01)).as_text()
    assert max(b for _, b, _ in lapack_calls(text)) > 100  # the linearisation's batched bag solves are there
    assert split_calls(text) == []
