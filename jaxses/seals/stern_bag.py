"""Bag-type stern seal with one internal web (docs/design.md 3.4; paper section 2.5; Moulijn 1997).

Model
-----
The bag is an inextensible membrane without bending stiffness (tension only); its weight and inertia
are neglected (paper section 2.5). It is attached to the hull at the forward point A = (x_front,
z_front) on the wet deck (cushion side) and at the aft point C = (x_aft, z_aft) on the hull. One
internal web runs from the hull point W = (x_web, z_web) to the junction J on the membrane. The
membrane consists of two free spans:

* front span A -> J, length ``length_front``: p_s inside, p_c outside (cushion);
* aft span J -> C, length ``length_aft``: p_s inside, ambient (0 excess) outside.

Under a uniform pressure jump dp = p_inside - p_outside, a span with tension T [N/m] is a circular
arc of curvature kappa = dp / T [1/m] bulging outward (away from the bag) for dp > 0 and concave for
dp < 0 (p_c > p_s on the front span); dp = 0 gives a straight span. We carry kappa AND T as unknowns
with the equation T kappa = dp, which is regular through dp = 0. The web has p_s on both sides and is
a straight tension-only line of length ``length_web``: either taut (|J - W| = length_web, T_web >= 0)
or slack (T_web = 0, |J - W| <= length_web), expressed as min(T_web, length_web - |J - W|) = 0.

Water contact (exact, no penalty): when the free aft span would dip below the water line
z_w(x) = water_height + water_slope (x - x_front) (earth frame, x_ref = x_front), the membrane lies
flat on the water line over a contact length l >= 0; there the water pressure equals p_s, so the flat
part carries no normal load, keeps the tension T_aft, and joins the two arcs tangentially. Removing
the flat part and shifting the aft piece by +l e_w (e_w the unit vector along the water line, forward)
leaves one circular arc J -> C + l e_w of length length_aft - l whose lowest point (relative to the
water line) is where the flat part is inserted. The complementarity min(l, h_min) = 0 (h_min: the
lowest height of that arc above the water) switches contact on and off continuously (the contact
length grows from zero at lift-off).

Contact over the web junction (deep immersion): when the flat reaches J it continues forward onto the
front span, a flat of length l_f >= 0 ending at J. J then lies on the water; no point force can act
there (the water carries no concentrated load and both membrane tangents lie along the water), so the
force balance at J makes the web slack (T_w = 0) and T_f = T_a. The front span is then a circular arc
A -> T_f1 = J + l_f e_w of length L_f - l_f (outside p_c: the cushion ends where the membrane meets
the water), meeting the water tangentially. The switch is the complementarity min(l_f, phi) = 0,
with phi the angle [rad] through which the aft arc must turn from J to become parallel to the water
(phi > 0: the aft arc descends from J, as it must while J is clear; phi = 0: its tangent at J lies
along the water). The contact condition becomes min(l + l_f, h_min) = 0. The transition is
continuous: phi -> 0 as the aft flat reaches J, and l_f grows from zero.
Front contact forward of J (a pocket under J): when p_s > p_c bulges the front span down into the
cushion and its lowest point reaches the water while the taut web holds J clear of it (met in free
runs at p_s - p_c of 2-12 kPa, the aft flat near J), the front span lies flat on the water over a
length l_f inserted at the lowest point of the reduced front arc A -> J + l_f e_w (length L_f - l_f):
the same construction as the aft contact, the pieces on both sides keeping kappa_f, T_f. The pocket
between the two flats, under J, is taken as cushion air (p_c: an assumption, the pocket vented to
the cushion at the sidehulls in 3-D; a trapped-air pocket with its own pressure is not modelled), so
both front pieces see p_c outside. The switch is min(l_f, h_f) = 0, h_f the lowest
height of the reduced front arc above the water. Which of the two front-contact conditions holds
follows the web: min(l_f, phi) = 0 with a slack web (over J), min(l_f, h_f) = 0 with a taut one
(forward of J). Where the web goes slack the pocket has closed (J on the water, phi = h_f = 0), so
the two meet continuously (tested through aft contact -> pocket -> straddle).
LIMITATIONS (flagged by ``converged`` = False, the reason in ``status``): the front span touching the
water at its end J with the web taut (J on the water cannot carry the web's pull); contact over J
with a concave front span (p_c > p_s: the front arc would approach the water from below; in the tests
J stays clear of the water up to wet-deck immersion then); the flat reaching A (the wet deck) or C;
the aft flat length l < 0 while the front span is in contact (the contact would lie on the front span
only). The piece of the aft span between J and its flat keeps the ambient pressure outside (as in
the paper's lobe model), although with a contact the air there belongs to the cushion or the pocket.

Unknowns u = (J - A, kappa_f, kappa_a, T_f, T_a, T_w, l, l_f) (9, scaled by L_s = length_front +
length_aft and p_ref = max(|p_s|, |p_c|, 1 Pa)): front and aft chord-length constraints
chord = L sinc(kappa L / 2), the web condition, force balance at J (2), T kappa = dp (2; regular
through dp = 0 and through T = 0), two contact complementarities. Solved by a damped Newton method, with
fixed iteration counts from scratch and stopping at max|residual| <= 1e-12 from a warm start (trust
region per unknown, best of a few trial step lengths, tensions projected to T >= 0 so the unphysical
compressive branch of T kappa = dp is never entered); a warm start first runs chord iterations on the
guess's Jacobian, which reach the tolerance alone in 9 of 10 of a DUTSES run's stage solves (docs/design.md
3.4.4).
Initial guess from scratch: a
geometric free-hanging guess for a water line lowered below the bag, followed by continuation of the
water height back to its true value in 8 stages (this follows the contact branch from lift-off and
works for p_c in 0..1.2 p_s, heave -2..+2 m at full scale and -0.025..+0.05 m at model scale with the
recommended geometries). The final solve is wrapped in ``jax.lax.custom_root``: derivatives come
from the implicit function theorem (no unrolled iterations).

Degenerate case p_c == p_s: the front span is then straight if it is taut; if the water pushes J up so
far that it is slack (possible only at p_c == p_s exactly), its shape is indeterminate. A tie-break
bias of 1e-10 p_ref on the front pressure jump selects the outward bulge; crossing p_c = p_s while
the front span is slack flips its bulge (a physical snap-through: volume and cushion_area jump,
forces do not). A collapsed bag (p_s <= 0) is outside the model.

Conventions (docs/design.md 2): body axes x forward, z up, origin on the calm-water plane vertically
through the CG; heave eta3 up +, pitch eta5 bow down +; body points are mapped to the earth
(translating) frame with the small-angle map x = xb + zb eta5, z = zb + eta3 - xb eta5. Pressures are
excess pressures [Pa]. Forces are on the VESSEL [N] for the cushion beam ``beam`` [m]; moments My
[N m] about the earth-frame origin, right-handed about +y: My = z Fx - x Fz. Membrane traversal is
A -> J -> C; the bag interior is on its right-hand side (clockwise in the x-z plane, x right, z up).
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import jax.scipy.linalg
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._checks import check_value, is_concrete
from .bow_finger import body_to_earth

__all__ = [
    "STATUS_FOLD",
    "STATUS_MESSAGES",
    "SternBagSeal",
    "SternBagResponse",
    "stern_bag_response",
    "stern_bag_shape",
    "wet_deck_height",
]

_N_NEWTON = 30  # iterations of the first (free-hanging) solve
_N_STAGES = 8  # continuation stages in the water height
_N_STAGE_ITERS = 8  # Newton iterations per stage
_N_NEWTON_FINAL = 12
_N_NEWTON_WARM = 10  # iterations from a warm start (``guess``), e.g. inside a time integration
# A warm start first runs chord iterations on the guess's Jacobian (``_warm_solve``): at most _N_CHORD, while
# each multiplies max|residual| by at most _CHORD_GAIN; an iterate more than _CHORD_REACH (relative, per
# unknown) from the guess is refused.
_N_CHORD = 10
_CHORD_GAIN = 0.25
_CHORD_REACH = 1e-3
# A warm-started solve stops once max|residual| <= _WARM_TOL (scaled units; the outputs are checked
# against 1e-9, and one more quadratic Newton step from 1e-12 would only reach the rounding floor).
_WARM_TOL = 1e-12
# Tie-break of p_s == p_c: the front span's pressure jump is biased by +1e-10 p_ref, so a
# slack front span (possible only at p_s == p_c, where its shape is indeterminate) bulges outward.
_DP_BIAS = 1e-10
_T_MIN = 1e-13  # smallest membrane tension in Newton iterates [scaled by p_ref (L_f + L_a)]
# Largest Newton step per unknown (scaled units; at least half the unknown's magnitude).
_CAPS = np.array([0.5, 0.5, 1.0, 1.0, 0.5, 0.5, 0.5, 0.5, 0.5])
N_UNKNOWNS = _CAPS.size  # size of ``SternBagResponse.solution``
# ``SternBagResponse.status``: why a state is outside the bag model (0: inside it).
STATUS_MESSAGES = (
    "inside the bag model",
    "the bag shape solve did not converge",
    "a membrane tension fell to zero",
    "the water contact reached the aft attachment (transom)",
    "the wet deck at the bag's forward attachment reached the water",
    "the water contact on the front span lost the aft span's contact",
    "the front span or the web junction went below the water line away from the contact",
    "the front span's water contact reached the web junction while the web is taut",
    "the bag's shape folded: the membrane shape the run followed has no continuation here, another shape does "
    "(the bag would snap through to it, driven by the membrane's inertia, which the quasi-static bag model "
    "neglects)",
)
# Index of the fold in STATUS_MESSAGES: given by the simulator at a run's stop (jaxses.simulate), never by
# stern_bag_response, which sees one state only.
STATUS_FOLD = len(STATUS_MESSAGES) - 1
_STEPS = (1.0, 0.5, 0.25, 0.1, 0.03)


# ----------------------------------------------------------------------------------------------
# Geometry helpers (plain 2-vectors as (x, z) tuples of arrays)
# ----------------------------------------------------------------------------------------------


def _rot(v, a):
    """Rotate the 2-vector v = (x, z) counter-clockwise (x towards z) by the angle a [rad]."""
    c, s = jnp.cos(a), jnp.sin(a)
    return (c * v[0] - s * v[1], s * v[0] + c * v[1])


def _sinc(x):
    """sin(x)/x, smooth (with derivatives) through x = 0."""
    return jnp.sinc(x / jnp.pi)


def _seg_coef(x):
    """(x - sin x) / x**2, odd and smooth through 0 (series for |x| < 1e-2)."""
    small = jnp.abs(x) < 1e-2
    xs = jnp.where(small, 1.0, x)
    exact = (xs - jnp.sin(xs)) / xs**2
    series = x / 6.0 - x**3 / 120.0 + x**5 / 5040.0
    return jnp.where(small, series, exact)


def _segment_area(length, kappa):
    """Area [m^2] between a circular arc and its chord (Moulijn 1997 bag model, docs/design.md 3.4).

    For an arc of length L and curvature kappa (bulging to the LEFT of the traversal, i.e. outward
    of the bag, for kappa > 0): A = (phi - sin phi) / (2 kappa^2) = L^2 (x - sin x)/(2 x^2), x = kappa L.
    Odd in kappa (negative for a concave span) and in L.
    """
    return 0.5 * length**2 * _seg_coef(kappa * length)


def _norm(v):
    return jnp.sqrt(v[0] ** 2 + v[1] ** 2)


def _arc_point(p0, e, length, kappa, s):
    """Point at arc length s along a circular arc from p0 (Moulijn 1997; docs/design.md 3.4).

    The arc has total length ``length``, chord direction e (unit), curvature kappa > 0 turning
    clockwise (bulge to the left of the traversal). Tangent t(sigma) = R(kappa L/2 - kappa sigma) e,
    hence P(s) = p0 + s sinc(kappa s/2) R(kappa (L - s)/2) e. Regular through kappa = 0.
    """
    d = _rot(e, 0.5 * kappa * (length - s))
    f = s * _sinc(0.5 * kappa * s)
    return (p0[0] + f * d[0], p0[1] + f * d[1])


def _arc_bottom_angle(e, length, kappa, slope):
    """Turning angle [rad] from the start of the arc to its point parallel to the water line.

    The tangent angle is alpha(sigma) = alpha0 - kappa sigma, alpha0 = angle(e) + kappa L / 2. The
    height above the line of slope ``slope`` is stationary-minimum where the tangent is -e_w
    (kappa > 0, moving aft along the bottom) or +e_w (kappa < 0). The angle still to turn,
    sgn(kappa) (alpha0 - target), is wrapped into [-pi/2, 3 pi/2): negative means the arc already
    rises from its start (by less than a right angle), so its start is its lowest point; it is
    continuous through 0 (the start parallel to the water).
    """
    beta = jnp.arctan2(slope, 1.0)
    alpha0 = jnp.arctan2(e[1], e[0]) + 0.5 * kappa * length
    pos = kappa >= 0
    target = jnp.where(pos, beta + jnp.pi, beta)
    sgn = jnp.where(pos, 1.0, -1.0)
    return jnp.mod(sgn * (alpha0 - target) + 0.5 * jnp.pi, 2 * jnp.pi) - 0.5 * jnp.pi


def _arc_lowest_s(e, length, kappa, slope):
    """Arc length in [0, L] of the lowest point of the arc relative to a line of slope ``slope``:
    the turning angle of ``_arc_bottom_angle`` over |kappa|, clipped to [0, L] (then the minimum over
    the arc is the min over this point and the two ends)."""
    kabs = jnp.maximum(jnp.abs(kappa), 1e-12)
    return jnp.clip(_arc_bottom_angle(e, length, kappa, slope) / kabs, 0.0, length)


# ----------------------------------------------------------------------------------------------
# Seal geometry
# ----------------------------------------------------------------------------------------------


def _lens_distance(w, a, ra, c, rc, n=4000):
    """Distance from w to the lens {|p - a| <= ra} & {|p - c| <= rc} (numpy, concrete values)."""
    def inside(p):
        return (np.hypot(p[..., 0] - a[0], p[..., 1] - a[1]) <= ra * (1 + 1e-12)) & (
            np.hypot(p[..., 0] - c[0], p[..., 1] - c[1]) <= rc * (1 + 1e-12))

    if inside(np.asarray(w)):
        return 0.0
    t = np.linspace(0, 2 * np.pi, n)
    pts = np.concatenate(
        [np.stack([a[0] + ra * np.cos(t), a[1] + ra * np.sin(t)], -1),
         np.stack([c[0] + rc * np.cos(t), c[1] + rc * np.sin(t)], -1)])
    pts = pts[inside(pts)]
    if pts.size == 0:
        return np.inf
    return float(np.min(np.hypot(pts[:, 0] - w[0], pts[:, 1] - w[1])))


class SternBagSeal(eqx.Module):
    """Geometry of a bag stern seal with one internal web (docs/design.md 3.4; paper 2.5). Body frame [m].

    Attributes:
        x_front, z_front: forward attachment A on the wet deck (cushion side).
        x_aft, z_aft: aft attachment C on the hull (x_aft < x_front).
        x_web, z_web: hull root W of the internal web.
        length_front: membrane length A -> J (cushion-facing span) [m], > 0.
        length_aft: membrane length J -> C (aft lobe, the part that touches the water) [m], > 0.
        length_web: web length W -> J [m], > 0.

    The hull boundary inside the bag is taken as the straight segments A -> W -> C.
    Validation (concrete values only; skipped for tracers): finite values, positive lengths,
    length_front + length_aft > |A - C| (the membrane must be able to close with slack), x_aft <
    x_front, W distinct from A and C, and the web able to reach some admissible junction (a point
    within length_front of A and length_aft of C).
    """

    x_front: Float[ArrayLike, ""]
    z_front: Float[ArrayLike, ""]
    x_aft: Float[ArrayLike, ""]
    z_aft: Float[ArrayLike, ""]
    x_web: Float[ArrayLike, ""]
    z_web: Float[ArrayLike, ""]
    length_front: Float[ArrayLike, ""]
    length_aft: Float[ArrayLike, ""]
    length_web: Float[ArrayLike, ""]

    def __check_init__(self):
        self.validate()

    def validate(self) -> None:
        """Raise ValueError naming the offending field (concrete values only)."""
        for name in ("x_front", "z_front", "x_aft", "z_aft", "x_web", "z_web"):
            check_value(name, getattr(self, name), lambda v: True, "a real number [m]")
        for name in ("length_front", "length_aft", "length_web"):
            check_value(name, getattr(self, name), lambda v: v > 0.0, "> 0 [m]")
        vals = [getattr(self, f) for f in self.__dataclass_fields__]
        if not all(is_concrete(v) for v in vals):
            return
        if any(np.ndim(v) != 0 for v in vals):
            return  # batched geometry: per-element closure checks are the caller's business
        xa, za, xc, zc, xw, zw, lf, la, lw = (float(v) for v in vals)
        if not xc < xa:
            raise ValueError(f"x_aft={xc} must be < x_front={xa} (the aft attachment is aft of A).")
        chord = np.hypot(xa - xc, za - zc)
        if not lf + la > chord * (1 + 1e-9):
            raise ValueError(
                f"length_front + length_aft = {lf + la} must exceed |A - C| = {chord} (the membrane"
                " cannot close between the attachments); increase length_front or length_aft.")
        if np.hypot(xw - xa, zw - za) < 1e-9 * chord or np.hypot(xw - xc, zw - zc) < 1e-9 * chord:
            raise ValueError("x_web/z_web: the web root W must differ from the attachments A and C.")
        dist = _lens_distance((xw, zw), (xa, za), lf, (xc, zc), la)
        if not lw >= dist:
            raise ValueError(
                f"length_web={lw} is too short: the nearest admissible junction is {dist} from the"
                " web root W; increase length_web or move x_web/z_web.")


# ----------------------------------------------------------------------------------------------
# Response
# ----------------------------------------------------------------------------------------------


class SternBagResponse(eqx.Module):
    """Response of the stern bag (docs/design.md 3.4; paper 2.5). Earth frame; forces on the vessel.

    Attributes:
        clearance: min height of the membrane above the water line [m] (vertical) when clear of the
            water (the leakage gap); in contact it is -kappa_aft l^2 / 8 (<= 0), the depth by which
            the free aft circle of the current curvature would cut the water line over the contact
            chord l (parabolic sagitta). It is continuous through lift-off with a slope of about 1 in
            the immersion on both sides; use the smoothed max(clearance, 0) as the gap (jaxses.air.smooth_gap).
        contact_length: length of membrane lying flat on the water [m] (>= 0), in all.
        contact_length_front: the part of it on the front span, forward of J [m] (> 0 only when the
            contact straddles the web junction; the web is then slack).
        volume: bag air volume [m^3] between the hull boundary A-W-C, membrane and water, x beam.
        cushion_area: x-z area [m^2] enclosed between the front span and the earth vertical through A
            (closed horizontally at the height of J), positive where the bag bulges FORWARD of that
            vertical into the cushion prism (area to subtract from the prism ending at x = x_A).
        Fx_connection, Fz_connection, My_connection: sum of the membrane tensions at A and C and the
            web tension at W, acting on the vessel [N], [N], [N m] (the seal dynamometer of eq. (6)).
        Fx, Fz, My: total bag force on the vessel: connection forces plus p_s on the hull boundary
            A -> W -> C inside the bag [N], [N], [N m].
        tension_front, tension_aft, tension_web: [N/m] (per unit beam).
        kappa_front, kappa_aft: span curvatures [1/m], > 0 bulging outward of the bag.
        x_J, z_J: junction (earth) [m]. x_A, z_A, x_C, z_C, x_W, z_W: attachments (earth) [m].
        s_bottom: arc length from J along the aft arc to the start of the flat/lowest point [m]
            (0 when the contact straddles J).
        s_front: arc length from A along the reduced front arc to where its flat is (or would be)
            inserted [m]: with a taut web the arc's lowest point above the water (the flat lies forward
            of J there when the front span touches the water), with a slack web its end L_f - l_f (a
            flat there straddles J).
        water_height, water_slope, x_ref: the water line used [m], [-], [m].
        residual: max-norm of the scaled residual at the solution [-].
        converged: True when the solution is valid (bool): residual < 1e-9, both membrane tensions
            positive, the contact flat reaching neither the aft attachment C nor the forward one A
            (the wet deck), a non-negative aft flat, and neither the front arc nor J below the water
            line. False flags a state outside the model (e.g. C or A immersed); do not trust it.
        status: why a state is outside the model (int32; 0 when converged): the index into
            ``STATUS_MESSAGES`` of the first failed check.
        solution: the scaled unknowns (N_UNKNOWNS = 9,) of the solve, to warm-start a nearby solve (``guess``).
    """

    clearance: Array
    contact_length: Array
    contact_length_front: Array
    volume: Array
    cushion_area: Array
    Fx_connection: Array
    Fz_connection: Array
    My_connection: Array
    Fx: Array
    Fz: Array
    My: Array
    tension_front: Array
    tension_aft: Array
    tension_web: Array
    kappa_front: Array
    kappa_aft: Array
    x_J: Array
    z_J: Array
    x_A: Array
    z_A: Array
    x_C: Array
    z_C: Array
    x_W: Array
    z_W: Array
    s_bottom: Array
    s_front: Array
    water_height: Array
    water_slope: Array
    x_ref: Array
    residual: Array
    converged: Array
    status: Array
    solution: Array


class _Params(NamedTuple):
    a: tuple
    c: tuple
    w: tuple
    lf: Array
    la: Array
    lw: Array
    dpf: Array
    dpa: Array
    h: Array
    slope: Array
    xref: Array
    ls: Array  # length scale [m]
    pr: Array  # pressure scale [Pa]


def _above_water(x, z, h, slope, x_ref):
    """Vertical height of the earth point (x, z) above the water line z_w(x) = h + slope (x - x_ref) [m]."""
    return z - (h + slope * (x - x_ref))


def _height(p, prm: _Params):
    """Vertical height of the point p above the solve's water line (`_above_water`)."""
    return _above_water(p[0], p[1], prm.h, prm.slope, prm.xref)


