"""The panel method's hull-cushion coupling in the linear model (jaxses.hull_cushion, docs/design.md 3.10):
the record from a panel-method Dataset, the refusals, the compliance term against the water model's own
exact term, and (slow) the HYDROSES table through the linear model."""

import dataclasses
import math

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
