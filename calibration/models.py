"""Forward models the calibration can fit with: (model, prepare) pairs in the form `calibration.problem` uses.

    "nonlinear": jaxses.response -- the nonlinear time-domain simulation to a periodic steady state and its
                 harmonic analysis (all quantities, incl. the mean added resistance, sinkage and trim);
    "linear":    the linear frequency-domain model of jaxses.linear (the uniform-pressure model linearised
                 about the calm-water equilibrium, radiation memory exact in the frequency domain): first
                 harmonics only (heave, pitch, cushion and bag pressure, heave force, pitch moment), exact
                 at small amplitude and much cheaper to compile and run; mean quantities are not available.

Both solve the calm-water equilibrium once per (experiment, speed) group: prepare = jaxses.equilibrium
for "nonlinear"; for "linear", `linear_prepare` also computes the state matrix J there (it does not depend
on the frequency), and `LINEAR_MODEL.linear_in_amplitude` tells `calibration.problem` to run it once per
frequency at A = 1. The linear model takes J and the forcing vector F_hat by central differences of the
right-hand side (jaxses.linear, difference_scale: steps of 1e-6 of the state scale), not by forward mode:
a fit differentiates the model once more (forward mode in the parameters), and through forward-mode J that
is third derivatives through the stern-bag solve (the compile times: benchmarks/bench_linear_jacobian.py).
The differenced model equals the forward-mode one within 1e-6
(tests/test_calibration_jaxses.py::test_linear_model_by_differences_equals_forward_mode, slow), and its
parameter gradients are exact derivatives of what it computes.
Complex amplitudes follow a(t) = Re{a exp(+i omega_e t)}, phases referenced to the incident crest at x = 0
(docs/design.md 2); the linear amplitudes are scaled by the wave amplitude A [m].
"""

from __future__ import annotations

import types
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp

from jaxses.dynamics import I_ETA3, I_ETA5, I_PC, I_PS
from jaxses.equilibrium import equilibrium
from jaxses.linear import calm_jacobian, equilibrium_forcing, linear_diagnostics, linearised_layout
from jaxses.simulate import state_scale
from jaxses.sweep import FIRST_HARMONICS

from .problem import ForwardModel

__all__ = ["MODELS", "get_model", "LinearResponse", "LinearPoint", "linear_model", "linear_prepare", "LINEAR_MODEL"]


# One jax.Array field per name of jaxses.sweep.FIRST_HARMONICS (the names jaxses.Response carries them under,
# so a tank-data quantity reads the same attribute from either model), then omega_e and k; built from that
# list so that it has one home.
LinearResponse = types.new_class("LinearResponse", (eqx.Module,), exec_body=lambda ns: ns.update(
    __module__=__name__,
    __annotations__=dict.fromkeys((*FIRST_HARMONICS, "omega_e", "k"), jax.Array),
    __doc__="""First-harmonic complex amplitudes of the linear model for wave amplitude A, one field per name of
    jaxses.sweep.FIRST_HARMONICS: heave [m], pitch [rad], cushion_pressure, bag_pressure [Pa], heave_force [N],
    pitch_moment [N m]; then omega_e [rad/s], k [rad/m]."""))


class LinearPoint(eqx.Module):
    """The linearisation point of one (experiment, speed) group: the calm-water equilibrium `eq`, the
    state matrix `jacobian` = df/dy there (jaxses.linear.calm_jacobian, radiation "exact") and the state
    sizes `difference_scale` its central differences (and those of the forcing vector) step by (None: the
    forcing vector by forward mode, as benchmarks/bench_linear_jacobian.py's baseline uses it)."""

    eq: Any
    jacobian: jax.Array
    difference_scale: jax.Array


def linear_prepare(vessel) -> LinearPoint:
    """Once per group: the calm-water equilibrium and the linear model's state matrix (frequency-free), by
    central differences of the right-hand side (steps 1e-6 of jaxses.simulate.state_scale; module
    docstring)."""
    eq = equilibrium(vessel)
    forcing = equilibrium_forcing(vessel, eq, 1.0, 0.0)
    scale = state_scale(*linearised_layout(vessel, forcing, eq, radiation="exact"))
    return LinearPoint(eq=eq, jacobian=calm_jacobian(vessel, forcing, eq, radiation="exact", difference_scale=scale),
                       difference_scale=scale)


def linear_model(vessel, omega, amplitude, settings, point) -> LinearResponse:
    """The linear frequency-domain response to a regular head wave (omega [rad/s], amplitude [m]).

    `settings` is unused (accepted for the common signature); point = linear_prepare(vessel). Motions and pressures are the state amplitudes of
    jaxses.linear.linear_state (radiation "exact"); the captive heave force and pitch moment come from
    jaxses.linear.linear_diagnostics (the first-order amplitudes of the recorded diagnostics along the linear
    solution). In free mode the forces are not provided (NaN): fit motions and pressures. The output is
    linear in the amplitude (`LINEAR_MODEL` declares it).
    """
    eq = point.eq
    forcing = equilibrium_forcing(vessel, eq, omega, amplitude)
    y_hat, d_hat = linear_diagnostics(vessel, forcing, eq, radiation="exact", jacobian=point.jacobian,
                                      difference_scale=point.difference_scale)
    if forcing.mode == "captive":
        forces = jnp.stack([d_hat.force_z, d_hat.moment_y])
    else:
        forces = jnp.full(2, jnp.nan + 0j)
    return LinearResponse(heave=y_hat[I_ETA3], pitch=y_hat[I_ETA5], cushion_pressure=y_hat[I_PC],
                          bag_pressure=y_hat[I_PS], heave_force=forces[0], pitch_moment=forces[1],
                          omega_e=forcing.omega_e, k=forcing.wave.k)


LINEAR_MODEL = ForwardModel(linear_model, linear_in_amplitude=True)
"""`linear_model` as a calibration model: linear in the amplitude."""


def _nonlinear():
    from .problem import default_model

    return default_model()


def _linear():
    return LINEAR_MODEL, linear_prepare


MODELS = {"nonlinear": _nonlinear, "linear": _linear}


def get_model(name: str):
    """(model, prepare) for a model name in MODELS."""
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r}; allowed: {', '.join(MODELS)} (or MODULE:FUNCTION on the "
                         "command line)")
    return MODELS[name]()