def wet_deck_height(r: SternBagResponse):
    """Height of the bag's forward attachment A (on the wet deck) above the response's water line [m]: what
    the solve's wet-deck check (status 4) tests, from a SternBagResponse (`jaxses.simulate` reads a failed
    solve with A this close to the water as the wet deck reaching it)."""
    return _above_water(r.x_A, r.z_A, r.water_height, r.water_slope, r.x_ref)


def _unpack(u, prm: _Params):
    ts = prm.pr * prm.ls
    j = (prm.a[0] + u[0] * prm.ls, prm.a[1] + u[1] * prm.ls)
    return j, u[2] / prm.ls, u[3] / prm.ls, u[4] * ts, u[5] * ts, u[6] * ts, u[7] * prm.ls, u[8] * prm.ls


def _geometry(u, prm: _Params):
    """All derived geometry of a state u (used by the residual and the outputs)."""
    j, kf, ka, tf, ta, tw, l, lff = _unpack(u, prm)
    a, c, w = prm.a, prm.c, prm.w
    nrm = jnp.sqrt(1.0 + prm.slope**2)
    e_w = (1.0 / nrm, prm.slope / nrm)
    # Web, and which of its two branches is active: taut (the length constraint binds, T_w >= 0) or
    # slack (T_w = 0); the same comparison as the residual min(T_w, L_w - |J - W|).
    vw = (w[0] - j[0], w[1] - j[1])
    dw = _norm(vw)
    uw = (vw[0] / dw, vw[1] / dw)
    taut = tw / (prm.pr * prm.ls) > (prm.lw - dw) / prm.ls
    # Reduced front arc A -> T_f1 = J + l_f e_w of length L_f - l_f (the front flat of length l_f
    # removed). The flat is inserted at arc length s_f: at the arc's lowest point with a taut web (the
    # front contact forward of J, trapping the pocket under J), at its end with a slack web (the
    # contact straddling J, flat T_f1 -> J). The pieces on both sides keep the curvature kappa_f.
    lfr = prm.lf - lff
    tf1 = (j[0] + lff * e_w[0], j[1] + lff * e_w[1])
    vf = (tf1[0] - a[0], tf1[1] - a[1])
    cf = _norm(vf)
    ef = (vf[0] / cf, vf[1] / cf)
    sf_low = _arc_lowest_s(ef, lfr, kf, prm.slope)
    h_front_low = _height(_arc_point(a, ef, lfr, kf, sf_low), prm)
    sf = jnp.where(taut, sf_low, lfr)
    tf3 = _arc_point(a, ef, lfr, kf, sf)  # start of the front flat
    tf4 = (tf3[0] - lff * e_w[0], tf3[1] - lff * e_w[1])  # its aft end (J when straddling)
    # Reduced aft arc J -> C' = C + l e_w of length L_a - l (flat part removed).
    lr = prm.la - l
    cp = (c[0] + l * e_w[0], c[1] + l * e_w[1])
    va = (cp[0] - j[0], cp[1] - j[1])
    ca = _norm(va)
    ea = (va[0] / ca, va[1] / ca)
    phi = _arc_bottom_angle(ea, lr, ka, prm.slope)  # > 0 while the aft arc descends from J
    s1 = _arc_lowest_s(ea, lr, ka, prm.slope)
    t1 = _arc_point(j, ea, lr, ka, s1)
    t2 = (t1[0] - l * e_w[0], t1[1] - l * e_w[1])
    return dict(j=j, kf=kf, ka=ka, tf=tf, ta=ta, tw=tw, l=l, lff=lff, lfr=lfr, tf1=tf1, cf=cf, ef=ef,
                sf=sf, sf_low=sf_low, h_front_low=h_front_low, tf3=tf3, tf4=tf4, taut=taut,
                lr=lr, cp=cp, ca=ca, ea=ea, phi=phi, s1=s1, t1=t1, t2=t2, dw=dw, uw=uw, e_w=e_w)


