"""Finger-type bow seal: a flat plate from the bow end of the wet deck to the finger tip.

Model (docs/design.md 3.4; paper section 2.6, Moulijn 1998): the fingers are represented by a flat
boundary which coincides with their fore-most part. When the tip is below the local water line the
lower part of the fingers is bent back at the water surface (no leakage; the bent-back part and friction
are neglected), so only the part of the plate above the water line carries the cushion pressure. When
the tip is above the water line the gap is the tip's height above the water.

Conventions (docs/design.md 2): body axes x forward, z up, origin on the calm-water plane vertically
through the CG. Heave ``eta3`` is up-positive [m], pitch ``eta5`` bow-down-positive [rad]. A
body-fixed point (xb, zb) is mapped to the earth (translating) frame with the SMALL-ANGLE map

    x = xb + zb * eta5,    z = zb + eta3 - xb * eta5,

consistent with the docs/design.md statement that a hull point moves vertically by eta3 - x eta5. The water line
near the seal is z_w(x) = water_height + water_slope * (x - x_ref) (earth frame) with x_ref = the
seal's ``x_attach`` (taken as an earth-frame abscissa: the mean wave height and slope are sampled there).
Pressures are excess pressures over ambient [Pa]. Forces are those ON THE VESSEL [N] for the cushion
beam ``beam`` [m]; the moment My [N m] is about the earth-frame origin, right-handed about +y
(My = z Fx - x Fz with earth coordinates of the point of application).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._checks import check_value
from ..air import smooth_gap

__all__ = ["BowFingerSeal", "BowSealResponse", "bow_seal_response", "body_to_earth"]


def body_to_earth(xb: ArrayLike, zb: ArrayLike, heave: ArrayLike, pitch: ArrayLike):
    """Small-angle map of a body point to the earth frame (docs/design.md 2).

    Args:
        xb, zb: body coordinates [m] (x forward, z up, origin on the calm-water plane below the CG).
        heave: eta3 [m], up positive.
        pitch: eta5 [rad], bow down positive.

    Returns:
        (x, z) earth (translating-frame) coordinates [m]: x = xb + zb eta5, z = zb + eta3 - xb eta5.
    """
    return xb + zb * pitch, zb + heave - xb * pitch


class BowFingerSeal(eqx.Module):
    """Geometry of a finger bow seal (docs/design.md 3.4, paper section 2.6). Body coordinates.

    Attributes:
        x_attach: x of the attachment at the bow end of the wet deck [m] (body frame, forward +).
        z_attach: z of the attachment [m] (body frame, up +; the wet-deck height at the bow).
        length: length of the flat boundary from the attachment to the finger tip [m], > 0.
        angle: inclination of the boundary from the vertical [rad], |angle| < pi/2; positive when the
            tip is AFT of the attachment. Body tip position:
            (x_attach - length sin(angle), z_attach - length cos(angle)).
    """

    x_attach: Float[ArrayLike, ""]
    z_attach: Float[ArrayLike, ""]
    length: Float[ArrayLike, ""]
    angle: Float[ArrayLike, ""]

    def __check_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raise ValueError naming the offending field for concrete bad values (skipped for tracers)."""
        check_value("x_attach", self.x_attach, lambda v: True, "a real number [m]")
        check_value("z_attach", self.z_attach, lambda v: True, "a real number [m]")
        check_value("length", self.length, lambda v: v > 0.0, "> 0 [m]")
        check_value("angle", self.angle, lambda v: np.abs(v) < np.pi / 2, "in (-pi/2, pi/2) [rad]")


class BowSealResponse(eqx.Module):
    """Response of the bow finger seal (all float64 arrays; earth frame; forces on the vessel).

    Attributes:
        clearance: tip height above the local water line [m]; negative when the tip is below the
            water (fingers bent back, no leakage). The leakage model smooths max(clearance, 0).
        x_tip, z_tip: earth coordinates of the finger tip [m].
        x_end, z_end: earth coordinates of the lower end of the EFFECTIVE plate [m] (the tip, or the
            point where the plate meets the water line, smoothly blended).
        wetted_fraction: effective plate length / length [-] (1 when the tip is clear of the water).
        Fx, Fz: force of the cushion pressure on the effective plate, transmitted to the vessel [N].
        My: its moment about the earth-frame origin, right-handed about +y [N m].
        cushion_area: x-z area between the earth vertical through the attachment and the effective
            plate [m^2]; positive when the plate lies aft of that vertical (the area is removed from the
            rectangular cushion prism ending at x_attach). Multiply by the beam for a volume.
        attachment_height: height g_A of the attachment A (on the wet deck) above the local water line
            [m]; the model needs g_A > 0 (a run stops where the wet deck comes within 1 % of the plate
            length of the water: jaxses.simulate).
    """

    clearance: Array
    x_tip: Array
    z_tip: Array
    x_end: Array
    z_end: Array
    wetted_fraction: Array
    Fx: Array
    Fz: Array
    My: Array
    cushion_area: Array
    attachment_height: Array


