"""The hull-cushion coupling of the panel method: its table, its exact terms in the linear model, its states.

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
column (M_b = `jaxses.dynamics.mass_matrix`), and F_hat gains M^{-1} e_c i omega_e V_D A. That route (a
study's, on a vessel without coupling states) leaves the seal-line elevations the open-water patch's.

In the time domain (`HullCushionStates`, `hull_cushion_states`; docs/design.md 3.2.3) the same terms and the
seal-line elevations of the hulls' waves are rational fits driven by the deviations from the calm
equilibrium, held by a vessel as `cushion.hull_coupling` (vessel file: `[cushion] hull_coupling =
"table.nc"`); the simulator and the linear model then carry them as states (`coupling_response` on the
right-hand side, `coupling_outputs` where only the values are needed). Checked by tests/test_hull_cushion.py.
"""

from __future__ import annotations

import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

__all__ = ["HullCushionCoupling", "hull_cushion_coupling", "coupling_at", "coupling_terms", "HullCushionStates",
           "hull_cushion_states", "CouplingResponse", "coupling_response", "coupling_outputs",
           "FIT_ERROR_ROWS", "N_REFERENCE"]


class HullCushionCoupling(eqx.Module):
    """The panel method's hull-cushion terms on an encounter-frequency table (module docstring): omega (n,)
    [rad/s] increasing; compliance (n,) complex C_h [m^3/Pa]; motion_volume (n, 2) complex (V_3 [m^3/m],
    V_5 [m^3/rad]); scattered_volume (n,) complex V_D [m^3/m] per unit wave amplitude, head seas; force
    (n, 2) complex (F_3c [N/Pa], F_5c [N m/Pa]); speed [m/s] (static) the speed they were solved at;
    seal_elevation (n, 2, 3) complex: the beam-averaged water elevation at the bow (0) and stern (1) seal lines
    per unit heave [m/m], pitch [m/rad] and cushion pressure [m/Pa] (the time-domain states need it; None
    where the table has none), scattered_seal_elevation (n, 2) complex [m/m] the same for the scattered wave
    per unit wave amplitude."""

    omega: jnp.ndarray
    compliance: jnp.ndarray
    motion_volume: jnp.ndarray
    scattered_volume: jnp.ndarray
    force: jnp.ndarray
    speed: float = eqx.field(static=True)
    seal_elevation: jnp.ndarray | None = None
    scattered_seal_elevation: jnp.ndarray | None = None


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
    seal = seal_scat = None
    if "cushion_seal_elevation" in ds and "cushion_seal_elevation_diffraction" in ds:
        seal = jnp.asarray(ds["cushion_seal_elevation"].transpose("omega", "seal_line", "cushion_mode")
                           .sel(seal_line=["bow", "stern"]).values, complex)
        seal_scat = jnp.asarray(ds["cushion_seal_elevation_diffraction"].transpose("omega", "seal_line",
                                "wave_direction").sel(seal_line=["bow", "stern"]).values[:, :, head[0]], complex)
    return HullCushionCoupling(omega=jnp.asarray(omega), compliance=jnp.asarray(-vol[:, 2], complex),
                               motion_volume=jnp.asarray(vol[:, :2], complex),
                               scattered_volume=jnp.asarray(scat, complex), force=jnp.asarray(force, complex),
                               speed=float(ds.attrs.get("forward_speed", 0.0)), seal_elevation=seal,
                               scattered_seal_elevation=seal_scat)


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


# ----------------------------------------------------------------------------------------------------
# Time domain: the coupling as states (docs/design.md 3.2.3)

N_REFERENCE = 3
"""The coupling's first states: the calm equilibrium (eta3_0 [m], eta5_0 [rad], p_c0 [Pa]) it is driven from,
constant along a run (`HullCushionStates`)."""

PRESSURE_ROWS = ("air volume", "heave force", "pitch moment", "bow seal elevation", "stern seal elevation")
MOTION_ROWS = ("air volume", "bow seal elevation", "stern seal elevation")