def bag_residual(u, prm: _Params, straddle=True):
    """Scaled residual of the bag equations (docs/design.md 3.4; paper 2.5; Moulijn 1997), 9 components:

    1. |T_f1 - A| - (L_f - l_f) sinc(kappa_f (L_f - l_f) / 2)  front chord, T_f1 = J + l_f e_w
    2. |C' - J| - (L_a - l) sinc(kappa_a (L_a - l) / 2)        reduced aft chord, C' = C + l e_w
    3. min(T_w, L_w - |J - W|)                                 tension-only web (taut or slack)
    4-5. -T_f t_f(J) + T_a t_a(J) + T_w (W - J)/|W - J| = 0    force balance of the junction
    6. T_f kappa_f - (p_s - p_c)                               front arc radius T/dp
    7. T_a kappa_a - p_s                                       aft arc radius T/p_s
    8. min(l + l_f, h_min)                                     contact complementarity
    9. min(l_f, phi) (slack web) or min(l_f, h_f) (taut web)   contact on the front span (module docstring)

    t_f(J) is the front arc's end tangent (carried along the flat T_f1 -> J when l_f > 0).
    ``straddle=False`` (static) replaces 9 by l_f = 0: the aft-lobe contact model alone, used for the
    continuation that builds the initial guess.

    Lengths scaled by L_s, tensions by p_ref L_s, pressures by p_ref. Tangents of an arc traversed
    from P0 to P1 with outward-bulge curvature kappa: t(P0) = R(+kappa L/2) e, t(P1) = R(-kappa L/2) e.
    """
    g = _geometry(u, prm)
    ts = prm.pr * prm.ls
    r_front = (g["cf"] - g["lfr"] * _sinc(0.5 * g["kf"] * g["lfr"])) / prm.ls
    r_aft = (g["ca"] - g["lr"] * _sinc(0.5 * g["ka"] * g["lr"])) / prm.ls
    r_web = jnp.minimum(g["tw"] / ts, (prm.lw - g["dw"]) / prm.ls)
    tfj = _rot(g["ef"], -0.5 * g["kf"] * g["lfr"])  # front tangent at J (traversal direction)
    taj = _rot(g["ea"], 0.5 * g["ka"] * g["lr"])  # aft tangent at J
    fx = -g["tf"] * tfj[0] + g["ta"] * taj[0] + g["tw"] * g["uw"][0]
    fz = -g["tf"] * tfj[1] + g["ta"] * taj[1] + g["tw"] * g["uw"][1]
    # T kappa = dp: regular through dp = 0 (straight span) and through T = 0 (a slack front span
    # when p_c ~ p_s and the junction is pushed up by the water; then kappa follows the chord).
    r_tf = (g["tf"] * g["kf"] - prm.dpf) / prm.pr
    r_ta = (g["ta"] * g["ka"] - prm.dpa) / prm.pr
    hmin = _height(g["t1"], prm)
    r_contact = jnp.minimum(g["l"] + g["lff"], hmin) / prm.ls
    # Front-span contact: over J with a slack web (phi = 0 at J), forward of J with a taut web (the
    # lowest point of the front arc on the water, h_f = 0). Where the branch switches (the pocket
    # under J collapsing as the web goes slack) both conditions hold: J lies on the water, phi = 0.
    front_gap = jnp.where(g["taut"], g["h_front_low"] / prm.ls, g["phi"])
    r_straddle = jnp.minimum(g["lff"] / prm.ls, front_gap) if straddle else g["lff"] / prm.ls
    return jnp.stack([r_front, r_aft, r_web, fx / ts, fz / ts, r_tf, r_ta, r_contact, r_straddle])


