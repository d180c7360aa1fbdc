"""Tests of the bag stern seal (docs/design.md 3.4, paper section 2.5, Moulijn 1997 bag model)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxses.seals import (
    STATUS_MESSAGES,
    SternBagResponse,
    SternBagSeal,
    stern_bag_response,
    stern_bag_shape,
    wet_deck_height,
)

# DUTSES-like model scale: wet deck 0.05 m above calm water, beam 0.525 m, p_c 300 Pa, p_s 306 Pa.
MODEL = dict(x_front=-1.5, z_front=0.05, x_aft=-1.62, z_aft=0.03, x_web=-1.60, z_web=0.05,
             length_front=0.062, length_aft=0.097, length_web=0.0427)
MODEL_BEAM, MODEL_PC, MODEL_PS = 0.525, 300.0, 306.0
# HYDROSES-like full scale: beam 26 m, wet deck 3 m, bag ~4 m deep, p_c 11110 Pa, p_s 1.03 p_c.
FULL = dict(x_front=-30.0, z_front=3.0, x_aft=-37.0, z_aft=4.0, x_web=-36.0, z_web=4.0,
            length_front=3.1, length_aft=9.0, length_web=3.5)
FULL_BEAM, FULL_PC, FULL_PS = 26.0, 11110.0, 1.03 * 11110.0
# The shipped HYDROSES bag, and a state from a free run (kA 0.05, omega 0.371 rad/s, t 4.7 s) where
# p_s - p_c = 4.6 kPa bulges the front span down onto the water forward of J while the taut web holds
# J clear of it (front contact forward of J, a pocket under J): POCKET_HEAVE is 2 cm below the run's.
HULL = dict(FULL, x_front=-70.0, x_aft=-77.0, x_web=-76.0, length_aft=9.015495776)
POCKET = dict(pitch=-3.59140744e-03, p_c=9787.70818, p_s=14410.1150, h=-2.38060513, s=-3.71371710e-02,
              beam=FULL_BEAM)
POCKET_HEAVE = -4.27287722 - 0.02


def _model(**kw):
    return SternBagSeal(**{**MODEL, **kw})


def _solve(seal, heave=0.0, pitch=0.0, p_c=MODEL_PC, p_s=MODEL_PS, h=0.0, s=0.0, beam=MODEL_BEAM):
    return stern_bag_response(seal, heave, pitch, p_c, p_s, h, s, beam)


# Cases: (name, seal, inputs) covering lift-off, contact, concave front span, pitch and wave slope.
CASES = {
    "model_clear": (MODEL, dict(heave=0.004)),
    "model_contact": (MODEL, dict(heave=-0.01)),
    "model_deep_contact": (MODEL, dict(heave=-0.025, pitch=0.005, h=0.002, s=0.05)),
    "model_concave": (MODEL, dict(heave=-0.005, p_c=360.0, s=-0.08)),
    "model_pc_zero": (MODEL, dict(heave=0.0, p_c=0.0)),
    "full_design": (FULL, dict(p_c=FULL_PC, p_s=FULL_PS, beam=FULL_BEAM)),
    "full_down": (FULL, dict(heave=-2.0, p_c=FULL_PC, p_s=FULL_PS, beam=FULL_BEAM)),
    "full_up": (FULL, dict(heave=2.0, pitch=0.01, p_c=1.1 * FULL_PC, p_s=FULL_PS, beam=FULL_BEAM)),
    # The contact straddles the web junction (slack web, flat on both spans).
    "full_straddle": (FULL, dict(heave=-2.9, p_c=FULL_PC, p_s=FULL_PS, beam=FULL_BEAM)),
    "full_straddle_pitch": (FULL, dict(heave=-2.0, pitch=-0.03, h=0.05, s=0.01, p_c=0.9 * FULL_PC,
                                       p_s=FULL_PS, beam=FULL_BEAM)),
    # The front span touches the water forward of J, the web taut (a pocket under J).
    "hull_pocket": (HULL, dict(heave=POCKET_HEAVE, **POCKET)),
}


def _flats(r, sh):
    """The two flat pieces on the water: front (T_f3 -> T_f4; T_f4 = J when it straddles J) and aft
    (T1 -> T2), as (2, 2) arrays."""
    front, front2, aft1, aft2 = (np.asarray(sh[k]) for k in ("front", "front2", "aft1", "aft2"))
    return np.stack([front[-1], front2[0]]), np.stack([aft1[-1], aft2[0]])


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    geom, kw = CASES[request.param]
    seal = SternBagSeal(**geom)
    kw = {"heave": 0.0, "pitch": 0.0, "p_c": MODEL_PC, "p_s": MODEL_PS, "h": 0.0, "s": 0.0,
          "beam": MODEL_BEAM, **kw}
    r = _solve(seal, **kw)
    shape = stern_bag_shape(seal, r, n=4001)
    return request.param, seal, kw, r, shape


def _height(p, r):
    return p[..., 1] - (r.water_height + r.water_slope * (p[..., 0] - r.x_ref))


def test_converged(case):
    name, seal, kw, r, _ = case
    assert bool(r.converged), (name, float(r.residual))
    assert float(r.residual) < 1e-12
    assert float(r.tension_front) > 0 and float(r.tension_aft) > 0 and float(r.tension_web) >= 0


def test_warm_solve_stops_when_converged_and_matches_the_cold_solve(case):
    """A warm-started solve (guess=, as inside a time integration) runs Newton only while
    max|residual| > 1e-12: from a converged solution it takes no step (returns the guess itself), and
    from the solution of a nearby state it converges to the cold solve's answer."""
    name, seal, kw, r, _ = case
    args = (kw["heave"], kw["pitch"], kw["p_c"], kw["p_s"], kw["h"], kw["s"], kw["beam"])
    same = stern_bag_response(seal, *args, guess=r.solution, iterations=6)
    assert np.array_equal(np.asarray(same.solution), np.asarray(r.solution)), name
    near = _solve(seal, **{**kw, "heave": kw["heave"] + 1e-3 * (seal.length_front + seal.length_aft),
                           "p_c": kw["p_c"] * 1.001})
    warm = stern_bag_response(seal, *args, guess=near.solution, iterations=6)
    assert bool(warm.converged) and float(warm.residual) <= 1e-12, (name, float(warm.residual))
    ls = seal.length_front + seal.length_aft
    force = kw["p_s"] * ls * kw["beam"]
    scales = {"volume": ls**2 * kw["beam"], "Fz": force, "My": force * ls, "clearance": ls, "cushion_area": ls**2}
    for f, sc in scales.items():
        a, b = float(getattr(warm, f)), float(getattr(r, f))
        assert abs(a - b) <= 1e-10 * sc, (name, f, a, b)