def bow_seal_response(
    seal: BowFingerSeal,
    heave: ArrayLike,
    pitch: ArrayLike,
    p_c: ArrayLike,
    water_height: ArrayLike,
    water_slope: ArrayLike,
    beam: ArrayLike,
    smoothing: ArrayLike = 1e-4,
) -> BowSealResponse:
    """Bow finger seal response (docs/design.md 3.4; paper section 2.6).

    Let g_A and g_T be the heights of the attachment A and of the tip T above the local water line
    z_w(x) = water_height + water_slope (x - x_attach) (earth frame). Along the plate the height above
    the water is linear in the arc length s, so the plate meets the water line at
    s_w = length g_A / (g_A - g_T). The effective (wetted-by-cushion) plate runs from A to
    s_eff = min(length, s_w) (for g_T < 0 the lower part is bent back). The min is smoothed as

        s_eff = length (g_A - gap(g_T)) / (g_A - g_T),    eps = ``smoothing`` [m],

    with gap = jaxses.air.smooth_gap (max(g_T, 0) smoothed in the band |g_T| < eps only), i.e. the lower
    end sits at the smooth max gap(g_T) >= max(g_T, 0) above the water: exact for |g_T| >= eps, C^6 across
    the band's edges, and converging to the sharp min as eps -> 0 (error <= 0.113 eps in height, at
    g_T = 0). Requires g_A > g_T (the plate descends relative to the water line) and g_A > 0 (attachment
    above water).

    Force: the cushion pressure p_c acts on the cushion-facing (aft/upper) side of the effective plate,
    ambient (0 excess) outside; the plate is massless, so the force on the vessel is

        F = p_c * beam * s_eff * n_out,   n_out = (-d_z, d_x),   d = unit vector from A to the tip,

    (n_out points from the cushion to the outside, i.e. forward for a vertical plate), applied at the
    midpoint M of the effective plate: My = z_M Fx - x_M Fz.

    Args:
        seal: the geometry.
        heave: eta3 [m]. pitch: eta5 [rad] (bow down +).
        p_c: cushion excess pressure [Pa].
        water_height: mean wave height at the seal [m] (earth z of the water line at x = x_attach).
        water_slope: mean wave slope dz_w/dx at the seal [-].
        beam: cushion beam [m].
        smoothing: width eps [m] of the smooth min; default 1e-4 m (use ~1e-3 m at full scale).

    Returns:
        BowSealResponse (see its docstring for units and signs).
    """
    heave, pitch, p_c, h, s, beam, eps = (
        jnp.asarray(v, dtype=jnp.float64)
        for v in (heave, pitch, p_c, water_height, water_slope, beam, smoothing)
    )
    xt_b = seal.x_attach - seal.length * jnp.sin(seal.angle)
    zt_b = seal.z_attach - seal.length * jnp.cos(seal.angle)
    xa, za = body_to_earth(seal.x_attach, seal.z_attach, heave, pitch)
    xt, zt = body_to_earth(xt_b, zt_b, heave, pitch)

    def height(x, z):
        return z - (h + s * (x - seal.x_attach))

    g_a = height(xa, za)
    g_t = height(xt, zt)
    g_end = smooth_gap(g_t, eps)
    frac = (g_a - g_end) / (g_a - g_t)
    x_end = xa + frac * (xt - xa)
    z_end = za + frac * (zt - za)

    # Effective plate vector, its outward normal (from the cushion to the outside) and the force.
    dx, dz = x_end - xa, z_end - za
    fx = p_c * beam * (-dz)
    fz = p_c * beam * dx
    xm, zm = 0.5 * (xa + x_end), 0.5 * (za + z_end)
    my = zm * fx - xm * fz
    area = 0.5 * (xa - x_end) * (za - z_end)
    return BowSealResponse(
        clearance=g_t,
        x_tip=xt,
        z_tip=zt,
        x_end=x_end,
        z_end=z_end,
        wetted_fraction=frac,
        Fx=fx,
        Fz=fz,
        My=my,
        cushion_area=area,
        attachment_height=g_a,
    )