def _inv_sinc(r):
    """x in [0, pi) with sin(x)/x = r, for r in (0, 1) (bisection, 60 fixed steps)."""
    r = jnp.clip(r, 1e-6, 1.0 - 1e-12)

    def body(_, lohi):
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        big = _sinc(mid) > r  # sinc decreasing on [0, pi]
        return jnp.where(big, mid, lo), jnp.where(big, hi, mid)

    lo, hi = jax.lax.fori_loop(0, 60, body, (jnp.zeros_like(r), jnp.full_like(r, jnp.pi)))
    return 0.5 * (lo + hi)


def _initial_guess(prm: _Params):
    """Geometric initial guess (works from calm to fully immersed; see module docstring).

    J: the lower intersection of the circle of radius 0.97 length_front about A with the circle of
    radius length_web about W (taut web, nearly straight front span); the aft arc through J and C is
    then fixed by its length, T_a = p_s / kappa_a, and T_f, T_w follow from the force balance at J
    with a straight front span. If the aft arc dips below the water, the contact length is guessed
    from the depth of its lowest point.
    """
    a, w, c = prm.a, prm.w, prm.c
    r1, r2 = 0.97 * prm.lf, prm.lw
    d = jnp.maximum(_norm((w[0] - a[0], w[1] - a[1])), 1e-12)
    e = ((w[0] - a[0]) / d, (w[1] - a[1]) / d)
    along = (d**2 + r1**2 - r2**2) / (2 * d)
    along = jnp.clip(along, -r1, r1)
    perp = jnp.sqrt(jnp.maximum(r1**2 - along**2, 1e-6 * r1**2))
    n = (-e[1], e[0])
    n = jax.tree.map(lambda q: jnp.where(n[1] > 0, -q, q), n)  # downward
    j = (a[0] + along * e[0] + perp * n[0], a[1] + along * e[1] + perp * n[1])
    vac = (c[0] - j[0], c[1] - j[1])
    cac = jnp.maximum(_norm(vac), 1e-12)
    x = _inv_sinc(cac / prm.la)
    ka = 2 * x / prm.la
    ta = prm.dpa / ka
    ea = (vac[0] / cac, vac[1] / cac)
    taj = _rot(ea, x)
    # -T_f e_f + T_a t_a + T_w u_w = 0 with e_f = (J - A)/|J - A| (straight front span).
    vf = (j[0] - a[0], j[1] - a[1])
    cf = _norm(vf)
    ef = (vf[0] / cf, vf[1] / cf)
    vw = (w[0] - j[0], w[1] - j[1])
    dw = _norm(vw)
    uw = (vw[0] / dw, vw[1] / dw)
    det = -ef[0] * uw[1] + ef[1] * uw[0]
    rhs = (-ta * taj[0], -ta * taj[1])
    det = jnp.where(jnp.abs(det) < 1e-6, 1e-6, det)
    tf = (rhs[0] * uw[1] - rhs[1] * uw[0]) / det
    tw = (-ef[0] * rhs[1] + ef[1] * rhs[0]) / det
    tf = jnp.maximum(tf, 0.2 * ta)
    tw = jnp.maximum(tw, 0.0)
    kf = prm.dpf / tf
    # Contact guess: chord of the aft circle at the depth of its lowest point.
    s1 = _arc_lowest_s(ea, prm.la, ka, prm.slope)
    hlow = _height(_arc_point(j, ea, prm.la, ka, s1), prm)
    depth = jnp.maximum(-hlow, 0.0)
    l0 = jnp.minimum(2.0 * jnp.sqrt(jnp.maximum(2.0 * depth / ka - depth**2, 0.0)), 0.8 * prm.la)
    ts = prm.pr * prm.ls
    return jnp.stack([(j[0] - a[0]) / prm.ls, (j[1] - a[1]) / prm.ls, kf * prm.ls, ka * prm.ls,
                      tf / ts, ta / ts, tw / ts, l0 / prm.ls, jnp.zeros_like(l0)])