def test_warm_solve_chord_alone_reaches_the_cold_root(case):
    """The warm start's chord phase (jaxses.seals.stern_bag._warm_solve, on the guess's Jacobian) converges on
    its own from a nearby state's solution (1e-5 off in heave and p_c; no damped Newton iteration allowed:
    iterations=0) to the cold solve's root, as the simulator's warm starts do at the stages of a step."""
    name, seal, kw, r, _ = case
    args = (kw["heave"], kw["pitch"], kw["p_c"], kw["p_s"], kw["h"], kw["s"], kw["beam"])
    ls = seal.length_front + seal.length_aft
    near = _solve(seal, **{**kw, "heave": kw["heave"] + 1e-5 * ls, "p_c": kw["p_c"] * (1 + 1e-5)})
    chord = stern_bag_response(seal, *args, guess=near.solution, iterations=0)
    assert float(near.residual) < 1e-12
    assert float(chord.residual) <= 1e-12, (name, float(chord.residual))
    np.testing.assert_allclose(np.asarray(chord.solution), np.asarray(r.solution), atol=1e-10, err_msg=name)


def test_warm_solve_hands_a_stalled_chord_to_newton():
    """From a guess the chord cannot bring to the root (HYDROSES-like bag in deep contact, the guess the
    solution at a heave 20 % of the bag's length higher: max|residual| 0.16 after the chord alone), the damped
    Newton iterations after it reach the cold solve's root."""
    geom, kw = CASES["full_down"]
    seal = SternBagSeal(**geom)
    kw = {"pitch": 0.0, "h": 0.0, "s": 0.0, **kw}
    args = (kw["heave"], kw["pitch"], kw["p_c"], kw["p_s"], kw["h"], kw["s"], kw["beam"])
    cold = _solve(seal, **kw)
    far = _solve(seal, **{**kw, "heave": kw["heave"] + 0.2 * (seal.length_front + seal.length_aft)})
    assert bool(cold.converged) and bool(far.converged)
    alone = stern_bag_response(seal, *args, guess=far.solution, iterations=0)
    assert float(alone.residual) > 1e-3
    warm = stern_bag_response(seal, *args, guess=far.solution, iterations=10)
    assert bool(warm.converged) and float(warm.residual) <= 1e-12, float(warm.residual)
    np.testing.assert_allclose(np.asarray(warm.solution), np.asarray(cold.solution), atol=1e-9)


def test_whole_membrane_force_and_moment_balance(case):
    """Connection reactions + pressures integrated over the sampled arcs + water reaction = 0."""
    name, seal, kw, r, sh = case
    beam, p_c, p_s = kw["beam"], kw["p_c"], kw["p_s"]

    def pressure_load(pts, dp):
        # Exact integral of a uniform jump dp over the polyline (outward = left of traversal).
        d = np.diff(pts, axis=0)
        mid = 0.5 * (pts[1:] + pts[:-1])
        fx, fz = -dp * d[:, 1], dp * d[:, 0]
        return np.array([fx.sum(), fz.sum(), (mid[:, 1] * fx - mid[:, 0] * fz).sum()]) * beam

    front, front2 = np.asarray(sh["front"]), np.asarray(sh["front2"])
    aft1, aft2 = np.asarray(sh["aft1"]), np.asarray(sh["aft2"])
    load = (pressure_load(front, p_s - p_c) + pressure_load(front2, p_s - p_c) + pressure_load(aft1, p_s)
            + pressure_load(aft2, p_s))
    # On the flats: p_s inside, plus the water reaction p_s (normal, upward): net 0, but write both
    # to test the contact geometry (the flats must lie on the water line).
    for flat in _flats(r, sh):
        load += pressure_load(flat, p_s) + pressure_load(flat[::-1], p_s)
    conn = np.array([float(r.Fx_connection), float(r.Fz_connection), float(r.My_connection)])
    total = load - conn  # the vessel acts on the membrane with -conn
    scale = p_s * beam * (seal.length_front + seal.length_aft)
    arm = abs(float(r.x_A)) + abs(float(r.z_A)) + seal.length_front + seal.length_aft
    assert abs(total[0]) < 1e-8 * scale and abs(total[1]) < 1e-8 * scale, (name, total)
    assert abs(total[2]) < 1e-8 * scale * arm, (name, total)


