"""The nonlinear SES equations: rigid body (Cummins), cushion and bag plenums, fans, leakage, seals.

State vector y (flat, float64; `StateLayout` says where each part lives):
    [eta3 (m), eta5 (rad), v3 = d eta3/dt (m/s), v5 (rad/s), p_c (Pa), p_s (Pa),
     q_fan_cushion (m^3/s, only with a fan lag), q_fan_bag (m^3/s, only with a fan lag),
     x_rad (radiation memory states of the fitted state-space kernel, docs/design.md 3.1),
     x_water (states of the water under the cushion, docs/design.md 3.2.1, only with
     cushion.free_surface = "dynamic"),
     x_coupling (states of the hull-cushion coupling, docs/design.md 3.2.3, only with
     cushion.hull_coupling: the calm equilibrium it is driven from, then the fitted states)]
Pressures are excess pressures over ambient. Equations (docs/design.md 3.1-3.4):
    (M + A_inf) v' = F_grav + F_hs + F_exc + F_cushion + F_seals - B_inf v - mu(t)
    V_c/(kappa (p_c + p_a)) p_c' + dV_c/dt = Q_fan,c + Q_s->c - Q_leak,bow - Q_leak,stern
    (V_c includes the water's response to p_c with dynamic water: D p_c + C_w x_water, whose memory part
    enters dV_c/dt as C_w (A_w x_water + B_w p_c); jaxses.cushion_water)
    V_s/(kappa (p_s + p_a)) p_s' + dV_s/dt = Q_fan,s - Q_s->c
The volumes depend on the pressures through the seal shapes, so the two pressure equations are solved
together as a 2x2 linear system for (p_c', p_s') with dV/dp from forward-mode differentiation.
Moments are about the origin, right-handed about +y (bow down positive): a vertical force F at earth
position x gives -x F.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .air import orifice_flow, smooth_gap, smooth_signed_sqrt
from .seals.bow_finger import BowSealResponse, bow_seal_response
from .seals.stern_bag import SternBagResponse, stern_bag_response
from .vessel import EXPERIMENTS, Vessel
from .waves import RegularWave

I_ETA3, I_ETA5, I_V3, I_V5, I_PC, I_PS = range(6)


class StateLayout(eqx.Module):
    """Where each part of the flat state lives (all static)."""

    fan_cushion_lag: bool = eqx.field(static=True)
    fan_bag_lag: bool = eqx.field(static=True)
    n_rad: int = eqx.field(static=True)
    n_water: int = eqx.field(static=True, default=0)
    n_coupling: int = eqx.field(static=True, default=0)

    @property
    def i_qfc(self):
        return 6

    @property
    def i_qfs(self):
        return 6 + int(self.fan_cushion_lag)

    @property
    def i_rad(self):
        return 6 + int(self.fan_cushion_lag) + int(self.fan_bag_lag)

    @property
    def i_water(self):
        return self.i_rad + self.n_rad

    @property
    def i_coupling(self):
        return self.i_water + self.n_water

    @property
    def size(self):
        return self.i_coupling + self.n_coupling

    def radiation_states(self, y):
        return y[self.i_rad:self.i_water]

    def water_states(self, y):
        return y[self.i_water:self.i_coupling]

    def coupling_states(self, y):
        return y[self.i_coupling:self.size]


def layout_of(vessel: Vessel) -> StateLayout:
    rad = vessel.hulls.radiation
    n_rad = 0 if rad is None else int(rad.ss_A.shape[0])
    water = vessel.cushion.water
    n_water = 0 if water is None else int(water.ss_A.shape[0])
    coupling = vessel.cushion.hull_coupling
    n_coupling = 0 if coupling is None else coupling.n_states
    return StateLayout(vessel.fan_cushion.dynamic, vessel.fan_bag.dynamic, n_rad, n_water, n_coupling)


class Forcing(eqx.Module):
    """What drives a run: an incident wave (amplitude 0 for calm water) and, for forced-oscillation
    experiments, imposed motions q(t) = hold + Re{q_hat exp(i omega t)} with q_hat = motion_amplitude[0]
    + i motion_amplitude[1] ((2, 2) real: real and imaginary parts of (eta3, eta5) [m, rad]; kept real so
    that the solver's arguments hold no complex numbers).

    mode (static): "free" (heave, pitch free), "captive" (held at `hold` = (eta3, eta5)), "forced".
    bag_guess: the stern-bag solution at the calm equilibrium (Equilibrium.bag_solution) to warm-start
    the bag solve at every right-hand-side evaluation, or None (full continuation solve each time).
    """

    wave: RegularWave
    hold: jax.Array
    motion_amplitude: jax.Array
    omega_forced: jax.Array
    bag_guess: jax.Array | None = None
    mode: str = eqx.field(static=True, default="free")

    @property
    def omega_e(self):
        """The frequency of the periodic steady state [rad/s]."""
        return self.omega_forced if self.mode == "forced" else self.wave.omega_e

    def motion(self, t, y):
        """(q, v): displacement (2,) and velocity (2,) at time t."""
        if self.mode == "free":
            return y[jnp.array([I_ETA3, I_ETA5])], y[jnp.array([I_V3, I_V5])]
        if self.mode == "captive":
            return self.hold, jnp.zeros(2)
        w = self.omega_forced
        c, s = jnp.cos(w * t), jnp.sin(w * t)
        re, im = self.motion_amplitude[0], self.motion_amplitude[1]
        q = self.hold + re * c - im * s
        v = w * (-re * s - im * c)
        return q, v

    @property
    def motion_hat(self):
        """Complex forced-motion amplitude (2,)."""
        return self.motion_amplitude[0] + 1j * self.motion_amplitude[1]

    def acceleration(self, t):
        w = self.omega_forced
        re, im = self.motion_amplitude[0], self.motion_amplitude[1]
        return -(w**2) * (re * jnp.cos(w * t) - im * jnp.sin(w * t))


def _static_g(vessel):
    try:
        return float(vessel.environment.g)
    except (TypeError, jax.errors.ConcretizationTypeError):  # traced: g is not a calibrated parameter
        return 9.81


def _real_pair(a):
    a = jnp.asarray(a, complex)
    return jnp.stack([jnp.real(a), jnp.imag(a)])


# The Forcing mode of each vessel experiment (jaxses.vessel.EXPERIMENTS): the one experiment-to-mode
# mapping, used by make_forcing, the calm-water equilibrium and the linear model's forcing.
EXPERIMENT_MODES = {"free": "free", "captive": "captive", "forced_heave": "forced", "forced_pitch": "forced"}
# The experiments a wave-response run (jaxses.response, raos, linear_raos, the calibration's models) models.
WAVE_EXPERIMENTS = tuple(e for e in EXPERIMENTS if EXPERIMENT_MODES[e] != "forced")


def experiment_mode(experiment: str) -> str:
    """The Forcing mode of a vessel experiment: "free" (heave and pitch free), "captive" (held) or "forced"
    (forced_heave, forced_pitch: imposed motions). ValueError naming the allowed experiments for any other
    name. Checked by tests/test_dynamics.py::test_experiment_modes."""
    if experiment not in EXPERIMENT_MODES:
        raise ValueError(f"experiment = {experiment!r} is unknown; allowed: {', '.join(EXPERIMENTS)}")
    return EXPERIMENT_MODES[experiment]


def wave_response_mode(vessel: Vessel) -> str:
    """The Forcing mode ("free" or "captive") of a wave-response run of `vessel`. The wave-response paths
    do not model forced oscillation: a forced experiment raises a ValueError naming vessel.experiment and
    the allowed values (a forced oscillation is run with `make_forcing(..., motion_amplitude=,
    omega_forced=)` and jaxses.simulate). Checked by tests/test_dynamics.py::test_experiment_modes."""
    mode = experiment_mode(vessel.experiment)
    if mode == "forced":
        raise ValueError(f"experiment = {vessel.experiment!r} is a forced-oscillation experiment; a wave "
                         f"response needs experiment = {' or '.join(repr(e) for e in WAVE_EXPERIMENTS)}")
    return mode


def make_forcing(vessel: Vessel, omega=1.0, amplitude=0.0, *, mode=None, heading="head", hold=None,
                 motion_amplitude=None, omega_forced=None, bag_guess=None) -> Forcing:
    env = vessel.environment
    wave = RegularWave(omega=jnp.asarray(omega, float), amplitude=jnp.asarray(amplitude, float),
                       speed=vessel.speed, depth=env.depth, heading=heading, g=_static_g(vessel))
    mode = mode or experiment_mode(vessel.experiment)
    return Forcing(wave=wave,
                   hold=jnp.zeros(2) if hold is None else jnp.asarray(hold, float),
                   motion_amplitude=jnp.zeros((2, 2)) if motion_amplitude is None
                   else _real_pair(motion_amplitude),
                   omega_forced=jnp.asarray(1.0 if omega_forced is None else omega_forced, float),
                   bag_guess=bag_guess, mode=mode)


# ----------------------------------------------------------------------------------------------------
# Seals and volumes


def seal_water_own(vessel: Vessel, p_c, water_memory):
    """The water's own elevation at the bow and stern seal lines (2,) [m] due to the cushion pressure p_c
    [Pa] (docs/design.md 3.2.1), on which the seals ride: with dynamic water zeta_e = water_memory +
    edge_instantaneous p_c, from its memory part water_memory (`water_line_memory`: edge_C x_water plus the
    hull-cushion coupling's elevations) [m]; with rigid water water_memory alone (zeros without a coupling);
    with the static surface -p_c/(2 rho_w g) at both (the mean of the static depression's two sides at an
    edge, the dynamic water's limit at U = 0, omega -> 0)."""
    if vessel.cushion.free_surface == "static":
        env = vessel.environment
        return jnp.full(2, -0.5 * p_c / (env.rho_water * env.g))
    if water_memory is None:
        return jnp.zeros(2)
    if vessel.cushion.water is None:
        return water_memory
    return water_memory + vessel.cushion.water.edge_instantaneous * p_c


def water_line_memory(vessel: Vessel, layout: StateLayout, y, forcing: Forcing | None = None, t=0.0,
                      coupling_elevation=None):
    """m (2,) [m]: the memory part of the water's own elevation at the bow and stern seal lines from the
    state y: with dynamic water edge_C x_water (docs/design.md 3.2.1), plus with a hull-cushion coupling its
    elevations (docs/design.md 3.2.3): `coupling_elevation` where the caller has them (`rhs_terms`, from
    `jaxses.hull_cushion.coupling_response`), else `jaxses.hull_cushion.coupling_outputs` at time t [s] with
    the forcing's motion and wave (without a forcing, the state's own displacement in calm water); None with
    neither. The seals ride on incident wave + m + edge_instantaneous p_c (`seal_water_own`); its rate along
    a trajectory is computed by `rhs_terms`."""
    if not (layout.n_water or layout.n_coupling):
        return None
    m = jnp.zeros(2)
    if layout.n_water:
        m = m + vessel.cushion.water.edge_C @ layout.water_states(y)
    if layout.n_coupling:
        if coupling_elevation is None:
            from .hull_cushion import coupling_outputs

            calm = RegularWave(omega=jnp.asarray(1.0), amplitude=jnp.asarray(0.0), speed=vessel.speed)
            q = y[jnp.array([I_ETA3, I_ETA5])] if forcing is None else forcing.motion(t, y)[0]
            coupling_elevation = coupling_outputs(vessel.cushion.hull_coupling, layout.coupling_states(y), q,
                                                  y[I_PC], calm if forcing is None else forcing.wave, t)[2]
        m = m + coupling_elevation
    return m


def seal_states(vessel: Vessel, q, p, t, wave: RegularWave, bag_guess=None, bag_iterations=None,
                water_memory=None):
    """Bow finger seal and stern bag responses at displacement q = (eta3, eta5), pressures p = (p_c, p_s).
    bag_guess (N_UNKNOWNS = 9,): scaled bag unknowns of a nearby state to warm-start the bag Newton solve with
    bag_iterations iterations (jaxses.seals.stern_bag.stern_bag_response). The seals' water lines are the
    incident wave's height and slope at the attachments (docs/design.md 3.4) plus, with dynamic water, the
    water's own seal-line elevation `seal_water_own(vessel, p_c, water_memory)` (its height only; water_memory
    from `water_line_memory`; the static surface's depression needs none)."""
    xs = vessel.stern_seal.x_front
    own = seal_water_own(vessel, p[0], water_memory)
    bow = bow_seal_state(vessel, q, p[0], t, wave, own[0])
    bag = stern_bag_response(vessel.stern_seal, q[0], q[1], p[0], p[1], wave.elevation(xs, t) + own[1],
                             wave.slope(xs, t), vessel.cushion.beam, guess=bag_guess, iterations=bag_iterations)
    return bow, bag


def bow_seal_state(vessel: Vessel, q, p_c, t, wave: RegularWave, own_elevation):
    """The bow finger seal's response (jaxses.seals.bow_finger.bow_seal_response) at displacement q, cushion
    pressure p_c [Pa] and time t [s], on the water line of `seal_states`: the incident wave's height and
    slope at the attachment plus the water's own elevation there, own_elevation [m] (`seal_water_own`'s
    first entry). Cheap: no implicit solve (the simulator's bow wet-deck event calls it at every step)."""
    xb = vessel.bow_seal.x_attach
    return bow_seal_response(vessel.bow_seal, q[0], q[1], p_c, wave.elevation(xb, t) + own_elevation,
                             wave.slope(xb, t), vessel.cushion.beam, vessel.leakage.gap_smoothing)


def plenum_volumes(vessel: Vessel, q, p, t, wave: RegularWave, seals=None, bag_guess=None, water_memory=None):
    """(V_c, V_s) [m^3] (docs/design.md 3.2).

    V_c = B_c int_{x_s}^{x_b} (z_d + eta3 - x eta5 - zeta_in) dx - B_c (A_bow + A_bag) + C_d p_c
          [+ A_c p_c/(rho g)],
    with the incident-wave integral in closed form, A_bow/A_bag the x-z areas that the seals cut out of the
    cushion prism, C_d the diaphragm compliance, and the last term only for the quasi-static free-surface
    model. With dynamic water the instantaneous part D p_c of its response is included here (the memory
    part C_w x_water, which depends on the state, is added by `rhs_terms`). `seals` = (bow, bag) responses
    if already solved at (q, p, t) (else solved here, on the water lines of `seal_states` with water_memory).
    """
    bow, bag = seal_states(vessel, q, p, t, wave, bag_guess, water_memory=water_memory) if seals is None else seals
    B, xs, xb = vessel.cushion.beam, vessel.x_stern, vessel.x_bow
    L = xb - xs
    xc = 0.5 * (xs + xb)
    v_c = B * L * (vessel.cushion.deck_height + q[0] - xc * q[1]) - wave.volume_rectangle(xs, xb, B, t)
    v_c = v_c - B * (bow.cushion_area + bag.cushion_area) + vessel.cushion.diaphragm_compliance * p[0]
    if vessel.cushion.free_surface == "static":
        env = vessel.environment
        v_c = v_c + B * L * p[0] / (env.rho_water * env.g)
    elif vessel.cushion.free_surface == "dynamic":
        v_c = v_c + vessel.cushion.water.instantaneous * p[0]
    return jnp.stack([v_c, bag.volume])


def volumes_and_derivatives(vessel: Vessel, q, p, t, wave: RegularWave, bag_guess=None, bag_iterations=None,
                            water_memory=None, water_memory_rate=None):
    """Volumes (2,), their Jacobian d(V_c, V_s)/d(eta3, eta5, p_c, p_s, t) (2, 5), the seal responses and
    the Jacobian of the bag's scaled unknowns d u_bag/d(eta3, eta5, p_c, p_s, t) (9, 5), from ONE seal
    solve (forward mode through the implicit seal solutions). With dynamic water (water_memory and its
    rate water_memory_rate from `water_line_memory`) both Jacobians get a sixth column: the derivative
    along the seal lines' moving water memory, dV/dm m' (the water part of dV/dt at fixed q, p, t)."""
    moving = water_memory is not None

    def fn(z):
        mem = water_memory + z[5] * water_memory_rate if moving else None
        seals = seal_states(vessel, z[:2], z[2:4], z[4], wave, bag_guess, bag_iterations, mem)
        vol = plenum_volumes(vessel, z[:2], z[2:4], z[4], wave, seals)
        return jnp.concatenate([vol, seals[1].solution]), seals

    z = jnp.concatenate([q, p, jnp.atleast_1d(t)] + ([jnp.zeros(1)] if moving else []))
    jac, seals = jax.jacfwd(fn, has_aux=True)(z)
    return plenum_volumes(vessel, q, p, t, wave, seals), jac[:2], seals, jac[2:]


class Diagnostics(eqx.Module):
    """Everything a run records at each output time (units in the names' docstring below).

    eta (2,) [m, rad]; p (2,) [Pa]; force_z [N] and moment_y [N m]: the sum of all external forces on the
    hull (gravity, hydrostatics, waves, radiation, cushion, seals) = what a captive rig measures with the
    opposite sign. Resistance terms (docs/design.md 3.6; `resistance_terms`), all [N], + = drag:
    r_cushion: p_c B_c (zeta_b - zeta_s) (paper eq. 4) with the total water elevation where the cushion
    air meets the water; r_momentum: the momentum flux of the leaking air and of the fans' intake;
    r_seals: -F_x,stern - F_x,bow - p_c A_d eta5 (paper eq. 6); r_gap, r_bag: the terms of
    r_seals = r_cushion + r_gap + r_bag; r_cushion_water: the part of r_cushion from the water's own
    seal-line elevations (dynamic water). zeta_seal (2,) [m]: the total water
    elevation at the bow and stern contact points, x_seal (2,) [m] their abscissae.
    gap_bow, gap_stern [m] (smoothed); q_leak_bow, q_leak_stern, q_bag_to_cushion, q_fan_cushion,
    q_fan_bag [m^3/s]; volumes (2,) [m^3]; bag_converged (bool).
    """

    eta: jax.Array
    p: jax.Array
    force_z: jax.Array
    moment_y: jax.Array
    r_cushion: jax.Array
    r_seals: jax.Array
    r_momentum: jax.Array
    r_cushion_water: jax.Array
    r_gap: jax.Array
    r_bag: jax.Array
    zeta_seal: jax.Array
    x_seal: jax.Array
    gap_bow: jax.Array
    gap_stern: jax.Array
    q_leak_bow: jax.Array
    q_leak_stern: jax.Array
    q_bag_to_cushion: jax.Array
    q_fan_cushion: jax.Array
    q_fan_bag: jax.Array
    volumes: jax.Array
    bag_converged: jax.Array


class RhsTerms(eqx.Module):
    """The terms of the right-hand side at (t, y) (`rhs_terms`), shared by `rhs`, the diagnostics and the
    calm-water equilibrium (docs/design.md 3.1-3.4).

    q, v (2,): displacement and velocity [m, rad; m/s, rad/s]; p (2,): plenum pressures (p_c, p_s) [Pa];
    bow, bag: the seal responses; vol (2,): plenum volumes (V_c, V_s) [m^3] (with the water's memory part);
    dvol (2, 5): their derivatives d(V_c, V_s)/d(eta3, eta5, p_c, p_s, t) [m^2, m^3/rad, m^3/Pa, m^3/s],
    with dynamic water a sixth column dV/dm m' [m^3/s] (the seal lines' moving water memory), and dsol
    (9, 5 or 6) the same of the bag's scaled unknowns (only with volume derivatives, else None;
    `volumes_and_derivatives`); seal_water (2,) [m]: the dynamic water's own
    elevation at the bow and stern seal lines, on which the seals ride (`seal_water_own`: zeros for rigid
    water; with a hull-cushion coupling its elevations included); dx_water: the water states' rate x_water'
    (None without dynamic water); coupling: the hull-cushion coupling's `jaxses.hull_cushion.CouplingResponse`
    (None without one; its volume is in vol, its hull force in forces); flows [m^3/s]: q_fc,
    q_fs (cushion and bag fans), q_bow, q_stern (leakage under the seals), q_sc (bag to cushion); gap_b,
    gap_s [m]: the smoothed bow and stern seal gaps; forces (2,) = (F_z [N], M_y [N m]) on the vessel
    (gravity, hydrostatics, waves, cushion, seals, the hull-cushion coupling; no radiation)."""

    q: jax.Array
    v: jax.Array
    p: jax.Array
    bow: BowSealResponse
    bag: SternBagResponse
    vol: jax.Array
    dvol: jax.Array | None
    dsol: jax.Array | None
    seal_water: jax.Array
    dx_water: jax.Array | None
    coupling: eqx.Module | None
    q_fc: jax.Array
    q_fs: jax.Array
    q_bow: jax.Array
    q_stern: jax.Array
    q_sc: jax.Array
    gap_b: jax.Array
    gap_s: jax.Array
    forces: jax.Array


def rhs_terms(vessel: Vessel, layout: StateLayout, forcing: Forcing, t, y, with_volume_derivatives=False,
              bag_guess=None, bag_iterations=None) -> RhsTerms:
    """The terms of the right-hand side at (t, y) (`RhsTerms`: one seal solve). dvol and dsol are computed
    only with_volume_derivatives (else None). bag_guess overrides forcing.bag_guess (a guess carried along
    the trajectory, see rhs_with_bag_guess)."""
    env, lk = vessel.environment, vessel.leakage
    wave = forcing.wave
    q, v = forcing.motion(t, y)
    p = y[jnp.array([I_PC, I_PS])]
    guess = forcing.bag_guess if bag_guess is None else bag_guess
    dsol = None
    coupling = None
    if layout.n_coupling:
        from .hull_cushion import coupling_response

        # the hull-cushion coupling (docs/design.md 3.2.3): air volume, hull force, seal-line elevations, rates
        coupling = coupling_response(vessel.cushion.hull_coupling, layout.coupling_states(y), q, p[0], v, wave, t)
    mem = water_line_memory(vessel, layout, y, forcing, t, None if coupling is None else coupling.elevation)
    dx_water, mem_rate = None, None
    if layout.n_water:
        from .cushion_water import water_state_derivative

        # x_water' (docs/design.md 3.2.1): the water states' rate, its seal-line part and (rhs) its volume part
        dx_water = water_state_derivative(vessel.cushion.water, layout.water_states(y), p[0])
        mem_rate = vessel.cushion.water.edge_C @ dx_water
    if coupling is not None:
        mem_rate = coupling.elevation_rate if mem_rate is None else mem_rate + coupling.elevation_rate
    if with_volume_derivatives:
        vol, dvol, (bow, bag), dsol = volumes_and_derivatives(vessel, q, p, t, wave, guess, bag_iterations,
                                                              mem, mem_rate)
    else:
        bow, bag = seal_states(vessel, q, p, t, wave, guess, bag_iterations, mem)
        vol = plenum_volumes(vessel, q, p, t, wave, (bow, bag))
        dvol = None
    if layout.n_water:
        # memory part of the water's response to p_c (docs/design.md 3.2.1)
        vol = vol.at[0].add(vessel.cushion.water.ss_C @ layout.water_states(y))
    if coupling is not None:
        vol = vol.at[0].add(coupling.volume)

    # Fans (docs/design.md 3.3), static characteristic or first-order lag state.
    q_fc = y[layout.i_qfc] if layout.fan_cushion_lag else vessel.fan_cushion.static_flow(p[0])
    q_fs = y[layout.i_qfs] if layout.fan_bag_lag else vessel.fan_bag.static_flow(p[1])
    # Leakage (docs/design.md 3.3): smoothed gaps under the seals and the bag feed holes.
    B = vessel.cushion.beam
    gap_b = smooth_gap(bow.clearance, lk.gap_smoothing)
    gap_s = smooth_gap(bag.clearance, lk.gap_smoothing)
    q_bow = orifice_flow(lk.bow_coefficient, B * gap_b, p[0], env.rho_air, lk.pressure_smoothing)
    q_stern = orifice_flow(lk.stern_coefficient, B * gap_s, p[0], env.rho_air, lk.pressure_smoothing)
    q_sc = orifice_flow(lk.bag_orifice_coefficient, lk.bag_orifice_area, p[1] - p[0], env.rho_air,
                        lk.pressure_smoothing)

    # Forces and moments about the origin (docs/design.md 3.1; body point (xb, zb) sits at x = xb + zb eta5).
    rho_g = env.rho_water * env.g
    h = vessel.hulls
    immersion = h.section_area - h.waterline_beam * (q[0] - h.x * q[1])
    f_hs = rho_g * jnp.sum(h.weights * immersion)
    m_hs = -rho_g * jnp.sum(h.weights * h.x * immersion) - rho_g * h.volume * h.z_buoyancy * q[1]
    weight = vessel.weight
    m_grav = weight * vessel.body.z_cg * q[1]
    f_cush, m_cush, _ = deck_pressure_load(vessel, p[0], q[1])
    f_exc, m_exc = excitation(vessel, wave, t)

    fz = -weight + f_hs + f_exc + f_cush + bow.Fz + bag.Fz
    my = m_grav + m_hs + m_exc + m_cush + bow.My + bag.My
    forces = jnp.stack([fz, my])
    if coupling is not None:
        forces = forces + coupling.force
    return RhsTerms(q=q, v=v, p=p, bow=bow, bag=bag, vol=vol, dvol=dvol, dsol=dsol,
                    seal_water=seal_water_own(vessel, p[0], mem), dx_water=dx_water, coupling=coupling,
                    q_fc=q_fc, q_fs=q_fs,
                    q_bow=q_bow, q_stern=q_stern, q_sc=q_sc, gap_b=gap_b, gap_s=gap_s, forces=forces)


def deck_pressure_load(vessel: Vessel, p_c, pitch):
    """(F_z, M_y, F_x) [N, N m, N]: the cushion pressure's load on the wet deck (docs/design.md 3.1, paper
    eq. 6), linear in the pitch angle eta5 [rad] (bow down positive):

        F_z = p_c A_c,   F_x = p_c A_c eta5 (forward),   M_y = z F_x - x F_z = -x_c p_c A_c,

    a force p_c A_c along the deck's body-fixed normal at the deck centroid (x_c, z_d). The moment of a
    body-fixed force about the origin does not change when the body pitches: the horizontal component's
    moment z_d p_c A_c eta5 cancels the shift z_d eta5 of the point of action. p_c [Pa] gauge.
    Checked by tests/test_dynamics.py::test_deck_pressure_load_is_the_rotated_body_force."""
    f_z = p_c * vessel.cushion_area
    return f_z, -vessel.cushion_centroid * f_z, f_z * pitch


def excitation(vessel: Vessel, wave: RegularWave, t):
    """Wave excitation on the hulls (docs/design.md 3.1): Re{X A exp(i omega_e t)} from the hull
    coefficients, or, with hydro = "none", the Froude-Krylov force of wall-sided hulls,
    dF_z = rho g b(x) exp(-k d(x)) zeta(x, t) dx (pressure at the keel)."""
    rad = vessel.hulls.radiation
    if rad is not None:
        from .radiation import excitation_coefficients, excitation_frequency

        X = excitation_coefficients(rad, excitation_frequency(rad, wave.omega, wave.omega_e))
        f = jnp.real(X * wave.amplitude * jnp.exp(1j * wave.omega_e * t))
        return f[0], f[1]
    env, h = vessel.environment, vessel.hulls
    dfz = env.rho_water * env.g * h.waterline_beam * jnp.exp(-wave.k * h.draft) * wave.elevation(h.x, t)
    return jnp.sum(h.weights * dfz), -jnp.sum(h.weights * h.x * dfz)


def mass_matrix(vessel: Vessel):
    """M_rb + A_inf (2x2) [kg, kg m, kg m^2]."""
    m = jnp.diag(jnp.stack([vessel.body.mass, vessel.body.pitch_inertia]))
    rad = vessel.hulls.radiation
    return m if rad is None else m + rad.A_inf


def rhs(t, y, args, memory_force=None):
    """dy/dt of the full nonlinear model (diffrax signature, args = (vessel, layout, forcing)).
    memory_force (2,) [N, N m], subtracted from the forces: the directly evaluated radiation convolution
    scaled by hulls.damping_scale plus the forward-speed restoring C_inf (eta - eta_0), given by the
    fixed-step direct-convolution integrator (jaxses.simulate.simulate_direct, whose vessel has no
    state-space radiation states); None (default) for none."""
    return rhs_with_bag_guess(t, y, args, memory_force=memory_force)[0]


def rhs_with_bag_guess(t, y, args, bag_guess=None, bag_iterations=None, memory_force=None):
    """(dy/dt, du/dt, u): the right-hand side with the stern-bag solve warm-started from `bag_guess`
    (default forcing.bag_guess), and the rate of the bag's scaled unknowns along the trajectory,
    du/dt = du/dq q' + du/dp p' + du/dt|_q,p (implicit function theorem through the bag solve). A time
    integration that carries u as extra states (jaxses.simulate) keeps the guess within one step of
    the solution, so a few Newton iterations suffice and the solve follows the contact branch.
    u (9,) is the bag solution found at (t, y). memory_force as in `rhs`."""
    vessel, layout, forcing = args
    ev = rhs_terms(vessel, layout, forcing, t, y, with_volume_derivatives=True, bag_guess=bag_guess,
                   bag_iterations=bag_iterations)
    v, p = ev.v, ev.p

    # Rigid body (Cummins, docs/design.md 3.1).
    rad = vessel.hulls.radiation
    forces = ev.forces
    dy_rad = None
    if rad is not None:
        from .radiation import memory_state_derivative, radiation_force_state_space

        x_r = layout.radiation_states(y)
        forces = forces - radiation_force_state_space(rad, x_r, v, vessel.hulls.damping_scale)
        dy_rad = memory_state_derivative(rad, x_r, v) if layout.n_rad else None
    if memory_force is not None:
        forces = forces - memory_force
    if forcing.mode == "free":
        accel = jnp.linalg.solve(mass_matrix(vessel), forces)
        dq, dv = v, accel
    else:
        dq, dv = jnp.zeros(2), jnp.zeros(2)

    # Plenums (docs/design.md 3.2): solve the 2x2 system for (p_c', p_s').
    dvol = ev.dvol
    dvol_motion = dvol[:, :2] @ v + jnp.sum(dvol[:, 4:], axis=1)   # t, and the seal lines' water memory
    if layout.n_water:
        # the rate C_w x_water' of the water's memory volume (docs/design.md 3.2.1)
        dvol_motion = dvol_motion.at[0].add(vessel.cushion.water.ss_C @ ev.dx_water)
    if layout.n_coupling:
        dvol_motion = dvol_motion.at[0].add(ev.coupling.volume_rate)   # docs/design.md 3.2.3
    net_flow = jnp.stack([ev.q_fc + ev.q_sc - ev.q_bow - ev.q_stern, ev.q_fs - ev.q_sc])
    dp = jnp.linalg.solve(_compliance_matrix(vessel, ev), net_flow - dvol_motion)

    parts = [dq, dv, dp]
    if layout.fan_cushion_lag:
        parts.append(jnp.atleast_1d(vessel.fan_cushion.lag_rate(y[layout.i_qfc], p[0])))
    if layout.fan_bag_lag:
        parts.append(jnp.atleast_1d(vessel.fan_bag.lag_rate(y[layout.i_qfs], p[1])))
    if dy_rad is not None:
        parts.append(dy_rad)
    if layout.n_water:
        parts.append(ev.dx_water)
    if layout.n_coupling:
        parts.append(ev.coupling.state_rate)
    dsol = ev.dsol
    du = dsol @ jnp.concatenate([v, dp, jnp.ones(dsol.shape[1] - 4)])
    return jnp.concatenate(parts), du, ev.bag.solution


def _compliance_matrix(vessel: Vessel, ev):
    """The plenums' compliance M = diag(V / (kappa (p + p_a))) + dV/dp (2, 2) [m^3/Pa] at a `rhs_terms`
    result with volume derivatives: M (p_c', p_s') = net inflow - dV/dt at fixed pressures (docs/design.md 3.2)."""
    env = vessel.environment
    return jnp.diag(ev.vol / (env.kappa * (ev.p + env.p_atm))) + ev.dvol[:, 2:4]


def plenum_compliance(t, y, args):
    """The compliance matrix M (2, 2) [m^3/Pa] of the plenum equations at (t, y) (`_compliance_matrix`);
    the linear model's exact water term enters through M^{-1} (jaxses.linear)."""
    vessel, layout, forcing = args
    ev = rhs_terms(vessel, layout, forcing, t, y, with_volume_derivatives=True)
    return _compliance_matrix(vessel, ev)


def _arc_point(p0, e, length, kappa, s):
    """Point at arc length s [m] along a circular arc from p0 (x, z) [m] of length `length` [m], chord
    direction e (unit) and curvature kappa [1/m] (the stern bag's arcs, docs/design.md 3.4.2):
    p0 + s sinc(kappa s/2) R(kappa (length - s)/2) e, R the counter-clockwise rotation."""
    ang = 0.5 * kappa * (length - s)
    c, sn = jnp.cos(ang), jnp.sin(ang)
    f = s * jnp.sinc(0.5 * kappa * s / jnp.pi)
    return p0[0] + f * (c * e[0] - sn * e[1]), p0[1] + f * (sn * e[0] + c * e[1])


def _unit(v):
    n = jnp.sqrt(v[0] ** 2 + v[1] ** 2)
    return v[0] / n, v[1] / n


def bag_water_point(vessel: Vessel, bag):
    """(x, z) [m] (earth) of the stern bag's membrane point where the cushion air meets the water: the
    forward end of the front span's flat when the front span lies on the water (contact_length_front >
    0), else the lower of the front arc's lowest point and the aft arc's lowest point (the forward end of
    the aft flat in contact, the leakage gap's point when clear), rebuilt from the bag response's arcs
    (docs/design.md 3.4.2-3.4.4). Checked by tests/test_dynamics.py::test_seal_water_points."""
    sl = bag.water_slope
    nrm = jnp.sqrt(1.0 + sl**2)
    e_w = (1.0 / nrm, sl / nrm)
    j, a, c = (bag.x_J, bag.z_J), (bag.x_A, bag.z_A), (bag.x_C, bag.z_C)
    lff = bag.contact_length_front
    l_aft = bag.contact_length - lff
    seal = vessel.stern_seal
    lr = seal.length_aft - l_aft
    ea = _unit((c[0] + l_aft * e_w[0] - j[0], c[1] + l_aft * e_w[1] - j[1]))
    t1 = _arc_point(j, ea, lr, bag.kappa_aft, bag.s_bottom)
    lfr = seal.length_front - lff
    ef = _unit((j[0] + lff * e_w[0] - a[0], j[1] + lff * e_w[1] - a[1]))
    tf = _arc_point(a, ef, lfr, bag.kappa_front, bag.s_front)

    def height(pt):
        return pt[1] - (bag.water_height + sl * (pt[0] - bag.x_ref))

    front = (lff > 0) | (height(tf) < height(t1))
    return jnp.where(front, tf[0], t1[0]), jnp.where(front, tf[1], t1[1])


def resistance_terms(vessel: Vessel, layout: StateLayout, forcing: Forcing, t, y, ev):
    """The air cushion's resistance terms at (t, y) [N], + = drag (docs/design.md 3.6), from a `rhs_terms`
    result ev. A dict:

    r_cushion = p_c B_c (zeta_b - zeta_s)                                               (paper eq. 4)
        zeta_b = z_w,b(x_E) + zeta_e,b,  zeta_s = z_w,s(x_L) + zeta_e,s: the total water elevation where
        the cushion air meets the water, x_E the bow plate's effective lower end (the finger tip, or where
        the fingers meet the water), x_L the bag's water point (`bag_water_point`); z_w + zeta_e the seals'
        water lines: z_w the incident wave about each attachment (docs/design.md 3.4) and zeta_e the
        water's own response to p_c at the bow and stern seal lines (`seal_water_own`: dynamic water,
        docs/design.md 3.2.1, steady cushion wave included; the same -p_c/(2 rho_w g) at both for the
        static surface, zero for the rigid one);
    r_momentum = rho_a (v Q_leak,bow - v Q_leak,stern + U (Q_fan,c + Q_fan,s)),  v = sqrt(2/rho_a)
        ssqrt(p_c): the forward jet under the bow seal and the aft one under the stern seal, and the
        intake of still air by the fans (ram drag); the cushion air's momentum balance gives the force on
        the vessel as r_cushion + r_momentum;
    r_seals = -F_x,stern,connection - F_x,bow - p_c A_c eta5                            (paper eq. 6)
    and the exact decomposition r_seals = r_cushion + r_gap + r_bag (the seals ride on the water lines
    that eq. 4 uses, so nothing else enters):
    r_cushion_water = p_c B_c (zeta_e,b - zeta_e,s): the part of r_cushion from the water's own waves
        (a part of r_cushion, not a further term);
    r_gap = p_c B_c [(z_E - zeta_b(x_E)) - (z_J - zeta_s(x_L)) + (z_front - z_attach)]: the cushion pressure
        on the faces of the model's cushion that belong to no body: below the bow plate's end (the leakage
        gap when the fingers clear the water) and between the bag's web junction J (where the front span,
        the only bag surface the model loads with p_c, ends) and the water at x_L (the aft lobe there has
        ambient pressure outside in the lobe model); and a step of the wet deck between the attachments;
    r_bag = -p_s B_c (z_A - z_C) + B_c (s/sqrt(1 + s^2)) (p_s (l + l_f) - p_c l_f): the bag pressure on
        the hull inside the bag (A -> W -> C; not part of the connection forces) and the water's normal
        force on the bag's flats (lengths l aft, l_f front, water slope s).
    Also zeta_seal (2,) [m] and x_seal (2,) [m]. Checked by tests/test_dynamics.py (the decomposition at
    states in and out of water contact, the contact points)."""
    env = vessel.environment
    wave = forcing.wave
    p_c, p_s = ev.p[0], ev.p[1]
    bow, bag = ev.bow, ev.bag
    B = vessel.cushion.beam
    xb = vessel.bow_seal.x_attach

    ze = ev.seal_water

    def bow_line(x):
        # the bow seal's water line (`seal_states`): incident wave about the attachment + the water's own
        return wave.elevation(xb, t) + ze[0] + wave.slope(xb, t) * (x - xb)

    x_l, _ = bag_water_point(vessel, bag)
    line_s = bag.water_height + bag.water_slope * (x_l - bag.x_ref)   # the bag's (incident + own) line
    zeta = jnp.stack([bow_line(bow.x_end), line_s])
    r_cushion = p_c * B * (zeta[0] - zeta[1])
    r_cw = p_c * B * (ze[0] - ze[1])
    step = vessel.stern_seal.z_front - vessel.bow_seal.z_attach
    r_gap = p_c * B * ((bow.z_end - bow_line(bow.x_end)) - (bag.z_J - line_s) + step)
    sl = bag.water_slope
    lff = bag.contact_length_front
    r_bag = (-p_s * B * (bag.z_A - bag.z_C)
             + B * sl / jnp.sqrt(1.0 + sl**2) * (p_s * bag.contact_length - p_c * lff))
    v_jet = jnp.sqrt(2.0 / env.rho_air) * smooth_signed_sqrt(p_c, vessel.leakage.pressure_smoothing)
    r_mom = env.rho_air * (v_jet * (ev.q_bow - ev.q_stern) + vessel.speed * (ev.q_fc + ev.q_fs))
    r_seals = -bag.Fx_connection - bow.Fx - deck_pressure_load(vessel, p_c, ev.q[1])[2]
    return dict(r_cushion=r_cushion, r_momentum=r_mom, r_seals=r_seals, r_cushion_water=r_cw, r_gap=r_gap,
                r_bag=r_bag, zeta_seal=zeta, x_seal=jnp.stack([bow.x_end, x_l]))


def diagnostics(t, y, args, bag_guess=None, bag_iterations=None, memory_force=None) -> Diagnostics:
    """The recorded quantities at (t, y), args = (vessel, layout, forcing) (docs/design.md 3.6 for the
    resistance terms); memory_force as in `rhs`."""
    vessel, layout, forcing = args
    ev = rhs_terms(vessel, layout, forcing, t, y, bag_guess=bag_guess, bag_iterations=bag_iterations)
    q, v, p = ev.q, ev.v, ev.p
    forces = ev.forces
    if memory_force is not None:
        forces = forces - memory_force
    rad = vessel.hulls.radiation
    if rad is not None:
        from .radiation import radiation_force_state_space

        forces = forces - radiation_force_state_space(rad, layout.radiation_states(y), v, vessel.hulls.damping_scale)
        if forcing.mode == "forced":
            forces = forces - rad.A_inf @ forcing.acceleration(t)
    res = resistance_terms(vessel, layout, forcing, t, y, ev)
    vol = ev.vol
    return Diagnostics(eta=q, p=p, force_z=forces[0], moment_y=forces[1], **res, gap_bow=ev.gap_b,
                       gap_stern=ev.gap_s, q_leak_bow=ev.q_bow, q_leak_stern=ev.q_stern,
                       q_bag_to_cushion=ev.q_sc, q_fan_cushion=ev.q_fc, q_fan_bag=ev.q_fs,
                       volumes=vol, bag_converged=ev.bag.converged)