def _keep_tensions(u):
    """u (..., 9) with the membrane tensions (unknowns 4, 5) kept >= _T_MIN: the compressive branch T < 0
    of T kappa = dp is unphysical, so no iterate (Newton trial, fallback or chord step) enters it."""
    return u.at[..., 4:6].set(jnp.maximum(u[..., 4:6], _T_MIN))


def newton_step(fun, u, r):
    """One damped Newton step from u (residual r = fun(u)): trust region per unknown, tensions kept
    >= 0, best of the trial step lengths _STEPS (a tiny fallback step if none decreases max|r|).
    Returns (u_new, fun(u_new))."""
    steps = jnp.asarray(_STEPS)
    jac = jax.jacfwd(fun)(u)
    du = jnp.linalg.solve(jac, -r)
    du = jnp.where(jnp.all(jnp.isfinite(du)), du, jnp.zeros_like(du))
    caps = jnp.maximum(_CAPS, 0.5 * jnp.abs(u))
    big = jnp.max(jnp.abs(du) / caps)
    du = du * jnp.minimum(1.0, 1.0 / jnp.maximum(big, 1e-300))  # trust region, scaled units
    cand = _keep_tensions(u[None, :] + steps[:, None] * du[None, :])
    res = jax.vmap(fun)(cand)
    norms = jnp.max(jnp.abs(res), axis=1)
    norms = jnp.where(jnp.isfinite(norms), norms, jnp.inf)
    best = jnp.argmin(norms)
    fallback = _keep_tensions(u + 0.03 * du)
    take = norms[best] < jnp.max(jnp.abs(r)) * (1 + 1e-12) + 1e-300
    u_new = jnp.where(take, cand[best], fallback)
    return u_new, jnp.where(take, res[best], fun(fallback))