def test_total_force_is_outside_pressure_plus_water(case):
    """Fx, Fz, My (connection + p_s on the hull A-W-C) == outside pressures on the bag + water."""
    name, seal, kw, r, sh = case
    beam, p_c, p_s = kw["beam"], kw["p_c"], kw["p_s"]
    front, front2 = np.asarray(sh["front"]), np.asarray(sh["front2"])

    def load(pts, p_out):  # outside pressure pushes toward the bag (right of traversal)
        d = np.diff(pts, axis=0)
        mid = 0.5 * (pts[1:] + pts[:-1])
        fx, fz = p_out * d[:, 1], -p_out * d[:, 0]
        return np.array([fx.sum(), fz.sum(), (mid[:, 1] * fx - mid[:, 0] * fz).sum()]) * beam

    flat_front, flat_aft = _flats(r, sh)
    expected = load(front, p_c) + load(front2, p_c) + load(flat_front, p_s) + load(flat_aft, p_s)
    got = np.array([float(r.Fx), float(r.Fz), float(r.My)])
    scale = p_s * beam * (seal.length_front + seal.length_aft)
    arm = abs(float(r.x_A)) + abs(float(r.z_A)) + seal.length_front + seal.length_aft
    np.testing.assert_allclose(got[:2], expected[:2], rtol=0, atol=1e-8 * scale)
    np.testing.assert_allclose(got[2], expected[2], rtol=0, atol=1e-8 * scale * arm)


def _polyline_length(pts):
    return np.sum(np.hypot(*np.diff(pts, axis=0).T))


def _richardson_length(seal, r, piece):
    # Polyline length converges as O(h^2): extrapolate from n and 2n - 1 points.
    l1 = _polyline_length(np.asarray(stern_bag_shape(seal, r, n=2001)[piece]))
    l2 = _polyline_length(np.asarray(stern_bag_shape(seal, r, n=4001)[piece]))
    return (4 * l2 - l1) / 3


def test_arc_lengths_equal_given_lengths(case):
    name, seal, kw, r, sh = case
    l_front = float(r.contact_length_front)
    lf = _richardson_length(seal, r, "front") + _richardson_length(seal, r, "front2") + l_front
    la = (_richardson_length(seal, r, "aft1") + float(r.contact_length) - l_front
          + _richardson_length(seal, r, "aft2"))
    assert abs(lf - seal.length_front) < 1e-10 * seal.length_front, (name, lf)
    assert abs(la - seal.length_aft) < 1e-10 * seal.length_aft, (name, la)
    # The pieces join: the front flat (length l_f, on the water) joins front and front2, front2 ends
    # at J, aft1 starts at J, aft2 ends at C.
    front, front2, aft1, aft2 = (np.asarray(sh[k]) for k in ("front", "front2", "aft1", "aft2"))
    j = np.array([float(r.x_J), float(r.z_J)])
    np.testing.assert_allclose(front[0], [float(r.x_A), float(r.z_A)], atol=1e-12 * seal.length_aft)
    assert np.hypot(*(front[-1] - front2[0])) == pytest.approx(l_front, abs=1e-12 * seal.length_aft)
    np.testing.assert_allclose(front2[-1], j, atol=1e-12 * seal.length_aft)
    np.testing.assert_allclose(aft1[0], j, atol=1e-12 * seal.length_aft)
    np.testing.assert_allclose(aft2[-1], [float(r.x_C), float(r.z_C)], atol=1e-12 * seal.length_aft)
    # Web: taut at its length, or slack with zero tension.
    dw = np.hypot(float(r.x_J - r.x_W), float(r.z_J - r.z_W))
    if float(r.tension_web) > 1e-9 * float(r.tension_aft):
        assert abs(dw - seal.length_web) < 1e-10 * seal.length_web
    else:
        assert dw <= seal.length_web * (1 + 1e-10)


def test_volume_closed_form_vs_shoelace(case):
    name, seal, kw, r, sh = case
    mem = np.asarray(sh["membrane"])
    poly = np.concatenate([mem, np.asarray(sh["hull"])[1:2]], 0)  # A ... C, W (closes to A)
    x, z = poly[:, 0], poly[:, 1]
    area = -0.5 * np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z)  # clockwise loop
    assert float(r.volume) == pytest.approx(area * kw["beam"], rel=1e-6), name
    # Cushion area: between the front span and the vertical through A, closed at z_J.
    front = np.concatenate([np.asarray(sh["front"]), np.asarray(sh["front2"])], 0)
    loop = np.concatenate([front, [[float(r.x_J), float(r.z_J)], [float(r.x_A), float(r.z_J)]]], 0)
    x, z = loop[:, 0], loop[:, 1]
    ca = -0.5 * np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z)
    scale = seal.length_front**2
    assert abs(float(r.cushion_area) - ca) < 1e-6 * scale, name