class HullCushionStates(eqx.Module):
    """The hull-cushion coupling in the time domain (docs/design.md 3.2.3): rational fits of the table's
    transfer functions, driven by the deviations d = (eta3 - eta3_0, eta5 - eta5_0, p_c - p_c0) from the
    calm equilibrium r = (eta3_0, eta5_0, p_c0), so that the coupling is zero at rest and the calm
    equilibrium stays the open-water patch's (the steady hull-cushion interaction is not modelled; the
    linear model about the equilibrium holds the same terms).

    States x = [r (3), x_p (n_p), x_m (n_m)], r' = 0 (set by `jaxses.equilibrium.state_at_rest`):
    * pressure block: x_p' = A_p x_p + B_p d_2, outputs y_p = C_p x_p + D_p d_2 (5,): the air-volume change
      (C_h - C_v) [m^3/Pa], the hull heave force F_3c [N/Pa] and pitch moment F_5c [N m/Pa], the water
      elevation at the bow and stern seal lines E_h - E_v [m/Pa] (the hulls' part of it: C_v, E_v are the
      vessel's own water model's, zero for rigid water). D_p is zero in the volume and elevation rows (their
      fits are strictly proper, so their rates need no p_c': no algebraic loop with the plenum equations);
    * motion block: x_m' = A_m x_m + B_m d_{0,1}, y_m = C_m x_m + D_m d_{0,1} (3,): the air-volume change
      -V_j [m^3/m, m^3/rad] and the elevations at the bow and stern seal lines [m/m, m/rad] that heave and
      pitch make (the hulls' radiated waves inside the cushion);
    * the scattered wave at omega_e, harmonic: air volume -Re{V_D A e^{i omega_e t}} [m^3], elevations
      Re{E_D A e^{i omega_e t}} [m] (head seas, the wave's phase at x = 0).

    table: the `HullCushionCoupling` it was fitted to; fit_error (static): the largest error of each fitted
    row over the table (`FIT_ERROR_ROWS` order), as a fraction of the largest value of the total it belongs
    to (volumes: the hull-present compliance C_h or V_j; elevations: both seal lines of that input's E;
    forces: their own); n_pairs (static): the pole pairs of the three fits (pressure, heave, pitch).
    Checked by tests/test_hull_cushion.py."""

    pressure_A: jnp.ndarray
    pressure_B: jnp.ndarray
    pressure_C: jnp.ndarray
    pressure_D: jnp.ndarray
    motion_A: jnp.ndarray
    motion_B: jnp.ndarray
    motion_C: jnp.ndarray
    motion_D: jnp.ndarray
    table: HullCushionCoupling
    fit_error: tuple = eqx.field(static=True)
    n_pairs: tuple = eqx.field(static=True)

    @property
    def n_pressure(self) -> int:
        return self.pressure_A.shape[0]

    @property
    def n_states(self) -> int:
        return N_REFERENCE + self.n_pressure + self.motion_A.shape[0]


FIT_ERROR_ROWS = tuple(f"p_c: {r}" for r in PRESSURE_ROWS) + tuple(
    f"{m}: {r}" for m in ("heave", "pitch") for r in MOTION_ROWS)


def _fit_rows(omega, rows, scales, proper, candidates):
    """(A, B, C (r, n), D (r,), errors (r,), n_pairs) of a common-pole rational fit of rows (r, m) on omega
    (jaxses.cushion_water.vector_fit, rows divided by their scales first): D = 0 where `proper`, else the
    real part at the table's top frequency (the high-frequency limit the table approaches); the residues
    refitted per row with the poles fixed. Of the pole-pair counts in `candidates` the one with the
    smallest largest error is kept; errors are |fit - row| / scale, the largest over the table."""
    from .cushion_water import fit_residues, state_space_compliance, vector_fit

    rows = np.asarray(rows, complex)
    scales = np.asarray(scales, float)[:, None]
    r = rows / scales
    D = np.where(proper, 0.0, r[:, -1].real)
    best = None
    for n_pairs in candidates:
        A, B, _ = vector_fit(omega, r - D[:, None], n_pairs)
        C = np.stack([fit_residues(A, omega, ri - di) for ri, di in zip(r, D)])
        err = np.array([np.max(np.abs(state_space_compliance(A, B, c, d, omega) - ri))
                        for c, d, ri in zip(C, D, r)])
        if best is None or err.max() < best[4].max():
            best = (A, B, C, D, err, n_pairs)
    A, B, C, D, err, n_pairs = best
    return A, B, C * scales, D * scales[:, 0], err, n_pairs


