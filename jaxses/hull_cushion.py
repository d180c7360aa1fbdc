"""The hull-cushion coupling of the panel method in the linear model (frequency domain, exact).

The simulator's water under the cushion is a pressure patch on open water (docs/design.md 3.2.1). The panel
method with the hulls and the cushion patch together (`jaxses.hydro.solve(mesh, ..., cushion=box)`; for
HYDROSES the shipped table `hydroses_cushion_rankine.nc`, `python -m jaxses.vessels.generate_hydroses_cushion`)
also gives, per encounter frequency omega_e [rad/s] (e^{+i omega t}):

* C_h = -cushion_volume[cushion] [m^3/Pa]: the cushion's air-volume change per unit p_c with the hulls present;
* V_3 [m^3/m], V_5 [m^3/rad] = cushion_volume[heave, pitch]: the water volume the hulls' heave and pitch raise
  inside the cushion (their radiated waves);
* V_D [m^3/m] = cushion_volume_diffraction (head seas): the same for the wave the hulls scatter;
* F_3c [N/Pa], F_5c [N m/Pa] = cushion_force: the hull heave force and pitch moment per unit cushion pressure.

With them the cushion's air volume changes, beyond the vessel's own model, by

    Delta V_air = (C_h - C_v) p_c - V_3 eta_3 - V_5 eta_5 - V_D A,

C_v the compliance the vessel's water already holds (the open-water patch's C(omega_e) with dynamic water,
0 with rigid water), and the hulls feel F_c p_c. `coupling_terms` adds these to the linear system
K y_hat = F_hat (`jaxses.linear.linear_system`): the plenum rows gain M^{-1} e_c i omega_e dDelta V_air/dy
(M the plenum compliance matrix, e_c the cushion row), the velocity rows (free mode) -M_b^{-1} F_c in the p_c
column (M_b = `jaxses.dynamics.mass_matrix`), and F_hat gains M^{-1} e_c i omega_e V_D A. The seal-line
elevations stay the open-water patch's. The time-domain model does not have the coupling yet
(docs/design.md 6). Checked by tests/test_hull_cushion.py.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

__all__ = ["HullCushionCoupling", "hull_cushion_coupling", "coupling_at", "coupling_terms"]


class HullCushionCoupling(eqx.Module):
    """The panel method's hull-cushion terms on an encounter-frequency table (module docstring): omega (n,)
    [rad/s] increasing; compliance (n,) complex C_h [m^3/Pa]; motion_volume (n, 2) complex (V_3 [m^3/m],
    V_5 [m^3/rad]); scattered_volume (n,) complex V_D [m^3/m] per unit wave amplitude, head seas; force
    (n, 2) complex (F_3c [N/Pa], F_5c [N m/Pa]); speed [m/s] (static) the speed they were solved at."""

    omega: jnp.ndarray
    compliance: jnp.ndarray
    motion_volume: jnp.ndarray
    scattered_volume: jnp.ndarray
    force: jnp.ndarray
    speed: float = eqx.field(static=True)


def hull_cushion_coupling(ds) -> HullCushionCoupling:
    """The coupling from a panel-method Dataset with a cushion patch (`jaxses.hydro.solve` with hulls and
    ``cushion``, or `jaxses.hydro.load` of a saved one): head seas. ValueError naming what is missing."""
    need = ("cushion_volume", "cushion_force", "cushion_volume_diffraction")
    missing = [n for n in need if n not in ds]
    if missing:
        raise ValueError(f"hull-cushion coupling: the Dataset lacks {missing} (solve with the hulls and cushion=...)")
    modes = list(ds["cushion_mode"].values)
    if modes != ["heave", "pitch", "cushion"]:
        raise ValueError(f"hull-cushion coupling: cushion_mode must be heave, pitch, cushion; got {modes}")
    direction = np.asarray(ds["wave_direction"].values, float)
    head = np.nonzero(np.isclose(direction, np.pi))[0]
    if head.size != 1:
        raise ValueError(f"hull-cushion coupling: needs head seas (wave_direction = pi); got {direction}")
    omega = np.asarray(ds["omega"].values, float)
    if np.any(np.diff(omega) <= 0):
        raise ValueError("hull-cushion coupling: omega must increase")
    vol = ds["cushion_volume"].transpose("omega", "cushion_mode").values
    force = ds["cushion_force"].transpose("omega", "influenced_dof").sel(influenced_dof=["heave", "pitch"]).values
    scat = ds["cushion_volume_diffraction"].transpose("omega", "wave_direction").values[:, head[0]]
    return HullCushionCoupling(omega=jnp.asarray(omega), compliance=jnp.asarray(-vol[:, 2], complex),
                               motion_volume=jnp.asarray(vol[:, :2], complex),
                               scattered_volume=jnp.asarray(scat, complex), force=jnp.asarray(force, complex),
                               speed=float(ds.attrs.get("forward_speed", 0.0)))


def _interp(omega_e, omega, values):
    return jnp.interp(omega_e, omega, jnp.real(values)) + 1j * jnp.interp(omega_e, omega, jnp.imag(values))


def coupling_at(coupling: HullCushionCoupling, omega_e):
    """(C_h, V (2,), V_D, F_c (2,)) at omega_e [rad/s], linear interpolation of the table (clamped beyond it:
    the table spans the hull table's frequencies, which the sweeps check)."""
    w = coupling.omega
    V = jnp.stack([_interp(omega_e, w, coupling.motion_volume[:, j]) for j in range(2)])
    F = jnp.stack([_interp(omega_e, w, coupling.force[:, j]) for j in range(2)])
    return _interp(omega_e, w, coupling.compliance), V, _interp(omega_e, w, coupling.scattered_volume), F


def coupling_terms(coupling: HullCushionCoupling, vessel_compliance, omega_e, wave_amplitude, plenum_matrix,
                   mass, mode: str, layout_size: int):
    """(dK (n, n), dF (n,)) to add to the linear system K y_hat = F_hat (module docstring) at omega_e
    [rad/s]: vessel_compliance C_v [m^3/Pa] (what the vessel's water already holds), wave_amplitude A [m],
    plenum_matrix M (2, 2) [m^3/Pa], mass M_b (2, 2), mode "free" or "captive" (captive: no motion or
    hull-force rows), layout_size n."""
    from .dynamics import I_ETA3, I_ETA5, I_PC, I_PS, I_V3, I_V5

    C_h, V, V_D, F = coupling_at(coupling, omega_e)
    m_c = jnp.linalg.solve(plenum_matrix, jnp.array([1.0, 0.0]))
    rows = jnp.array([I_PC, I_PS])
    iw = 1j * omega_e
    dK = jnp.zeros((layout_size, layout_size), complex)
    dK = dK.at[rows, I_PC].add(m_c * iw * (C_h - vessel_compliance))
    if mode == "free":
        dK = dK.at[rows, I_ETA3].add(-m_c * iw * V[0]).at[rows, I_ETA5].add(-m_c * iw * V[1])
        dK = dK.at[jnp.array([I_V3, I_V5]), I_PC].add(-jnp.linalg.solve(mass, F))
    dF = jnp.zeros(layout_size, complex).at[rows].add(m_c * iw * V_D * wave_amplitude)
    return dK, dF