def test_contact_geometry_and_no_penetration(case):
    name, seal, kw, r, sh = case
    hgt = _height(np.asarray(sh["membrane"]), r)
    tol = 1e-10 * (seal.length_front + seal.length_aft)
    assert hgt.min() > -tol, (name, hgt.min())
    l = float(r.contact_length)
    if l > 0:
        # The flat lies on the water and the arcs join it tangentially (no kink at the water).
        aft1, aft2 = np.asarray(sh["aft1"]), np.asarray(sh["aft2"])
        assert abs(_height(aft1[-1], r)) < tol and abs(_height(aft2[0], r)) < tol
        t_in = aft1[-1] - aft1[-2]
        t_out = aft2[1] - aft2[0]
        e_w = -np.array([1.0, float(r.water_slope)]) / np.hypot(1.0, float(r.water_slope))
        # (aft1 has zero length when the contact straddles J: the front arc's tangent is checked below)
        for t in ((t_in, t_out) if float(r.s_bottom) > tol else (t_out,)):
            t = t / np.linalg.norm(t)
            assert abs(t[0] * e_w[1] - t[1] * e_w[0]) < 1e-3
        assert float(r.clearance) < 0
        if float(r.contact_length_front) > 0:
            # Front flat: it lies on the water and the front arc meets it tangentially.
            fl = _flats(r, sh)[0]
            assert abs(_height(fl[0], r)) < tol and abs(_height(fl[1], r)) < tol
            front, front2 = np.asarray(sh["front"]), np.asarray(sh["front2"])
            t = (front[-1] - front[-2]) / np.linalg.norm(front[-1] - front[-2])
            assert abs(t[0] * e_w[1] - t[1] * e_w[0]) < 1e-3
            dw = np.hypot(float(r.x_J - r.x_W), float(r.z_J - r.z_W))
            if float(r.tension_web) > 1e-9 * float(r.tension_aft):
                # Forward of J (taut web): the arc leaves the flat tangentially too, and J, held by
                # the web at its length, stays clear of the water (a pocket between the contacts).
                t = (front2[1] - front2[0]) / np.linalg.norm(front2[1] - front2[0])
                assert abs(t[0] * e_w[1] - t[1] * e_w[0]) < 1e-3
                assert _height(np.array([float(r.x_J), float(r.z_J)]), r) > tol
                assert abs(dw - seal.length_web) < 1e-10 * seal.length_web
            else:
                # Over J (slack web): the tension is continuous through J (no point load there).
                assert float(r.s_bottom) < tol
                assert float(r.tension_front) == pytest.approx(float(r.tension_aft), rel=1e-9)
    else:
        assert float(r.clearance) == pytest.approx(float(hgt.min()), abs=1e-9 * seal.length_aft)


def test_straight_front_span_when_ps_equals_pc():
    seal = _model()
    for heave in (0.004, -0.01):
        r = _solve(seal, heave=heave, p_c=306.0, p_s=306.0)
        assert bool(r.converged)
        # Straight up to the documented tie-break bias of 1e-10 p_ref on the front pressure jump.
        assert abs(float(r.kappa_front)) * seal.length_front < 1e-8
        chord = np.hypot(float(r.x_J - r.x_A), float(r.z_J - r.z_A))
        assert abs(chord - seal.length_front) < 1e-12
        sh = stern_bag_shape(seal, r, n=101)
        front = np.concatenate([np.asarray(sh["front"]), np.asarray(sh["front2"])], 0)
        d = front - front[0]
        e = d[-1] / np.linalg.norm(d[-1])
        assert np.max(np.abs(d[:, 0] * e[1] - d[:, 1] * e[0])) < 1e-9 * seal.length_front
    # Curvature changes sign smoothly through p_s == p_c.
    ks = [float(_solve(seal, heave=0.004, p_c=pc).kappa_front) for pc in (305.0, 306.0, 307.0)]
    assert ks[0] > 0 > ks[2] and abs(ks[1] - 0.5 * (ks[0] + ks[2])) < 1e-2 * abs(ks[0])


def test_analytic_single_arc_with_slack_web():
    """p_c = 0 and a slack web: one circular arc A -> C of length L_f + L_a, tension T = p_s R.

    Chord 1 m, length 1.6 m: sin(x)/x = 1/1.6 with x = kappa L / 2 (solved here by brentq-free
    bisection in numpy); J is the arc midpoint, depth R (1 - cos x) below the chord; area
    R^2 (2x - sin 2x) / 2; the total bag force vanishes (no outside pressure, no water).
    """
    seal = SternBagSeal(x_front=0.0, z_front=0.0, x_aft=-1.0, z_aft=0.0, x_web=-0.5, z_web=0.0,
                        length_front=0.8, length_aft=0.8, length_web=5.0)
    p_s, beam = 1000.0, 2.0
    r = stern_bag_response(seal, 0.0, 0.0, 0.0, p_s, -10.0, 0.0, beam)
    lo, hi = 0.0, np.pi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if np.sin(mid) / mid > 1 / 1.6 else (lo, mid)
    x = 0.5 * (lo + hi)
    radius = 1.6 / (2 * x)
    assert bool(r.converged) and abs(float(r.tension_web)) < 1e-12 * p_s * radius
    assert float(r.tension_front) == pytest.approx(p_s * radius, rel=1e-9)
    assert float(r.tension_aft) == pytest.approx(p_s * radius, rel=1e-9)
    assert float(r.x_J) == pytest.approx(-0.5, abs=1e-9)
    assert float(r.z_J) == pytest.approx(-radius * (1 - np.cos(x)), rel=1e-9)
    assert float(r.volume) == pytest.approx(beam * radius**2 * (2 * x - np.sin(2 * x)) / 2, rel=1e-9)
    assert float(r.Fz_connection) == pytest.approx(-p_s * 1.0 * beam, rel=1e-9)
    assert abs(float(r.Fx_connection)) < 1e-9 * p_s * beam
    assert abs(float(r.Fx)) < 1e-9 * p_s * beam and abs(float(r.Fz)) < 1e-9 * p_s * beam
    assert float(r.clearance) == pytest.approx(10.0 - radius * (1 - np.cos(x)), rel=1e-9)