def hull_cushion_states(coupling: HullCushionCoupling, water=None, *, candidates=(8, 12, 16),
                        max_fit_error=0.15) -> HullCushionStates:
    """The time-domain coupling (`HullCushionStates`) fitted to `coupling`'s table, with the hulls' part
    taken relative to the vessel's own water model `water` (a `jaxses.cushion_water.CushionWater`: its
    C_v [m^3/Pa] and seal-line E_v [m/Pa] at the table's frequencies; None: rigid water, zeros). Three fits
    (pressure, heave, pitch inputs), each with common poles, the pole-pair count the best of `candidates`. A UserWarning
    names a row whose error exceeds `max_fit_error` (the table is then too rough for a rational fit).
    ValueError if the table has no seal-line elevations."""
    if coupling.seal_elevation is None or coupling.scattered_seal_elevation is None:
        raise ValueError("hull-cushion states need the seal-line elevations of the table "
                         "(cushion_seal_elevation, cushion_seal_elevation_diffraction)")
    w = np.asarray(coupling.omega, float)
    if water is None:
        Cv, Ev = np.zeros(w.size, complex), np.zeros((2, w.size), complex)
    else:
        from .cushion_water import water_compliance, water_edge_transfer

        Cv, Ev = np.asarray(water_compliance(water, w)), np.asarray(water_edge_transfer(water, w))
    Ch = np.asarray(coupling.compliance)
    F = np.asarray(coupling.force)
    E = np.asarray(coupling.seal_elevation)                     # (n, seal, mode)
    V = np.asarray(coupling.motion_volume)
    e_scale = np.max(np.abs(E[:, :, 2]))
    Ap, Bp, Cp, Dp, err_p, n_p = _fit_rows(
        w, [Ch - Cv, F[:, 0], F[:, 1], E[:, 0, 2] - Ev[0], E[:, 1, 2] - Ev[1]],
        [np.max(np.abs(Ch)), np.max(np.abs(F[:, 0])), np.max(np.abs(F[:, 1])), e_scale, e_scale],
        np.array([True, False, False, True, True]), candidates)
    motion = []
    for j in range(2):
        em = np.max(np.abs(E[:, :, j]))
        motion.append(_fit_rows(w, [-V[:, j], E[:, 0, j], E[:, 1, j]], [np.max(np.abs(V[:, j])), em, em],
                                np.zeros(3, bool), candidates))
    (A3, B3, C3, D3, err3, n3), (A5, B5, C5, D5, err5, n5) = motion
    k3, k5 = A3.shape[0], A5.shape[0]
    Am = np.zeros((k3 + k5, k3 + k5))
    Am[:k3, :k3], Am[k3:, k3:] = A3, A5
    Bm = np.zeros((k3 + k5, 2))
    Bm[:k3, 0], Bm[k3:, 1] = B3, B5
    errors = tuple(float(e) for e in np.concatenate([err_p, err3, err5]))
    for name, e in zip(FIT_ERROR_ROWS, errors):
        if e > max_fit_error:
            warnings.warn(f"hull-cushion states: the fit of {name} misses the table by {100 * e:.3g} % of its "
                          f"largest value (limit {100 * max_fit_error:g} %)", UserWarning, stacklevel=2)
    return HullCushionStates(pressure_A=jnp.asarray(Ap), pressure_B=jnp.asarray(Bp), pressure_C=jnp.asarray(Cp),
                             pressure_D=jnp.asarray(Dp), motion_A=jnp.asarray(Am), motion_B=jnp.asarray(Bm),
                             motion_C=jnp.asarray(np.concatenate([C3, C5], axis=1)),
                             motion_D=jnp.asarray(np.stack([D3, D5], axis=1)), table=coupling,
                             fit_error=errors, n_pairs=(n_p, n3, n5))


def _deviations(model: HullCushionStates, x, q, p_c):
    """(d (3,), x_p, x_m): the deviations (q - r_q, p_c - r_p) from the reference states and the fitted
    blocks' states."""
    n_p = model.n_pressure
    r = x[:N_REFERENCE]
    d = jnp.concatenate([q - r[:2], jnp.atleast_1d(p_c - r[2])])
    return d, x[N_REFERENCE:N_REFERENCE + n_p], x[N_REFERENCE + n_p:]


