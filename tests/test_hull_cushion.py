"""The panel method's hull-cushion coupling in the linear model (jaxses.hull_cushion, docs/design.md 3.10):
the record from a panel-method Dataset, the refusals, the compliance term against the water model's own
exact term, and (slow) the HYDROSES table through the linear model."""

import dataclasses
import math
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import xarray as xr

from jaxses import load_vessel
from jaxses.dynamics import I_PC, I_PS
from jaxses.equilibrium import equilibrium
from jaxses.hull_cushion import HullCushionCoupling, coupling_at, hull_cushion_coupling
from jaxses.linear import equilibrium_forcing, linear_diagnostics, linear_system, linearised_layout
from jaxses.simulate import state_scale


def _panel_dataset(omega=(1.0, 2.0), directions=(math.pi,)):
    """A Dataset laid out as jaxses.hydro.solve writes the cushion variables (values made up)."""
    n = len(omega)
    w = np.asarray(omega)
    vol = np.stack([(1 + 2j) * w, (3 - 1j) * w, -(0.1 + 0.05j) / w], axis=-1)
    return xr.Dataset(
        {"cushion_volume": (("omega", "cushion_mode"), vol),
         "cushion_force": (("omega", "influenced_dof"), np.stack([(5 + 1j) * w, (7 + 2j) * w], -1)),
         "cushion_volume_diffraction": (("omega", "wave_direction"), np.full((n, len(directions)), 4 - 3j))},
        coords={"omega": w, "cushion_mode": ["heave", "pitch", "cushion"], "influenced_dof": ["heave", "pitch"],
                "wave_direction": list(directions)},
        attrs={"forward_speed": 3.72})


def test_coupling_from_a_panel_dataset_keeps_signs_and_interpolates():
    """C_h = -cushion_volume[cushion] (the air's change), V = cushion_volume[heave, pitch], F = cushion_force,
    V_D the head-sea diffraction volume; linear interpolation between table frequencies."""
    c = hull_cushion_coupling(_panel_dataset())
    assert c.speed == 3.72
    C, V, VD, F = coupling_at(c, 1.5)
    assert complex(C) == pytest.approx(0.5 * ((0.1 + 0.05j) / 1.0 + (0.1 + 0.05j) / 2.0))   # -(-(0.1 + 0.05i) / w)
    np.testing.assert_allclose(np.asarray(V), [(1 + 2j) * 1.5, (3 - 1j) * 1.5])
    np.testing.assert_allclose(np.asarray(F), [(5 + 1j) * 1.5, (7 + 2j) * 1.5])
    assert complex(VD) == pytest.approx(4 - 3j)


@pytest.mark.parametrize("change, words", [
    (lambda ds: ds.drop_vars("cushion_force"), "lacks \\['cushion_force'\\]"),
    (lambda ds: ds.assign_coords(wave_direction=[0.0]), "head seas"),
    (lambda ds: ds.isel(omega=[1, 0]), "omega must increase"),
])
def test_coupling_refuses_an_incomplete_dataset(change, words):
    with pytest.raises(ValueError, match=words):
        hull_cushion_coupling(change(_panel_dataset()))


@pytest.fixture(scope="module")
def dutses():
    return load_vessel("DUTSES")


def test_linear_model_refuses_what_the_coupling_cannot_serve(dutses):
    """radiation 'state_space', static water, following seas and another speed are refused by name before
    anything is computed (the equilibrium is not needed for that)."""
    c = hull_cushion_coupling(_panel_dataset())
    fo = equilibrium_forcing(dutses, _FakeEq(), 2.0, 0.01)
    with pytest.raises(ValueError, match="radiation='exact'"):
        linear_system(dutses, fo, None, radiation="state_space", hull_cushion=c)
    static = dataclasses.replace(dutses, cushion=dataclasses.replace(dutses.cushion, free_surface="static", water=None))
    with pytest.raises(ValueError, match="free_surface = 'rigid' or 'dynamic'"):
        linear_system(static, fo, None, radiation="exact", hull_cushion=c)
    with pytest.raises(ValueError, match="solved at 5 m/s"):
        linear_system(dutses, fo, None, radiation="exact", hull_cushion=dataclasses.replace(c, speed=5.0))


