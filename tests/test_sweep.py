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