def _scattered(model: HullCushionStates, wave, t):
    """(V_D, E_D (2,)) [m^3, m] times the wave's complex amplitude A e^{i omega_e t} at time t [s], and that
    phasor: the scattered wave's volume and seal-line elevations are Re of the first two. ValueError for a
    wave that is not from ahead (the table holds head seas only)."""
    if wave.heading != "head":
        raise ValueError(f"the hull-cushion coupling holds head seas only; got heading = {wave.heading!r}")
    tab = model.table
    phasor = jnp.exp(1j * wave.omega_e * t) * wave.amplitude
    VD = _interp(wave.omega_e, tab.omega, tab.scattered_volume)
    ED = jnp.stack([_interp(wave.omega_e, tab.omega, tab.scattered_seal_elevation[:, j]) for j in range(2)])
    return VD * phasor, ED * phasor


def coupling_outputs(model: HullCushionStates, x, q, p_c, wave, t):
    """(Delta V_air [m^3], force (2,) [N, N m], elevation (2,) [m]) of the coupling at time t [s] from its
    states x (n_states,), the displacement q = (eta3, eta5) [m, rad], the cushion pressure p_c [Pa] and the
    incident `wave` (jaxses.waves.RegularWave): the air-volume change of the cushion, the hull force and
    moment, and the water elevation at the bow and stern seal lines (`HullCushionStates`)."""
    d, xp, xm = _deviations(model, x, q, p_c)
    return _outputs(model, d, xp, xm, *_scattered(model, wave, t))


def _outputs(model: HullCushionStates, d, xp, xm, VD, ED):
    """(Delta V_air, force (2,), elevation (2,)) from the deviations d, the states x_p, x_m and the scattered
    wave's (V_D, E_D) phasors of `_scattered` (`coupling_outputs`)."""
    yp = model.pressure_C @ xp + model.pressure_D * d[2]
    ym = model.motion_C @ xm + model.motion_D @ d[:2]
    return yp[0] + ym[0] - jnp.real(VD), yp[1:3], yp[3:5] + ym[1:3] + jnp.real(ED)


class CouplingResponse(eqx.Module):
    """The coupling at one (t, y) (`coupling_response`): volume Delta V_air [m^3], force (2,) [N, N m] and
    elevation (2,) [m] as `coupling_outputs`; their rates along the trajectory volume_rate [m^3/s] and
    elevation_rate (2,) [m/s]; state_rate: the states' derivative x' (n_states,)."""

    volume: jax.Array
    force: jax.Array
    elevation: jax.Array
    volume_rate: jax.Array
    elevation_rate: jax.Array
    state_rate: jax.Array


def coupling_response(model: HullCushionStates, x, q, p_c, v, wave, t) -> CouplingResponse:
    """Everything the right-hand side needs of the coupling at time t (`CouplingResponse`), from one
    evaluation: the outputs of `coupling_outputs`; the states' derivative r' = 0, x_p' = A_p x_p + B_p d_2,
    x_m' = A_m x_m + B_m d_{0,1}; the rates C x' + D_m v of the volume and elevation rows (D_p is zero there,
    so p_c' is not needed) plus the scattered wave's. v (2,) [m/s, rad/s]: the motion's velocity; the other
    arguments as in `coupling_outputs`."""
    d, xp, xm = _deviations(model, x, q, p_c)
    dxp = model.pressure_A @ xp + model.pressure_B * d[2]
    dxm = model.motion_A @ xm + model.motion_B @ d[:2]
    dyp = model.pressure_C @ dxp
    dym = model.motion_C @ dxm + model.motion_D @ v
    VD, ED = _scattered(model, wave, t)
    volume, force, elevation = _outputs(model, d, xp, xm, VD, ED)
    iw = 1j * wave.omega_e
    return CouplingResponse(volume=volume, force=force, elevation=elevation,
                            volume_rate=dyp[0] + dym[0] - jnp.real(iw * VD),
                            elevation_rate=dyp[3:5] + dym[1:3] + jnp.real(iw * ED),
                            state_rate=jnp.concatenate([jnp.zeros(N_REFERENCE), dxp, dxm]))