def test_pitch_convention_bow_down_lifts_the_stern_bag():
    # eta5 > 0 (bow down) raises stern points by -x eta5: a clear bag's gap grows at d/d eta5 =
    # -x of its lowest point (rigid to first order); heave raises it one for one.
    seal = _model()
    r = _solve(seal, heave=0.004)
    bottom = np.asarray(stern_bag_shape(seal, r, n=2001)["membrane"])
    x_low = bottom[np.argmin(bottom[:, 1]), 0]
    dcl_dpitch = jax.grad(lambda p: _solve(seal, heave=0.004, pitch=p).clearance)(0.0)
    dcl_dheave = jax.grad(lambda h: _solve(seal, heave=h).clearance)(0.004)
    assert float(dcl_dpitch) == pytest.approx(-x_low, rel=2e-2)
    assert float(dcl_dheave) == pytest.approx(1.0, rel=1e-9)


def test_concave_front_span_when_pc_exceeds_ps():
    r = _solve(_model(), p_c=360.0)
    assert float(r.kappa_front) < 0


@pytest.mark.parametrize("geom,scale", [(MODEL, 1.0), (FULL, 60.0)])
def test_clearance_continuous_through_lift_off(geom, scale):
    seal = SternBagSeal(**geom)
    kw = (dict(p_c=MODEL_PC, p_s=MODEL_PS, beam=MODEL_BEAM) if scale == 1.0
          else dict(p_c=FULL_PC, p_s=FULL_PS, beam=FULL_BEAM))
    f = jax.jit(jax.vmap(lambda h: stern_bag_response(seal, h, 0.0, kw["p_c"], kw["p_s"], 0.0,
                                                      0.0, kw["beam"])))
    r0 = f(jnp.zeros(1))
    lift = -float(r0.clearance[0])  # heave at which the bag just touches (free shape is rigid)
    for step in (2e-5 * scale, 1e-5 * scale):
        heaves = lift + jnp.arange(-60, 61) * step
        r = f(heaves)
        assert bool(jnp.all(r.converged))
        cl = np.asarray(r.clearance)
        jumps = np.abs(np.diff(cl))
        assert jumps.max() <= 1.05 * step, (step, jumps.max())
        assert (cl[:55] < 0).all() and (cl[66:] > 0).all()
        assert np.all(np.diff(cl) > 0)  # monotone in heave
        assert np.asarray(r.contact_length)[66:].max() == 0.0


@pytest.mark.slow  # the convergence map of the documented operating range (23 s); the CASES stay in the default
# run, which was 924 s uncontended with this test, over the 15-minute line
def test_operating_range_converges():
    seal_m, seal_f = _model(), SternBagSeal(**FULL)
    hs = jnp.linspace(-0.025, 0.05, 16)
    pcs = jnp.linspace(0.0, 1.2 * MODEL_PS, 7)
    fm = jax.jit(jax.vmap(jax.vmap(lambda h, pc: stern_bag_response(
        seal_m, h, 0.0, pc, MODEL_PS, 0.0, 0.0, MODEL_BEAM).converged, (0, None)), (None, 0)))
    assert bool(jnp.all(fm(hs, pcs)))
    hs = jnp.linspace(-2.0, 2.0, 17)
    pcs = jnp.linspace(0.0, 1.2 * FULL_PS, 7)
    ff = jax.jit(jax.vmap(jax.vmap(lambda h, pc: stern_bag_response(
        seal_f, h, 0.0, pc, FULL_PS, 0.0, 0.0, FULL_BEAM).converged, (0, None)), (None, 0)))
    assert bool(jnp.all(ff(hs, pcs)))


@pytest.mark.parametrize("name", ["full_straddle", "full_straddle_pitch"])
def test_straddle_cases_straddle(name):
    """The straddle cases above are what they claim: flat on both sides of J, web slack."""
    geom, kw = CASES[name]
    r = _solve(SternBagSeal(**geom), **kw)
    assert float(r.contact_length_front) > 0.1
    assert float(r.contact_length) - float(r.contact_length_front) > 0.1
    assert float(r.tension_web) < 1e-9 * float(r.tension_aft)


def test_contact_over_the_junction_is_continuous():
    """Heave through the onset of contact over J (FULL, about -2.86 m): every state solves from
    scratch and volume, cushion area, forces and the contact lengths change without jumps; the front
    flat grows from zero (its onset is where the aft flat reaches J, s_bottom -> 0)."""
    seal = SternBagSeal(**FULL)
    f = jax.jit(jax.vmap(lambda h: stern_bag_response(seal, h, 0.0, FULL_PC, FULL_PS, 0.0, 0.0,
                                                      FULL_BEAM)))
    heaves = jnp.linspace(-2.80, -2.92, 121)
    r = f(heaves)
    assert bool(jnp.all(r.converged))
    lff = np.asarray(r.contact_length_front)
    onset = np.argmax(lff > 0)
    assert 10 < onset < 110 and np.all(lff[:onset] == 0) and np.all(np.diff(lff[onset:]) > 0)
    assert np.asarray(r.s_bottom)[onset - 1] < 2e-3 * seal.length_aft
    for q in ("volume", "cushion_area", "Fz", "My", "Fx", "contact_length"):
        v = np.asarray(getattr(r, q))
        d = np.abs(np.diff(v))
        # No jump: the largest step is within a few typical steps (a kink in slope is allowed).
        assert d.max() <= 5 * np.median(d) + 1e-12 * np.abs(v).max(), (q, d.max(), np.median(d))