def _newton_solve(fun, u0, iters=_N_NEWTON_FINAL, tol=None, r0=None):
    """Damped Newton (``newton_step``; no unrolled gradients). ``tol`` None: exactly ``iters``
    iterations (fori_loop). ``tol`` given: at most ``iters`` iterations, stopping as soon as
    max|fun(u)| <= tol (lax.while_loop: zero iterations from a converged u0). ``r0``: fun(u0) if known."""
    if tol is None:
        return jax.lax.fori_loop(0, iters, lambda _, u: newton_step(fun, u, fun(u))[0], u0)

    def more(carry):
        i, _, r = carry
        return (i < iters) & ~(jnp.max(jnp.abs(r)) <= tol)

    def body(carry):
        i, u, r = carry
        return (i + 1, *newton_step(fun, u, r))

    return jax.lax.while_loop(more, body, (jnp.asarray(0), u0, fun(u0) if r0 is None else r0))[1]


def _warm_solve(fun, u0, iters, tol):
    """Solve fun(u) = 0 from a guess u0 near the root (a warm start): chord iterations
    u <- u - J(u0)^-1 fun(u) with the Jacobian at u0, factorised once (one forward-mode Jacobian and one LU
    for the whole phase, then a residual and two triangular solves per iteration), while each lowers max|r|
    at least 1/_CHORD_GAIN = 4 times, at most _N_CHORD of them; a step that lowers max|r| less is still
    taken, one that does not lower it, or that lies more than _CHORD_REACH (relative, per unknown) from u0,
    is not (the chord only refines a guess near its root). Then the damped Newton iterations of
    ``_newton_solve`` (at most ``iters``) from where the chord stopped: none once max|r| <= tol. The chord
    contracts by about |J(u0)^-1 (J(u) - J(u0))| ~ |u - u0| per iteration, so a guess within the reach
    reaches tol = 1e-12 in 2-8 chord iterations where damped Newton needs 2-4 Jacobians (in a DUTSES run
    9 in 10 of the stages' solves, docs/design.md 3.4.4); a guess the chord cannot improve costs one
    Jacobian, one LU and one residual more than Newton alone, a converged guess one Jacobian and one LU.
    The root and its derivatives (custom_root, implicit function theorem at the root) do not depend on the
    path.
    Checked by tests/test_seals_stern_bag.py::test_warm_solve_chord_alone_reaches_the_cold_root and
    ::test_warm_solve_hands_a_stalled_chord_to_newton."""
    r0 = fun(u0)
    # (also from a converged guess: a lax.cond skipping it costs the unconverged stage solves more than it
    # saves at the step ends' converged ones, docs/design.md 3.4.4)
    lu = jax.scipy.linalg.lu_factor(jax.jacfwd(fun)(u0))

    def more(carry):
        i, _, r, going = carry
        return going & (i < _N_CHORD) & ~(jnp.max(jnp.abs(r)) <= tol)

    def body(carry):
        i, u, r, _ = carry
        u_new = _keep_tensions(u - jax.scipy.linalg.lu_solve(lu, r))
        r_new = fun(u_new)
        size, size_new = jnp.max(jnp.abs(r)), jnp.max(jnp.abs(r_new))
        # a refinement near the guess only: a chord that wanders off (a Jacobian near singular, as at a fold
        # of the bag's shape) could land on another shape; the damped Newton iterations decide there
        near = jnp.max(jnp.abs(u_new - u0) / (1.0 + jnp.abs(u0))) <= _CHORD_REACH
        better = (size_new < size) & near  # False for a non-finite step
        return (i + 1, jnp.where(better, u_new, u), jnp.where(better, r_new, r),
                better & (size_new <= _CHORD_GAIN * size))

    _, u, r, _ = jax.lax.while_loop(more, body, (jnp.asarray(0), u0, r0, jnp.asarray(True)))
    return _newton_solve(fun, u, iters, tol, r)


def _tangent_solve(g, y):
    return jnp.linalg.solve(jax.jacfwd(g)(y), y)


def solve_parameters(seal, heave, pitch, p_c, p_s, water_height, water_slope):
    f64 = lambda v: jnp.asarray(v, dtype=jnp.float64)  # noqa: E731
    heave, pitch, p_c, p_s, h, slope = map(f64, (heave, pitch, p_c, p_s, water_height, water_slope))
    a = body_to_earth(seal.x_front, seal.z_front, heave, pitch)
    c = body_to_earth(seal.x_aft, seal.z_aft, heave, pitch)
    w = body_to_earth(seal.x_web, seal.z_web, heave, pitch)
    lf, la, lw = map(f64, (seal.length_front, seal.length_aft, seal.length_web))
    pr = jnp.maximum(jnp.maximum(jnp.abs(p_s), jnp.abs(p_c)), 1.0)
    return _Params(a=a, c=c, w=w, lf=lf, la=la, lw=lw, dpf=p_s - p_c + _DP_BIAS * pr, dpa=p_s, h=h, slope=slope,
                   xref=f64(seal.x_front), ls=lf + la, pr=pr)