class _FakeEq:
    eta = jnp.zeros(2)
    bag_solution = None


@pytest.mark.slow
def test_compliance_term_equals_the_water_models_exact_term(dutses):
    """A coupling whose compliance is the vessel's own C(omega_e) plus a constant delta (no motion, force or
    scattered terms) gives the linear response of the vessel whose water compliance table is raised by delta:
    the coupling's term and the exact water term enter the same plenum rows with the same sign. DUTSES
    captive, exact radiation, difference Jacobian; to 1e-10 of each amplitude (measured: equal to the digits
    printed). Slow: two linear-model compiles, 234 s beside other jobs."""
    eq = jax.jit(equilibrium)(dutses)
    water = dutses.cushion.water
    delta = (0.2 - 0.1j) * float(jnp.real(water.compliance_table[0]))
    coupling = HullCushionCoupling(omega=water.omega_table, compliance=water.compliance_table + delta,
                                   motion_volume=jnp.zeros((water.omega_table.size, 2), complex),
                                   scattered_volume=jnp.zeros(water.omega_table.size, complex),
                                   force=jnp.zeros((water.omega_table.size, 2), complex), speed=float(dutses.speed))
    raised = dataclasses.replace(dutses, cushion=dataclasses.replace(
        dutses.cushion, water=dataclasses.replace(water, compliance_table=water.compliance_table + delta)))

    def response(vessel, c):
        fo = equilibrium_forcing(vessel, eq, 4.0, 1.0)
        scale = state_scale(*linearised_layout(vessel, fo, eq, radiation="exact"))
        y, d = linear_diagnostics(vessel, fo, eq, radiation="exact", difference_scale=scale, hull_cushion=c)
        return jnp.stack([y[I_PC], y[I_PS], d.force_z, d.moment_y, d.volumes[0]])

    a = np.asarray(jax.jit(response)(dutses, coupling))
    b = np.asarray(jax.jit(response)(raised, None))
    plain = np.asarray(jax.jit(response)(dutses, None))
    print("with the coupling", a, "\nraised water table", b, "\nplain", plain)
    assert np.max(np.abs(a / b - 1.0)) < 1e-10
    assert np.max(np.abs(plain / b - 1.0)) > 1e-3      # delta matters


# ----------------------------------------------------------------------------------------------------
# The coupling in the time domain (HullCushionStates, docs/design.md 3.2.3)

@pytest.fixture(scope="module")
def hydroses():
    return load_vessel("HYDROSES")


def _fitted_rows(model):
    """The fitted transfer functions on the table's frequencies, recomputed from the realisation by
    (i w - A)^{-1}: pressure rows (5, n), heave rows (3, n), pitch rows (3, n) (the motion blocks are one
    block-diagonal A_m, each input exciting its own block)."""
    w = np.asarray(model.table.omega)

    def tf(A, B, C, D):
        A, B, C, D = (np.asarray(a) for a in (A, B, C, D))
        x = np.stack([np.linalg.solve(1j * wi * np.eye(A.shape[0]) - A, B) for wi in w], axis=1)
        return C @ x + D[:, None]

    Bm, Dm = np.asarray(model.motion_B), np.asarray(model.motion_D)
    return (tf(model.pressure_A, model.pressure_B, model.pressure_C, model.pressure_D),
            tf(model.motion_A, Bm[:, 0], model.motion_C, Dm[:, 0]),
            tf(model.motion_A, Bm[:, 1], model.motion_C, Dm[:, 1]))


