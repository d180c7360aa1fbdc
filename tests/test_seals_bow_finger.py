"""Tests of the finger bow seal (docs/design.md 3.4, paper section 2.6)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxses.seals import BowFingerSeal, bow_seal_response

P_C = 300.0
BEAM = 0.525


def _vertical(tip_height=0.1):
    # Attachment 0.5 m above calm water at x = 1.8 m; vertical plate of length 0.5 - tip_height.
    return BowFingerSeal(x_attach=1.8, z_attach=0.5, length=0.5 - tip_height, angle=0.0)


def test_hand_computed_vertical_finger_clear_of_water():
    seal = _vertical(0.1)
    r = bow_seal_response(seal, 0.0, 0.0, P_C, 0.0, 0.0, BEAM, 1e-4)
    assert float(r.clearance) == pytest.approx(0.1, abs=1e-14)
    assert float(r.x_tip) == pytest.approx(1.8, abs=1e-14)
    assert float(r.z_tip) == pytest.approx(0.1, abs=1e-14)
    # Whole plate (0.4 m) under p_c: pushed forward, no vertical component, acting at z = 0.3 m.
    assert float(r.Fx) == pytest.approx(P_C * BEAM * 0.4, rel=1e-12)
    assert float(r.Fz) == pytest.approx(0.0, abs=1e-12)
    assert float(r.My) == pytest.approx(0.3 * P_C * BEAM * 0.4, rel=1e-12)
    assert float(r.cushion_area) == pytest.approx(0.0, abs=1e-14)
    assert float(r.wetted_fraction) == pytest.approx(1.0, abs=1e-12)


def test_hand_computed_vertical_finger_bent_back():
    # Tip 0.1 m below the water: only the 0.5 m above the water line carries p_c.
    seal = BowFingerSeal(x_attach=1.8, z_attach=0.5, length=0.6, angle=0.0)
    r = bow_seal_response(seal, 0.0, 0.0, P_C, 0.0, 0.0, BEAM, 1e-5)
    assert float(r.clearance) == pytest.approx(-0.1, abs=1e-14)
    assert float(r.Fx) == pytest.approx(P_C * BEAM * 0.5, rel=1e-9)
    assert float(r.My) == pytest.approx(0.25 * P_C * BEAM * 0.5, rel=1e-9)
    assert float(r.z_end) == pytest.approx(0.0, abs=1e-9)


def test_heave_pitch_and_water_line_kinematics():
    seal = BowFingerSeal(x_attach=1.8, z_attach=0.05, length=0.06, angle=0.3)
    heave, pitch, h, s = 0.01, 0.02, 0.004, -0.05
    r = bow_seal_response(seal, heave, pitch, P_C, h, s, BEAM, 1e-4)
    xb = 1.8 - 0.06 * np.sin(0.3)
    zb = 0.05 - 0.06 * np.cos(0.3)
    xt = xb + zb * pitch
    zt = zb + heave - xb * pitch
    assert float(r.x_tip) == pytest.approx(xt, abs=1e-15)
    assert float(r.z_tip) == pytest.approx(zt, abs=1e-15)
    assert float(r.clearance) == pytest.approx(zt - (h + s * (xt - 1.8)), abs=1e-15)
    # the attachment A (on the wet deck), moved like the tip, above the same water line (the simulator's
    # bow wet-deck stop reads it)
    xa, za = 1.8 + 0.05 * pitch, 0.05 + heave - 1.8 * pitch
    assert float(r.attachment_height) == pytest.approx(za - (h + s * (xa - 1.8)), abs=1e-15)


def test_inclined_plate_force_direction_and_area():
    # Tip aft of the attachment: cushion pushes the plate forward and down; area is removed.
    seal = BowFingerSeal(x_attach=1.8, z_attach=0.5, length=0.4, angle=0.5)
    r = bow_seal_response(seal, 0.0, 0.0, P_C, 0.0, 0.0, BEAM, 1e-4)
    L, a = 0.4, 0.5
    assert float(r.Fx) == pytest.approx(P_C * BEAM * L * np.cos(a), rel=1e-12)
    assert float(r.Fz) == pytest.approx(-P_C * BEAM * L * np.sin(a), rel=1e-12)
    assert float(r.cushion_area) == pytest.approx(0.5 * L**2 * np.sin(a) * np.cos(a), rel=1e-12)
    xm, zm = 1.8 - 0.5 * L * np.sin(a), 0.5 - 0.5 * L * np.cos(a)
    assert float(r.My) == pytest.approx(zm * float(r.Fx) - xm * float(r.Fz), rel=1e-12)


def test_smooth_switch_converges_as_smoothing_vanishes():
    # Tip exactly on the water line is the worst case: error of the effective length ~ 0.113 eps.
    seal = _vertical(0.0)
    errs = []
    for eps in (1e-2, 1e-3, 1e-4, 1e-5):
        r = bow_seal_response(seal, 0.0, 0.0, P_C, 0.0, 0.0, BEAM, eps)
        errs.append(abs(float(r.Fx) / (P_C * BEAM) - 0.5))
    assert errs[-1] < 1e-5
    assert all(e2 < 0.2 * e1 for e1, e2 in zip(errs, errs[1:]))
    # Continuity: sweep heave through the switch, no jump larger than the step allows.
    heaves = jnp.linspace(-0.01, 0.01, 2001)
    fx = jax.vmap(lambda h: bow_seal_response(seal, h, 0.0, P_C, 0.0, 0.0, BEAM, 1e-4).Fx)(heaves)
    dfx = np.abs(np.diff(np.asarray(fx)))
    assert dfx.max() <= P_C * BEAM * 1.01 * float(heaves[1] - heaves[0])


def _fd_check(fun, x0, rel=1e-5, h=1e-6):
    g = float(jax.grad(fun)(x0))
    fd = (float(fun(x0 + h)) - float(fun(x0 - h))) / (2 * h)
    # Floor: 1e-3 of the natural sensitivity |f|/|x| (derivatives below that are rounding noise).
    scale = max(abs(fd), abs(g), 1e-3 * abs(float(fun(x0))) / max(abs(x0), 1e-3), 1e-12)
    assert abs(g - fd) <= rel * scale, (g, fd)


@pytest.mark.parametrize("output", ["clearance", "Fz", "Fx", "My", "cushion_area"])
@pytest.mark.parametrize("wet", [False, True])
def test_gradients_vs_finite_differences(output, wet):
    base = dict(x_attach=1.8, z_attach=0.05, length=0.06 if wet else 0.045, angle=0.3)
    inputs = dict(heave=0.002, pitch=0.01, p_c=P_C, water_height=0.001, water_slope=0.03)

    def out(seal, kw):
        r = bow_seal_response(seal, kw["heave"], kw["pitch"], kw["p_c"], kw["water_height"],
                              kw["water_slope"], BEAM, 1e-3)
        return getattr(r, output)

    for name in base:
        def f(v, name=name):
            return out(BowFingerSeal(**{**base, name: v}), inputs)
        _fd_check(f, base[name])
    for name in inputs:
        def f(v, name=name):
            return out(BowFingerSeal(**base), {**inputs, name: v})
        _fd_check(f, inputs[name], h=1e-6 if name != "p_c" else 1e-3)


def test_jit_and_vmap_equal_loop():
    """The jitted, vmapped response gives each member's eager response (a check of the batching); a
    BowFingerSeal with batched fields goes through eqx.filter_vmap and gives the closed-form clearance
    z_attach - length of a vertical finger (angle 0) at rest in calm water (0.01, 0, -0.01 m)."""
    seal = BowFingerSeal(x_attach=1.8, z_attach=0.05, length=0.05, angle=0.2)
    heaves = jnp.linspace(-0.03, 0.03, 7)
    slopes = jnp.linspace(-0.1, 0.1, 7)
    f = jax.jit(lambda h, s: bow_seal_response(seal, h, 0.01, P_C, 0.0, s, BEAM, 1e-4))
    batched = jax.vmap(f)(heaves, slopes)
    for i in range(7):
        single = bow_seal_response(seal, heaves[i], 0.01, P_C, 0.0, slopes[i], BEAM, 1e-4)
        for leaf_b, leaf_s in zip(jax.tree.leaves(batched), jax.tree.leaves(single)):
            np.testing.assert_allclose(leaf_b[i], leaf_s, rtol=1e-13, atol=1e-15)
    # A batch of seals (vmap over the module's fields).
    seals = BowFingerSeal(x_attach=jnp.full(3, 1.8), z_attach=jnp.full(3, 0.05),
                          length=jnp.array([0.04, 0.05, 0.06]), angle=jnp.zeros(3))
    cl = eqx.filter_vmap(lambda s: bow_seal_response(s, 0.0, 0.0, P_C, 0.0, 0.0, BEAM).clearance)(seals)
    np.testing.assert_allclose(cl, [0.01, 0.0, -0.01], atol=1e-15)


@pytest.mark.parametrize(
    "field,value",
    [("length", 0.0), ("length", -1.0), ("angle", 1.6), ("angle", -np.pi / 2),
     ("x_attach", np.nan), ("z_attach", np.inf), ("length", np.nan)],
)
def test_bad_geometry_raises_naming_field(field, value):
    kw = dict(x_attach=1.8, z_attach=0.05, length=0.05, angle=0.0)
    kw[field] = value
    with pytest.raises(ValueError, match=field):
        BowFingerSeal(**kw)