def _no_jump(v):
    """True when no step of the sampled series v is an isolated outlier (a jump): each step is at
    most 1.5 times the larger of its neighbours (a kink, a change of slope, is allowed)."""
    d = np.abs(np.diff(v))
    return bool(np.all(d[1:-1] <= 1.5 * np.maximum(d[:-2], d[2:]) + 1e-12 * np.abs(v).max()))


def test_pocket_case_touches_forward_of_the_junction():
    """The hull_pocket case: a front flat forward of J (not at it), the web taut at its length and J
    clear of the water, above a pocket closed by the two flats."""
    r = _solve(SternBagSeal(**HULL), heave=POCKET_HEAVE, **POCKET)
    assert bool(r.converged)
    l_front = float(r.contact_length_front)
    assert l_front > 0.1 and float(r.contact_length) - l_front > 1.0
    assert float(HULL["length_front"]) - l_front - float(r.s_front) > 0.1  # arc piece between flat and J
    assert float(r.tension_web) > 0.1 * float(r.tension_aft)
    assert float(r.z_J - (r.water_height + r.water_slope * (r.x_J - r.x_ref))) > 1e-3


def test_front_contact_forward_of_the_junction_is_continuous():
    """Heave down through the onset of the front contact forward of J (the pocket), then through the
    web going slack (the pocket closes: the contact straddles J): every state solves from scratch,
    and volume, cushion area, forces and contact lengths change without jumps."""
    seal = SternBagSeal(**HULL)
    kw = POCKET
    f = jax.jit(jax.vmap(lambda h: stern_bag_response(seal, h, kw["pitch"], kw["p_c"], kw["p_s"], kw["h"],
                                                      kw["s"], kw["beam"])))
    r = f(POCKET_HEAVE + 0.04 + jnp.linspace(0.0, -0.14, 141))
    assert bool(jnp.all(r.converged)), np.asarray(r.status)
    lff, tw = np.asarray(r.contact_length_front), np.asarray(r.tension_web)
    pocket = (lff > 0) & (tw > 1e-9 * np.asarray(r.tension_aft))
    straddle = (lff > 0) & ~pocket
    # The three states occur in order: aft contact only, pocket, straddle.
    n0, n1 = int(np.sum(lff == 0)), int(np.sum(pocket))
    assert n0 > 10 and n1 > 10 and np.sum(straddle) > 10
    assert np.all(lff[:n0] == 0) and np.all(pocket[n0:n0 + n1]) and np.all(straddle[n0 + n1:])
    assert np.all(np.diff(lff[n0:]) > 0)
    for q in ("volume", "cushion_area", "Fz", "My", "Fx", "contact_length", "clearance", "tension_web"):
        assert _no_jump(np.asarray(getattr(r, q))), q


def test_warm_solves_cross_the_pocket_closure_within_the_simulators_cap():
    """Warm-started solves (as inside jaxses.simulate, at most Settings().bag_iterations = 16 Newton
    iterations) step through the pocket's onset and closure in 2 cm heave steps and converge every
    time. Near the closure the web tension and the pocket length vary as the square root of the
    distance to it and Newton's steps shrink: 6 iterations leave residuals of 3.2e-4 and 6.5e-4 here,
    10 leave 2.5e-6 at one step."""
    from jaxses.simulate import Settings

    seal, kw = SternBagSeal(**HULL), POCKET
    its = Settings().bag_iterations
    solve = jax.jit(lambda h, g: stern_bag_response(seal, h, kw["pitch"], kw["p_c"], kw["p_s"], kw["h"], kw["s"],
                                                    kw["beam"], guess=g, iterations=its))
    heaves = POCKET_HEAVE + 0.04 + np.linspace(0.0, -0.14, 8)
    r = _solve(seal, heave=heaves[0], **kw)
    seen = set()
    for h in heaves[1:]:
        r = solve(h, r.solution)
        assert bool(r.converged), (h, float(r.residual), int(r.status))
        seen.add((float(r.contact_length_front) > 0, float(r.tension_web) > 0))
    assert seen == {(False, True), (True, True), (True, False)}  # aft only, pocket, straddle


def test_states_outside_the_model_are_flagged():
    # Model scale: at heave -0.04 the aft attachment (z = 0.03) is below the water: not converged.
    r = _solve(_model(), heave=-0.04)
    assert not bool(r.converged) and int(r.status) > 0
    # A state inside the range is converged (control).
    assert bool(_solve(_model(), heave=-0.02).converged)
    full = SternBagSeal(**FULL)
    # The wet deck (A, z = 3 m) below the water: the flat would reach A (with contact over J at
    # p_c < p_s; with a concave front span, p_c > p_s, J stays clear up to there).
    for heave, p_c in ((-3.05, FULL_PC), (-3.05, 1.1 * FULL_PS)):
        r = _solve(full, heave=heave, p_c=p_c, p_s=FULL_PS, beam=FULL_BEAM)
        assert not bool(r.converged)
        assert "wet deck" in STATUS_MESSAGES[int(r.status)], (heave, p_c, int(r.status))
        # the wet deck's height the simulator reads at a failed solve: A 5 cm below the water
        assert float(wet_deck_height(r)) == pytest.approx(-0.05, abs=1e-9)
    ok = _solve(full, heave=-2.9, p_c=FULL_PC, p_s=FULL_PS, beam=FULL_BEAM)
    assert bool(ok.converged) and float(wet_deck_height(ok)) == pytest.approx(0.1, abs=1e-9)