def test_states_reproduce_the_coupling_table(hydroses):
    """The shipped HYDROSES vessel's coupling states (cushion.hull_coupling) against the panel table they were
    fitted to, each row's largest error over the 48 table frequencies as a fraction of the largest value of
    the total it belongs to (`HullCushionStates`): volumes and forces within 3 % (measured 0.3-2.9 %), the
    seal-line elevations within 15 %, the library's own warning limit (`hull_cushion_states`' max_fit_error;
    measured: bow 0.1-0.3 %; stern per unit p_c 2.5 %, per unit heave 12.1 %, per unit pitch 8.4 %: the
    stern line's table is rough above omega_e = 2.3 rad/s, per unit heave a bump of 12 % of its largest
    value at 2.8 rad/s, which 24 pole pairs instead of 16 still miss by 7.1 %); up to omega_e = 2.3 rad/s
    every row within 4 % (measured 0.1-2.2 %). The recomputed errors equal the stored fit_error. Stable
    poles; zero in calm water at rest."""
    from jaxses.cushion_water import water_compliance, water_edge_transfer
    from jaxses.dynamics import layout_of
    from jaxses.equilibrium import state_at_rest
    from jaxses.hull_cushion import FIT_ERROR_ROWS, coupling_outputs
    from jaxses.waves import RegularWave

    model = hydroses.cushion.hull_coupling
    t = model.table
    w = np.asarray(t.omega)
    water = hydroses.cushion.water
    Cv, Ev = np.asarray(water_compliance(water, w)), np.asarray(water_edge_transfer(water, w))
    E, V, F, Ch = (np.asarray(a) for a in (t.seal_elevation, t.motion_volume, t.force, t.compliance))
    targets = [Ch - Cv, F[:, 0], F[:, 1], E[:, 0, 2] - Ev[0], E[:, 1, 2] - Ev[1],
               -V[:, 0], E[:, 0, 0], E[:, 1, 0], -V[:, 1], E[:, 0, 1], E[:, 1, 1]]
    scales = [np.abs(Ch).max(), np.abs(F[:, 0]).max(), np.abs(F[:, 1]).max()] + [np.abs(E[:, :, 2]).max()] * 2 + [
        np.abs(V[:, 0]).max()] + [np.abs(E[:, :, 0]).max()] * 2 + [np.abs(V[:, 1]).max()] + [np.abs(E[:, :, 1]).max()] * 2
    fitted = np.concatenate(_fitted_rows(model))
    err = np.array([np.abs(f - g) / s for f, g, s in zip(fitted, targets, scales)])
    worst = err.max(axis=1)
    band = err[:, w <= 2.3].max(axis=1)
    for name, a, b in zip(FIT_ERROR_ROWS, worst, band):
        print(f"{name}: {100 * a:.2f} % (omega_e <= 2.3 rad/s: {100 * b:.2f} %)")
    np.testing.assert_allclose(worst, model.fit_error, rtol=1e-6)
    elevation = np.array(["elevation" in n for n in FIT_ERROR_ROWS])
    assert np.all(worst[~elevation] < 0.03) and np.all(worst[elevation] < 0.15)
    assert np.all(band < 0.04)
    for A in (model.pressure_A, model.motion_A):
        assert np.max(np.linalg.eigvals(np.asarray(A)).real) < 0
    layout = layout_of(hydroses)
    y = state_at_rest(hydroses, jnp.array([0.05, 0.002]), jnp.array([11000.0, 11300.0]), layout)
    calm = RegularWave(omega=jnp.asarray(0.5), amplitude=jnp.asarray(0.0), speed=hydroses.speed)
    dv, force, elevation = coupling_outputs(model, layout.coupling_states(y), y[:2], y[I_PC], calm, 3.0)
    assert float(dv) == 0.0 and np.all(np.asarray(force) == 0.0) and np.all(np.asarray(elevation) == 0.0)


