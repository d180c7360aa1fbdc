"""Fit parameters by dotted name, with bounds enforced by smooth transforms.

A fit works on an unconstrained vector z (one entry per parameter); the physical value x follows from z by

    lower and upper finite:  x = lo + (hi - lo) * sigmoid(z)          (scaled logit;  z = logit((x-lo)/(hi-lo)))
    lower finite only:       x = lo + exp(z)                          (log;           z = log(x - lo))
    upper finite only:       x = hi - exp(z)                          (negative log;  z = log(hi - x))
    neither:                 x = s * z,  s = |x0| (or 1 if x0 = 0)     (scaled identity)

so that positivity and bounds hold for every z and a unit step in z is a relative change of order one.
Default bounds (none given): (0, inf) for a positive initial value, (-inf, 0) for a negative one (e.g. a fan
slope dQ/dp < 0), unbounded for zero.

Parameters are addressed by dotted paths into the vessel pytree ("leakage.bow_coefficient",
"fan_cushion.slope", "stern_seal.x_web", "speed"). The lookup is jaxses.get_parameter /
jaxses.set_parameters (any equinox Module tree: the jaxses Vessel or a test stand-in; traced values under
jit/grad); `get_parameter` / `set_parameters` here add that a fitted parameter is a scalar array.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import jax
import jax.numpy as jnp
import numpy as np

from jaxses.vessel import get_parameter as vessel_parameter, set_parameters as set_vessel_parameters
from jaxses.vessel_io import SCHEMA

__all__ = ["ParameterSpec", "parse_parameter", "make_specs", "get_parameter", "set_parameters",
           "to_physical", "to_unconstrained"]


def get_parameter(tree, name: str):
    """The scalar array at a dotted name (jaxses.get_parameter); KeyError naming the parameter if the path
    does not exist or its leaf is not a scalar array. Checked by tests/test_calibration_fit.py."""
    value = vessel_parameter(tree, name)
    if jnp.ndim(value) != 0:
        raise KeyError(f"vessel parameter {name!r} is not a scalar array (it has shape {jnp.shape(value)})")
    return value


def set_parameters(tree, values: dict):
    """A copy of tree with the named scalar leaves replaced (jaxses.set_parameters; values may be traced)."""
    for n in values:
        get_parameter(tree, n)
    return set_vessel_parameters(tree, values) if values else tree


@dataclasses.dataclass(frozen=True)
class ParameterSpec:
    """One fitted parameter: dotted name, bounds lower < upper (may be -inf / inf), and the identity
    scale s (used only when both bounds are infinite)."""

    name: str
    lower: float = -math.inf
    upper: float = math.inf
    scale: float = 1.0

    def __post_init__(self):
        if not (self.lower < self.upper):
            raise ValueError(f"parameter {self.name}: lower bound {self.lower} must be < upper {self.upper}")
        if not (self.scale > 0):
            raise ValueError(f"parameter {self.name}: scale must be > 0, got {self.scale}")

    @property
    def transform(self) -> str:
        lo, hi = math.isfinite(self.lower), math.isfinite(self.upper)
        return {(True, True): "logit", (True, False): "log", (False, True): "neglog",
                (False, False): "identity"}[(lo, hi)]

    def physical(self, z):
        """x(z) (jnp; differentiable)."""
        t = self.transform
        if t == "logit":
            return self.lower + (self.upper - self.lower) * jax.nn.sigmoid(z)
        if t == "log":
            return self.lower + jnp.exp(z)
        if t == "neglog":
            return self.upper - jnp.exp(z)
        return self.scale * z

    def unconstrained(self, x) -> float:
        """z(x) (NumPy); ValueError if x is not strictly inside the bounds."""
        x = float(x)
        if not (self.lower < x < self.upper):
            raise ValueError(f"parameter {self.name} = {x} is not strictly inside its bounds "
                             f"({self.lower}, {self.upper})")
        t = self.transform
        if t == "logit":
            u = (x - self.lower) / (self.upper - self.lower)
            return math.log(u / (1.0 - u))
        if t == "log":
            return math.log(x - self.lower)
        if t == "neglog":
            return math.log(self.upper - x)
        return x / self.scale

    def describe(self) -> str:
        return f"{self.name} in ({self.lower:g}, {self.upper:g}) [{self.transform}]"


def parse_parameter(text: str, initial=None) -> ParameterSpec:
    """'NAME', 'NAME=LO:HI', 'NAME=LO:', 'NAME=:HI' or 'NAME=free' -> ParameterSpec.

    Without bounds the default follows the sign of `initial` (module docstring)."""
    if "=" in text:
        name, b = text.split("=", 1)
        name, b = name.strip(), b.strip()
        if b.lower() == "free":
            lo, hi = -math.inf, math.inf
        else:
            if ":" not in b:
                raise ValueError(f"bad parameter bounds {text!r}: expected NAME=LO:HI, NAME=LO:, NAME=:HI "
                                 "or NAME=free")
            a, c = b.split(":", 1)
            try:
                lo = float(a) if a.strip() else -math.inf
                hi = float(c) if c.strip() else math.inf
            except ValueError:
                raise ValueError(f"bad parameter bounds {text!r}: LO and HI must be numbers") from None
    else:
        name = text.strip()
        x0 = 0.0 if initial is None else float(initial)
        lo, hi = (0.0, math.inf) if x0 > 0 else ((-math.inf, 0.0) if x0 < 0 else (-math.inf, math.inf))
    free = not (math.isfinite(lo) or math.isfinite(hi))
    # the scale only matters for the identity transform; 1 otherwise (equal specs -> one compiled loss)
    scale = abs(float(initial)) if free and initial is not None and float(initial) != 0 else 1.0
    return ParameterSpec(name, lo, hi, scale)


def schema_bounds(name: str):
    """(lower, upper) of a jaxses vessel-file field (jaxses.vessel_io.SCHEMA), or None if unknown."""
    sec, _, key = ("vessel.speed" if name == "speed" else name).partition(".")
    entry = SCHEMA.get((sec, key))
    return None if entry is None else (float(entry.lower), float(entry.upper))


def make_specs(vessel, params: Sequence) -> tuple[ParameterSpec, ...]:
    """ParameterSpecs from strings (see parse_parameter) or ParameterSpecs, checked against the vessel.

    A name without bounds gets the vessel-file schema's range when the name is a jaxses vessel-file field
    with a tight two-sided range (hi - lo <= 20 |x0|; e.g. leakage coefficients (0, 2) -> scaled logit), else
    the sign-keeping default of parse_parameter (fan slopes < 0 -> negative log)."""
    out = []
    for p in params:
        if isinstance(p, ParameterSpec):
            spec = p
            x0 = float(get_parameter(vessel, spec.name))
        else:
            name = p.split("=", 1)[0].strip()
            x0 = float(get_parameter(vessel, name))
            spec = parse_parameter(p, x0)
            sb = schema_bounds(name) if "=" not in p else None
            # only a tight two-sided range is worth a logit (a unit step in z is (hi - lo)/4 at the centre)
            if (sb is not None and sb[0] < x0 < sb[1] and math.isfinite(sb[0]) and math.isfinite(sb[1])
                    and sb[1] - sb[0] <= 20 * abs(x0)):
                spec = ParameterSpec(name, sb[0], sb[1], spec.scale)
        spec.unconstrained(x0)  # initial value inside the bounds
        out.append(spec)
    names = [s.name for s in out]
    if len(set(names)) != len(names):
        raise ValueError(f"parameter named twice: {[n for n in names if names.count(n) > 1][0]}")
    if not out:
        raise ValueError("no parameters to fit")
    return tuple(out)


def to_physical(specs, z):
    """Vector z -> jnp vector x of physical values."""
    return jnp.stack([s.physical(z[i]) for i, s in enumerate(specs)])


def to_unconstrained(specs, x) -> np.ndarray:
    """Physical values (sequence or dict by name) -> NumPy vector z."""
    if isinstance(x, dict):
        x = [x[s.name] for s in specs]
    return np.array([s.unconstrained(v) for s, v in zip(specs, x)], dtype=float)


def physical_jacobian_diag(specs, z) -> np.ndarray:
    """dx_i/dz_i (NumPy), for converting gradients and covariances between z and x."""
    return np.array([float(jax.grad(s.physical)(jnp.asarray(float(z[i])))) for i, s in enumerate(specs)])