def _continuation_guess(prm: _Params):
    """Initial guess by continuation in the water height (no derivatives flow through it).

    The geometric guess (``_initial_guess``) is made for a water line lowered until the guessed free
    shape clears it by 0.1 (length_front + length_aft); Newton converges there (free hanging bag).
    The water line is then raised back to its true height in ``_N_STAGES`` equal stages of
    ``_N_STAGE_ITERS`` Newton iterations each, which follows the contact branch from lift-off. The
    final, differentiated solve (custom_root) starts from the result.
    """
    u_true = _initial_guess(prm)
    g = _geometry(u_true, prm)
    hlow = jnp.minimum(_height(g["t1"], prm), _height(g["j"], prm))
    drop = jnp.maximum(0.1 * prm.ls - hlow, 0.0)
    prm0 = prm._replace(h=prm.h - drop)
    u = _newton_solve(lambda v: bag_residual(v, prm0, False), _initial_guess(prm0), _N_NEWTON)

    def stage(i, u):
        prm_i = prm._replace(h=prm.h - drop * (1.0 - i / _N_STAGES))
        return _newton_solve(lambda v: bag_residual(v, prm_i, False), u, _N_STAGE_ITERS)

    return jax.lax.fori_loop(1, _N_STAGES + 1, stage, u)


def _solve(prm: _Params, guess=None, iterations=None):
    """Newton solve of the bag unknowns; from the continuation guess, or warm-started from `guess`
    (scaled unknowns of a nearby solved state, e.g. the calm-water equilibrium) by ``_warm_solve``, with at
    most `iterations` (default _N_NEWTON_WARM) damped Newton iterations after its chord phase. Either way the
    derivatives come from the implicit function theorem (custom_root), so no derivative flows through the
    guess."""
    if guess is None:
        u0 = jax.lax.stop_gradient(_continuation_guess(prm))
        solve = _newton_solve
    else:
        u0 = jax.lax.stop_gradient(jnp.asarray(guess, dtype=jnp.float64))
        n = _N_NEWTON_WARM if iterations is None else int(iterations)
        solve = lambda f, u: _warm_solve(f, u, n, _WARM_TOL)  # noqa: E731
    return jax.lax.custom_root(lambda u: bag_residual(u, prm), u0, solve, _tangent_solve)


def _polygon_area(pts):
    """Shoelace signed area (counter-clockwise positive) of a closed polygon of (x, z) points."""
    s = 0.0
    for (x0, z0), (x1, z1) in zip(pts, pts[1:] + pts[:1]):
        s = s + x0 * z1 - x1 * z0
    return 0.5 * s


def stern_bag_response(
    seal: SternBagSeal,
    heave: ArrayLike,
    pitch: ArrayLike,
    p_c: ArrayLike,
    p_s: ArrayLike,
    water_height: ArrayLike,
    water_slope: ArrayLike,
    beam: ArrayLike,
    guess=None,
    iterations: int | None = None,
) -> SternBagResponse:
    """Solve the stern bag shape and return its gap, volume and forces (docs/design.md 3.4; paper 2.5).

    Args:
        seal: bag geometry (body frame).
        heave: eta3 [m], up +. pitch: eta5 [rad], bow down +.
        p_c: cushion excess pressure [Pa] (outside of the front span).
        p_s: bag excess pressure [Pa] (> 0; inside of both spans).
        water_height: mean water height at the seal [m] (earth z of the water line at x = x_front).
        water_slope: mean water slope dz_w/dx at the seal [-].
        beam: cushion beam [m] (the bag spans it).
        guess: optional ``solution`` of a nearby state (N_UNKNOWNS,): skips the continuation and runs a short
            warm-started Newton solve (much cheaper; used inside time integrations).
        iterations: most Newton iterations from ``guess`` (static; default 10); the solve stops as soon as
            max|residual| <= 1e-12 (none at all from a converged guess). A guess that tracks the solution
            along a trajectory (jaxses.simulate carries it as extra ODE states) needs 0-2, at most 6.

    Returns:
        SternBagResponse; ``converged`` flags a failed solve (do not trust the outputs then).

    Closed forms (given the solved state): volume = beam [area of the polygon A, T_f1, J, T1, T2, C,
    W + circular segments (phi - sin phi)/(2 kappa^2) of the front arc and of the two aft arc pieces];
    connection forces: T_f t_f(A) at A, -T_a t_a(C) at C, T_w (J - W)/|J - W| at W, times beam;
    hull pressure on a segment P -> Q of the loop C -> W -> A: p_s (-(Q - P)_z, (Q - P)_x) beam at
    its midpoint (pressure pushes the hull away from the bag).
    """
    as64 = lambda v: jnp.asarray(v, dtype=jnp.float64)  # noqa: E731
    seal = jax.tree.map(as64, seal)
    return _response_jit(seal, *map(as64, (heave, pitch, p_c, p_s, water_height, water_slope, beam)), guess,
                         iterations)