@pytest.mark.parametrize("change, words", [
    (lambda d: d["cushion"].update(hull_coupling="no_such_table.nc"), "file not found"),
    (lambda d: d["cushion"].update(hull_coupling=3), "must be a string"),
    (lambda d: d["cushion"].update(free_surface="static"), "free_surface = 'rigid' or 'dynamic'"),
    (lambda d: d["vessel"].update(hydro="none"), "needs hull coefficients"),
    (lambda d: d["cushion"].update(hull_coupling="hydroses_hulls_rankine.nc"), "lacks"),
])
def test_vessel_file_refuses_a_coupling_it_cannot_use(change, words):
    """cushion.hull_coupling: a VesselFileError naming the field for a missing file, a non-string, the static
    free surface, a vessel without hull coefficients and a table without the cushion variables (the hull
    table)."""
    from jaxses.vessel_io import VesselFileError, read_vessel_dict, vessel_from_dict

    d = read_vessel_dict("HYDROSES")
    change(d)
    with pytest.raises(VesselFileError, match="cushion.hull_coupling") as caught:
        vessel_from_dict(d, where="HYDROSES")
    assert re.search(words, str(caught.value)), str(caught.value)


def test_a_vessel_with_its_own_coupling_refuses_a_second(hydroses):
    c = hull_cushion_coupling(_panel_dataset())
    fo = equilibrium_forcing(hydroses, _FakeEq(), 0.5, 0.01)
    with pytest.raises(ValueError, match="count the hulls twice"):
        linear_system(hydroses, fo, None, radiation="exact", hull_cushion=c)


def _without_seal_elevations(vessel):
    """The vessel with its coupling states' seal-line elevation outputs zeroed (volumes and forces kept)."""
    m = vessel.cushion.hull_coupling
    m = dataclasses.replace(
        m, pressure_C=m.pressure_C.at[3:].set(0.0), motion_C=m.motion_C.at[1:].set(0.0),
        motion_D=m.motion_D.at[1:].set(0.0),
        table=dataclasses.replace(m.table, scattered_seal_elevation=jnp.zeros_like(m.table.scattered_seal_elevation)))
    return dataclasses.replace(vessel, cushion=dataclasses.replace(vessel.cushion, hull_coupling=m))


@pytest.mark.slow
def test_states_equal_the_tables_exact_terms_in_the_linear_model(hydroses):
    """The time-domain coupling's states (their seal-line elevations zeroed) in the exact linear model
    against the same table's exact frequency-domain terms (`coupling_terms`, `hull_cushion=` of the vessel
    without states): two independent routes from the table into the equations. HYDROSES free, omega = 0.34,
    0.61, 0.94 rad/s (omega_e = 0.61, 1.49, 3.03): heave, pitch and p_c within 2 % (measured 0.03-0.18 % at
    the first two, 0.3-1.4 % at the third, where the table is rough and the fit 1-3 % off). Slow: two
    HYDROSES linear-model compiles, about 2 minutes."""
    from jaxses.dynamics import I_ETA3, I_ETA5

    plain = dataclasses.replace(hydroses, cushion=dataclasses.replace(hydroses.cushion, hull_coupling=None))
    states = _without_seal_elevations(hydroses)
    eq = jax.jit(equilibrium)(plain)
    table = hydroses.cushion.hull_coupling.table

    @jax.jit
    def response(vessel, w, coupling):
        fo = equilibrium_forcing(vessel, eq, w, 1.0)
        scale = state_scale(*linearised_layout(vessel, fo, eq, radiation="exact"))
        y, _ = linear_diagnostics(vessel, fo, eq, radiation="exact", difference_scale=scale, hull_cushion=coupling)
        return jnp.stack([y[I_ETA3], y[I_ETA5], y[I_PC]])

    for w in (0.34, 0.61, 0.94):
        a = np.asarray(response(plain, w, table))
        b = np.asarray(response(states, w, None))
        print(w, np.abs(b / a - 1.0))
        assert np.max(np.abs(b / a - 1.0)) < 0.02, (w, a, b)