FIELDS = list(MODEL)
INPUTS = ["p_c", "p_s", "heave"]


def _theta_out(theta, extra):
    """(clearance, volume, Fz) as a function of (seal fields, p_c, p_s, heave); extra = (pitch, h,
    s, beam)."""
    geom = dict(zip(FIELDS, theta[: len(FIELDS)]))
    p_c, p_s, heave = theta[len(FIELDS):]
    pitch, h, s, beam = extra
    r = stern_bag_response(SternBagSeal(**geom), heave, pitch, p_c, p_s, h, s, beam)
    return jnp.stack([r.clearance, r.volume, r.Fz])


_JAC = jax.jit(jax.jacrev(_theta_out))  # reverse mode through custom_root
_GRAD_FZ = jax.jit(jax.grad(lambda t, e: _theta_out(t, e)[2]))
_FV = jax.jit(jax.vmap(_theta_out, (0, None)))


@pytest.mark.parametrize("name", ["model_clear", "model_contact", "model_concave", "full_down", "full_straddle",
                                  "hull_pocket"])
def test_gradients_vs_central_differences(name):
    geom, kw = CASES[name]
    kw = {"p_c": MODEL_PC, "p_s": MODEL_PS, "beam": MODEL_BEAM, **kw}
    theta0 = jnp.asarray([geom[k] for k in FIELDS] + [kw["p_c"], kw["p_s"], kw.get("heave", 0.0)])
    extra = jnp.asarray([kw.get("pitch", 0.0), kw.get("h", 0.0), kw.get("s", 0.0), kw["beam"]])
    jac = np.asarray(_JAC(theta0, extra))
    grad_fz = np.asarray(_GRAD_FZ(theta0, extra))
    np.testing.assert_allclose(grad_fz, jac[2], rtol=1e-10, atol=1e-14 * np.abs(jac[2]).max())
    steps = np.abs(np.asarray(theta0)) * 1e-6 + 1e-9
    steps[len(FIELDS) + 2] = 1e-6 * (geom["length_aft"])  # heave
    eye = np.eye(len(steps)) * steps[:, None]
    fp, fm = np.asarray(_FV(theta0 + eye, extra)), np.asarray(_FV(theta0 - eye, extra))
    fd = ((fp - fm) / (2 * steps[:, None])).T  # [output, param]
    out0 = np.asarray(_theta_out(theta0, extra))
    names = FIELDS + INPUTS
    worst = 0.0
    for i in range(3):
        # Floor: 1e-3 of the natural sensitivity |f| / |theta| (smaller derivatives are noise).
        floor = 1e-3 * abs(out0[i]) / np.maximum(np.abs(np.asarray(theta0)), 1e-3)
        for k in range(len(names)):
            err = abs(jac[i, k] - fd[i, k]) / max(abs(fd[i, k]), abs(jac[i, k]), floor[k])
            worst = max(worst, err)
            assert err <= 1e-5, (name, ["clearance", "volume", "Fz"][i], names[k], jac[i, k],
                                 fd[i, k])
    print(f"{name}: worst relative gradient error {worst:.2e}")


def test_jit_and_vmap_equal_loop():
    """A check of the batching, not of the physics (that is in the tests above): the jitted, vmapped bag
    solve (a fori_loop continuation and a custom_root Newton solve per member) gives each member's eager
    solve to 1e-10, and a SternBagSeal whose fields are batched arrays goes through eqx.filter_vmap (its
    fields are traced leaves; its __check_init__ skips the per-member closure checks of batched arrays)
    with each member's own volume."""
    seal = _model()
    heaves = jnp.linspace(-0.02, 0.01, 5)
    pcs = jnp.linspace(250.0, 340.0, 5)
    f = jax.jit(lambda h, pc: stern_bag_response(seal, h, 0.003, pc, MODEL_PS, 0.001, 0.02,
                                                 MODEL_BEAM))
    batched = jax.vmap(f)(heaves, pcs)
    for i in range(5):
        single = stern_bag_response(seal, heaves[i], 0.003, pcs[i], MODEL_PS, 0.001, 0.02,
                                    MODEL_BEAM)
        for lb, ls in zip(jax.tree.leaves(batched), jax.tree.leaves(single)):
            np.testing.assert_allclose(lb[i], ls, rtol=1e-10, atol=1e-14)
    # vmap over a batch of seals (module fields as arrays).
    seals = SternBagSeal(**{k: jnp.full(3, v) for k, v in MODEL.items()})
    seals = eqx.tree_at(lambda s: s.length_aft, seals, jnp.array([0.095, 0.097, 0.099]))
    vol = eqx.filter_vmap(lambda s: stern_bag_response(s, 0.0, 0.0, MODEL_PC, MODEL_PS, 0.0, 0.0,
                                                       MODEL_BEAM).volume)(seals)
    for i, la in enumerate([0.095, 0.097, 0.099]):
        np.testing.assert_allclose(vol[i], _solve(_model(length_aft=la)).volume, rtol=1e-10)