@functools.partial(jax.jit, static_argnames=("iterations",))
def _response_jit(seal, heave, pitch, p_c, p_s, water_height, water_slope, beam, guess=None, iterations=None):
    """Jitted body of :func:`stern_bag_response` (all inputs float64 arrays)."""
    prm = solve_parameters(seal, heave, pitch, p_c, p_s, water_height, water_slope)
    u = _solve(prm, guess, iterations)
    res = jnp.max(jnp.abs(bag_residual(u, prm)))
    g = _geometry(u, prm)
    a, c, w, j = prm.a, prm.c, prm.w, g["j"]
    kf, ka, tf, ta, tw, l, lff = g["kf"], g["ka"], g["tf"], g["ta"], g["tw"], g["l"], g["lff"]
    lfr, lr, s1 = g["lfr"], g["lr"], g["s1"]
    t1, t2, tf1, tf3, tf4, sf = g["t1"], g["t2"], g["tf1"], g["tf3"], g["tf4"], g["sf"]

    # Volume: the region is on the right of A -> T_f3 -> T_f4 -> J -> T1 -> T2 -> C -> W -> A
    # (clockwise); T_f3 -> T_f4 is the front flat (T_f4 = J when it straddles J), T1 -> T2 the aft one.
    seg_front = _segment_area(sf, kf) + _segment_area(lfr - sf, kf)
    area = -_polygon_area([a, tf3, tf4, j, t1, t2, c, w])
    area = area + seg_front + _segment_area(s1, ka) + _segment_area(lr - s1, ka)
    # Cushion area between the front span (arcs and flat) and the vertical through A, closed at z_J
    # (with a front contact forward of J the pocket under J is taken as cushion air, module docstring).
    p_corner = (a[0], j[1])
    cushion_area = seg_front - _polygon_area([a, tf3, tf4, j, p_corner])

    # Connection forces on the vessel (per unit beam first).
    tfa = _rot(g["ef"], 0.5 * kf * lfr)  # front tangent at A
    tac = _rot(g["ea"], -0.5 * ka * lr)  # aft tangent at C
    forces = [
        (a, (tf * tfa[0], tf * tfa[1])),
        (c, (-ta * tac[0], -ta * tac[1])),
        (w, (-tw * g["uw"][0], -tw * g["uw"][1])),
    ]
    fxc = sum(f[0] for _, f in forces) * beam
    fzc = sum(f[1] for _, f in forces) * beam
    myc = sum(p[1] * f[0] - p[0] * f[1] for p, f in forces) * beam
    # p_s on the hull boundary C -> W -> A.
    fxh = fzh = myh = 0.0
    p_s64 = jnp.asarray(p_s, dtype=jnp.float64)
    for p, q in ((c, w), (w, a)):
        fx = -p_s64 * (q[1] - p[1]) * beam
        fz = p_s64 * (q[0] - p[0]) * beam
        xm, zm = 0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])
        fxh, fzh, myh = fxh + fx, fzh + fz, myh + zm * fx - xm * fz

    # Clearance: min height over the membrane (front arc, aft arc); in contact the (negative)
    # sagitta -kappa_a l^2 / 8 of the contact chord (see SternBagResponse.clearance).
    # Lowest point of the front span: the stationary point of the reduced arc or one of its ends (A,
    # T_f1); the flat and the shift along the water line do not change heights above it.
    h_front = jnp.minimum(g["h_front_low"], jnp.minimum(_height(a, prm), _height(tf1, prm)))
    h_aft = jnp.minimum(_height(t1, prm), jnp.minimum(_height(j, prm), _height(c, prm)))
    h_min = jnp.minimum(h_front, h_aft)
    l_total = l + lff
    clearance = h_min - 0.125 * ka * l_total**2

    # Valid only inside the model (module docstring): the contact not reaching C or A, a non-negative
    # aft flat, no penetration of the water by the front arc or the junction (this also excludes
    # contact over J with a concave front span, which would approach the water from below).
    tol = 1e-6 * prm.ls
    in_contact = l_total > 0
    checks = [  # (state is outside the model, STATUS code); the first that fails is reported
        (~(_height(a, prm) > -tol), 4),  # known from the inputs alone, whatever the solve did
        (~((res < 1e-9) & jnp.isfinite(res)), 1),
        (~((tf > 0) & (ta > 0)), 2),
        (in_contact & ~(lr - s1 > tol), 3),
        ((in_contact & ~(lfr > tol)) | ((lff > 0) & ~(sf > tol)), 4),
        (in_contact & ~(l > -tol), 5),
        (~(jnp.minimum(h_front, _height(j, prm)) > -tol), 6),
        ((lff > 0) & g["taut"] & ~(lfr - sf > tol), 7),
    ]
    status = jnp.int32(0)
    for bad, code in reversed(checks):
        status = jnp.where(bad, jnp.int32(code), status)
    converged = status == 0
    return SternBagResponse(
        clearance=clearance, contact_length=l_total, contact_length_front=lff, volume=area * beam,
        cushion_area=cushion_area,
        Fx_connection=fxc, Fz_connection=fzc, My_connection=myc,
        Fx=fxc + fxh, Fz=fzc + fzh, My=myc + myh,
        tension_front=tf, tension_aft=ta, tension_web=tw, kappa_front=kf, kappa_aft=ka,
        x_J=j[0], z_J=j[1], x_A=a[0], z_A=a[1], x_C=c[0], z_C=c[1], x_W=w[0], z_W=w[1],
        s_bottom=s1, s_front=sf, water_height=prm.h, water_slope=prm.slope, x_ref=prm.xref,
        residual=res, converged=converged, status=status, solution=u,
    )


def stern_bag_shape(seal: SternBagSeal, response_or_inputs, n: int = 200):
    """Membrane and web points for plotting and checks (earth frame) [m].

    Args:
        seal: the geometry (used to re-solve when inputs are given).
        response_or_inputs: a SternBagResponse, or a tuple
            (heave, pitch, p_c, p_s, water_height, water_slope, beam) passed to stern_bag_response.
        n: points per arc piece (static).

    Returns:
        dict of arrays: ``membrane`` [4n, 2] from A through J, the contact flats and C
        (front arc pieces 1 and 2, aft arc pieces 1 and 2, n points each; the front flat T_f3 -> T_f4
        and the aft flat T1 -> T2 are the polyline's segments between them); ``web`` [2, 2] from W to
        J; ``front``, ``front2``, ``aft1``, ``aft2`` the arc pieces (``front`` ends at the front flat's
        start T_f3, ``front2`` runs from its end T_f4 to J: with no front flat both meet at a point, and
        with a flat straddling J ``front2`` is the single point J); ``hull`` [3, 2] the points C, W, A
        closing the bag.
    """
    r = response_or_inputs
    if not isinstance(r, SternBagResponse):
        r = stern_bag_response(seal, *r)
    lf = jnp.asarray(seal.length_front, dtype=jnp.float64)
    la = jnp.asarray(seal.length_aft, dtype=jnp.float64)
    nrm = jnp.sqrt(1.0 + r.water_slope**2)
    e_w = (1.0 / nrm, r.water_slope / nrm)
    a, c, j = (r.x_A, r.z_A), (r.x_C, r.z_C), (r.x_J, r.z_J)
    lff = r.contact_length_front
    l = r.contact_length - lff
    lr = la - l
    lfr = lf - lff
    tf1 = (j[0] + lff * e_w[0], j[1] + lff * e_w[1])
    vf = (tf1[0] - a[0], tf1[1] - a[1])
    ef = (vf[0] / _norm(vf), vf[1] / _norm(vf))
    cp = (c[0] + l * e_w[0], c[1] + l * e_w[1])
    va = (cp[0] - j[0], cp[1] - j[1])
    ea = (va[0] / _norm(va), va[1] / _norm(va))
    t = jnp.linspace(0.0, 1.0, n)

    def arc(p0, e, length, kappa, s):
        x, z = _arc_point(p0, e, length, kappa, s)
        return jnp.stack([x, z], -1)

    front = arc(a, ef, lfr, r.kappa_front, t * r.s_front)
    front2 = arc(a, ef, lfr, r.kappa_front, r.s_front + t * (lfr - r.s_front)) - lff * jnp.stack(e_w)
    aft1 = arc(j, ea, lr, r.kappa_aft, t * r.s_bottom)
    s2 = r.s_bottom + t * (lr - r.s_bottom)
    aft2 = arc(j, ea, lr, r.kappa_aft, s2) - l * jnp.stack(e_w)
    membrane = jnp.concatenate([front, front2, aft1, aft2], 0)
    web = jnp.stack([jnp.stack([r.x_W, r.z_W]), jnp.stack(j)])
    hull = jnp.stack([jnp.stack(c), jnp.stack([r.x_W, r.z_W]), jnp.stack(a)])
    return dict(membrane=membrane, web=web, front=front, front2=front2, aft1=aft1, aft2=aft2, hull=hull)