@pytest.mark.slow
def test_time_domain_with_the_coupling_equals_the_linear_model(hydroses):
    """HYDROSES free with its coupling states: the simulation at kA = 1e-5 equals the linear model with the
    same states (radiation "state_space") within 1 % in heave, pitch and p_c, at omega = 0.5 rad/s
    (omega_e = 1.09 rad/s, the pitch peak) and 0.94 rad/s (measured 5e-7 to 4e-5 relative). Slow: a
    HYDROSES simulation graph (about 2 minutes)."""
    from jaxses.linear import linear_diagnostics as lin_diag
    from jaxses.simulate import Settings
    from jaxses.sweep import response

    eq = jax.jit(equilibrium)(hydroses)
    settings = Settings(n_transient=3, n_periods=3, rtol=1e-8, atol=1e-10)
    run = jax.jit(lambda w, a: response(hydroses, w, a, settings, eq))

    @jax.jit
    def linear(w, a):
        fo = equilibrium_forcing(hydroses, eq, w, a)
        scale = state_scale(*linearised_layout(hydroses, fo, eq, radiation="state_space"))
        return lin_diag(hydroses, fo, eq, radiation="state_space", difference_scale=scale)[1]

    for w in (0.5, 0.94):
        A = 1e-5 * 9.81 / w**2
        r = run(w, A)
        lin = linear(w, A)
        assert bool(r.solver_ok) and bool(r.finite)
        for name, a, b in (("heave", r.heave, lin.eta[0]), ("pitch", r.pitch, lin.eta[1]),
                           ("p_c", r.cushion_pressure, lin.p[0])):
            print(w, name, complex(a), complex(b), abs(a - b) / abs(b))
            assert abs(a - b) < 0.01 * abs(b), (w, name, a, b)


@pytest.mark.slow
def test_gradient_through_the_coupled_model_matches_finite_differences(hydroses):
    """jax.grad of the HYDROSES linear response with the coupling states (what the calibration of
    hydroses_free differentiates: the exact linear model, J by central differences of the right-hand side)
    with respect to the two calibrated parameters, leakage.stern_coefficient and fan_cushion.slope, against
    central differences (relative step 3e-3), omega = 0.61 rad/s: within 1e-4 of each derivative (measured
    1.0e-6 and 2.3e-5). Step study (the differences against the gradient 0.289557 and 0.028580): stern
    1.3e-4, 1.5e-5, 1.0e-6, 2.7e-8, 3.0e-5, 2.7e-5, 1.1e-4 and fan slope 2.2e-6, 6.8e-5, 2.3e-5, 6.2e-4,
    9.3e-4, 3.8e-3, 7.3e-4 at steps 3e-2, 1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5: truncation above, the linear
    model's own noise (its differences and solves) over the step below. The coupling itself is fixed data
    (the table); this checks that its states carry the derivatives of the equilibrium and the plenum
    through. Slow: about 5 minutes."""
    from jaxses.dynamics import I_ETA5
    from jaxses.vessel import get_parameter, set_parameters

    names = ("leakage.stern_coefficient", "fan_cushion.slope")
    x0 = {n: get_parameter(hydroses, n) for n in names}

    @jax.jit
    def objective(x):
        v = set_parameters(hydroses, x)
        eq = equilibrium(v)
        fo = equilibrium_forcing(v, eq, 0.61, 1.0)
        scale = jax.lax.stop_gradient(state_scale(*linearised_layout(v, fo, eq, radiation="exact")))
        y, _ = linear_diagnostics(v, fo, eq, radiation="exact", difference_scale=scale)
        return jnp.abs(y[I_PC]) / 1e4 + jnp.abs(y[I_ETA5]) * 1e2

    g = jax.jit(jax.grad(objective))(x0)
    for n in names:
        h = 3e-3 * abs(float(x0[n]))
        fd = (float(objective({**x0, n: x0[n] + h})) - float(objective({**x0, n: x0[n] - h}))) / (2 * h)
        print(n, float(g[n]), fd)
        assert abs(float(g[n]) - fd) < 1e-4 * abs(fd), (n, float(g[n]), fd)
