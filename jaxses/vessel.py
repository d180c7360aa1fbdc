"""The SES model as data: equinox Modules (pytrees) for body, hulls, cushion, fans, leakage and seals.

Every array leaf is a calibratable float64 parameter; static fields hold names, counts and flags only.
Parameters are addressed by dotted names ("leakage.bow_coefficient", "fan_cushion.slope", ...):
see `get_parameter` / `set_parameters`. Conventions and units: docs/design.md 2 (x forward, z up,
origin on the calm-water plane through the CG; SI units).
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp

from .air import Fan, Leakage
from .seals.bow_finger import BowFingerSeal
from .seals.stern_bag import SternBagSeal

EXPERIMENTS = ("free", "captive", "forced_heave", "forced_pitch")


class Environment(eqx.Module):
    """Water and air properties: g [m/s^2], rho_water, rho_air [kg/m^3], p_atm [Pa], kappa [-] (c_p/c_v),
    depth [m] (static; inf for deep water)."""

    g: jax.Array
    rho_water: jax.Array
    rho_air: jax.Array
    p_atm: jax.Array
    kappa: jax.Array
    depth: float = eqx.field(static=True, default=math.inf)


class RigidBody(eqx.Module):
    """Mass [kg], pitch radius-of-gyration-based inertia I55 about the CG [kg m^2], z_cg [m] above calm water."""

    mass: jax.Array
    pitch_inertia: jax.Array
    z_cg: jax.Array


class Hulls(eqx.Module):
    """Side hulls as stations for hydrostatics and Froude-Krylov forces (wall-sided, docs/design.md 3.1).

    x [m] station positions, weights [m] trapezoid integration weights, waterline_beam [m] and
    section_area [m^2] summed over both hulls, draft [m] at the design reference position, z_buoyancy [m]
    vertical centre of buoyancy. radiation: a `jaxses.radiation.RadiationModel` from hull coefficients, or
    None (hydro = "none": hydrostatics and Froude-Krylov only). damping_scale [-] multiplies the
    radiation damping and memory (a calibratable correction; 1 = as computed).
    """

    x: jax.Array
    weights: jax.Array
    waterline_beam: jax.Array
    section_area: jax.Array
    draft: jax.Array
    z_buoyancy: jax.Array
    damping_scale: jax.Array
    radiation: eqx.Module | None = None

    @property
    def volume(self):
        """Displaced volume at the design reference [m^3]."""
        return jnp.sum(self.weights * self.section_area)

    @property
    def x_buoyancy(self):
        return jnp.sum(self.weights * self.section_area * self.x) / self.volume


class Cushion(eqx.Module):
    """Cushion plenum: beam B_c [m], wet-deck height z_d [m] above calm water at the design reference.

    The cushion extends from the stern bag's forward attachment (x_s = stern_seal.x_front) to the bow
    finger seal's attachment (x_b = bow_seal.x_attach). `free_surface` (static) selects the water surface
    response to the cushion pressure inside the cushion (docs/design.md 3.2.1): "rigid" (incident wave
    only), "static" (quasi-static depression p_c/(rho_w g), the zero-frequency limit at U = 0) or
    "dynamic" (the linear dynamic response of the water, `water`: a
    `jaxses.cushion_water.CushionWater` made for this cushion's length, beam, speed and depth, its states
    giving the air-volume change and the water elevation at the bow and stern seal lines that paper
    eq. 4 uses, docs/design.md 3.2.1 and 3.6; None otherwise). diaphragm_compliance C_d [m^3/Pa]: a
    flexible diaphragm in the wet deck (paper 3.1, used in model tests to scale the cushion stiffness) adds
    C_d p_c to the cushion volume; 0 for none. hull_coupling: the panel method's hull-cushion coupling in
    the time domain (`jaxses.hull_cushion.HullCushionStates`, docs/design.md 3.2.3; rigid or dynamic
    water), or None.
    """

    beam: jax.Array
    deck_height: jax.Array
    diaphragm_compliance: jax.Array
    water: eqx.Module | None = None
    hull_coupling: eqx.Module | None = None
    free_surface: str = eqx.field(static=True, default="rigid")

    def __check_init__(self):
        if (self.free_surface == "dynamic") != (self.water is not None):
            raise ValueError("cushion.free_surface = 'dynamic' needs its water model (Cushion.water), and only"
                             f" it has one; got free_surface = {self.free_surface!r} with water = "
                             f"{type(self.water).__name__}")
        if self.hull_coupling is not None and self.free_surface == "static":
            raise ValueError("cushion.hull_coupling needs free_surface = 'rigid' or 'dynamic' (its compliance "
                             "is taken relative to the water model's), got 'static'")


class Vessel(eqx.Module):
    """A complete SES model. `speed` U [m/s] ahead; `experiment` (static): free | captive | forced_*."""

    speed: jax.Array
    environment: Environment
    body: RigidBody
    hulls: Hulls
    cushion: Cushion
    fan_cushion: Fan
    fan_bag: Fan
    leakage: Leakage
    bow_seal: BowFingerSeal
    stern_seal: SternBagSeal
    name: str = eqx.field(static=True, default="vessel")
    experiment: str = eqx.field(static=True, default="free")

    @property
    def x_stern(self):
        return self.stern_seal.x_front

    @property
    def x_bow(self):
        return self.bow_seal.x_attach

    @property
    def cushion_length(self):
        return self.x_bow - self.x_stern

    @property
    def cushion_area(self):
        return self.cushion.beam * self.cushion_length

    @property
    def cushion_centroid(self):
        return 0.5 * (self.x_bow + self.x_stern)

    @property
    def weight(self):
        return self.body.mass * self.environment.g


# ----------------------------------------------------------------------------------------------------
# Parameters by dotted name (used by gradients, calibration and sweeps)


def _resolve(vessel, name):
    obj = vessel
    for part in name.split("."):
        if not hasattr(obj, part):
            raise KeyError(f"unknown vessel parameter {name!r} (no field {part!r})")
        obj = getattr(obj, part)
    return obj


def get_parameter(vessel: Vessel, name: str):
    """The array at a dotted name, e.g. get_parameter(v, "leakage.bow_coefficient")."""
    value = _resolve(vessel, name)
    if not eqx.is_array(value):
        raise KeyError(f"vessel parameter {name!r} is not an array leaf (it is {type(value).__name__})")
    return value


def set_parameters(vessel: Vessel, values: dict) -> Vessel:
    """A copy of the vessel with the named leaves replaced (works under jit/grad: values may be traced)."""
    names = list(values)
    for n in names:
        get_parameter(vessel, n)

    def where(v):
        return [_resolve(v, n) for n in names]

    return eqx.tree_at(where, vessel, [jnp.asarray(values[n], dtype=float) for n in names])


def calibratable_parameters(vessel: Vessel) -> list[str]:
    """Dotted names of all scalar float leaves (excluding environment constants and hull stations)."""
    out = []
    skip_prefixes = ("environment.", "hulls.x", "hulls.weights", "hulls.waterline_beam", "hulls.section_area",
                     "hulls.draft", "hulls.radiation", "cushion.water",
                     "cushion.hull_coupling")

    def walk(obj, prefix):
        if isinstance(obj, eqx.Module):
            for f in obj.__dataclass_fields__:
                walk(getattr(obj, f), f"{prefix}{f}.")
        elif eqx.is_array(obj) and jnp.ndim(obj) == 0:
            name = prefix[:-1]
            if not name.startswith(skip_prefixes):
                out.append(name)

    walk(vessel, "")
    return out