def test_shape_from_inputs_equals_shape_from_response():
    seal = _model()
    inputs = (-0.01, 0.0, MODEL_PC, MODEL_PS, 0.0, 0.0, MODEL_BEAM)
    a = stern_bag_shape(seal, inputs, n=50)
    b = stern_bag_shape(seal, stern_bag_response(seal, *inputs), n=50)
    np.testing.assert_allclose(a["membrane"], b["membrane"], atol=1e-15)
    assert a["membrane"].shape == (200, 2)
    assert isinstance(stern_bag_response(seal, *inputs), SternBagResponse)


@pytest.mark.parametrize(
    "field,value",
    [("length_front", 0.0), ("length_aft", -0.1), ("length_web", np.nan), ("x_front", np.inf),
     ("length_aft", 0.05), ("length_web", 0.001), ("x_aft", -1.4), ("x_web", -1.5)],
)
def test_bad_geometry_raises_naming_field(field, value):
    kw = dict(MODEL)
    kw[field] = value
    if field == "x_web":
        kw["z_web"] = 0.05  # W == A
    with pytest.raises(ValueError, match=field):
        SternBagSeal(**kw)


# The shipped HYDROSES bag (hydroses.toml) and the bag's inputs (heave, pitch, p_c, p_s, water height and
# slope) in a free run at kA 0.05, omega 0.61 rad/s (default Settings) in its second encounter period: at
# s = 1.3875 and 1.3975 periods and at its stop (s = 1.3996, t = 5.91 s), the bag pressure far below the
# cushion's, the front span concave; RUN_SHAPES: the scaled bag unknowns the run carried at the first two.
# (At 0.6 rad/s such a run now stops at 1.8 s, where the bow ploughs into the wave: the states are kept as inputs.)
SHIPPED = dict(HULL, length_aft=12.6145957)
FOLD_PATH = [
    (-1.6057434716869183, 0.016217483657396274, 7450.6879270197205, 3946.8325121355506, 0.4696133299315206,
     0.010931656989525355),
    (-1.6070116865547477, 0.018589815590564135, 7863.914463980966, 4216.5193031824, 0.4643142710424195,
     0.007846514036579585),
    (-1.6073301919013416, 0.01909062159207255, 7957.284555110753, 4249.429599853096, 0.46256362441139176,
     0.007187071595819345),
]
RUN_SHAPES = [
    [-0.1603383917584899, 0.0380218648404295, -10.343484512734632, 9.601385086077297, 0.04546560086067141,
     0.0551719628768576, 0.06855987369253495, 0.22158828769962813, 0.0],
    [-0.15914723014602603, 0.047240580550109136, -10.135960479280198, 9.194030451446093, 0.04575927425667951,
     0.05831890674121231, 0.07915809726177224, 0.2054559995812948, 0.0],
]


def test_the_bag_has_two_shapes_and_the_run_s_shape_folds():
    """docs/design.md 3.4.4, Folds: at the same inputs the shape the run followed and the from-scratch shape
    both solve the bag equations (two shapes, J 0.9 m apart); the run's shape has its junction rising ever
    faster (0.32 m in the last 0.01 periods) and the smallest singular value of the residual's Jacobian on
    it falling, and at the run's stop it has no continuation (no warm solve converges, even with 100
    iterations) while the other shape still exists. The simulator reports that stop as STATUS_FOLD
    (tests/test_simulate.py::test_a_fold_of_the_bag_s_shape_is_named, slow)."""
    from jaxses.seals.stern_bag import bag_residual, solve_parameters

    seal = SternBagSeal(**SHIPPED)

    def solve(x, guess=None, iterations=None):
        return stern_bag_response(seal, *x[:4], x[4], x[5], FULL_BEAM, guess=guess, iterations=iterations)

    def smallest_singular_value(x, u):
        prm = solve_parameters(seal, *x)
        return np.linalg.svd(np.asarray(jax.jacfwd(lambda v: bag_residual(v, prm))(u)), compute_uv=False)[-1]

    run = [solve(x, guess=np.asarray(u)) for x, u in zip(FOLD_PATH[:2], RUN_SHAPES)]
    for r, u in zip(run, RUN_SHAPES):
        assert bool(r.converged) and float(r.residual) < 1e-12
        np.testing.assert_allclose(np.asarray(r.solution), u, atol=1e-9)  # the run's shape solves the equations
    other = solve(FOLD_PATH[1])  # from scratch
    assert bool(other.converged) and float(other.residual) < 1e-12
    assert float(run[1].z_J - other.z_J) > 0.8 and abs(float(run[1].volume / other.volume) - 1) > 1e-3
    rise = [float(r.z_J - r.water_height) for r in run]
    assert rise[1] - rise[0] > 0.3
    s_min = [smallest_singular_value(x, r.solution) for x, r in zip(FOLD_PATH[:2], run)]
    assert s_min[1] < 0.5 * s_min[0]
    last = run[1]
    for f in np.linspace(0.25, 1.0, 4):  # on towards the stop, warm-started
        x = tuple(np.asarray(FOLD_PATH[1]) + f * (np.asarray(FOLD_PATH[2]) - np.asarray(FOLD_PATH[1])))
        last = solve(x, guess=last.solution, iterations=100)
    assert not bool(last.converged) and int(last.status) == 1 and float(last.residual) > 1e-7
    assert bool(solve(FOLD_PATH[2]).converged)
