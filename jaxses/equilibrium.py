"""Calm-water equilibrium: sinkage, trim, cushion and bag pressures (docs/design.md 3.1-3.4, 3.8).

Unknowns u = (eta3 [m], eta5 [rad], p_c [Pa], p_s [Pa]) (captive: only p_c, p_s; the model is held at
eta = 0, the design reference). Residuals, all with the vessel at rest in calm water:
    F_z(u) = 0, M_y(u) = 0                  weight, buoyancy, cushion lift and seal forces balance;
    Q_fan,c + Q_s->c - Q_bow - Q_stern = 0  the cushion fan and the bag feed the leakage exactly;
    Q_fan,s - Q_s->c = 0                    the bag fan feeds the bag-to-cushion flow.
Solved by Newton (optimistix) on scaled unknowns; gradients with respect to vessel parameters come
from the implicit function theorem (optimistix.ImplicitAdjoint), never from unrolled iterations.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import optimistix as optx

from .dynamics import I_PC, I_PS, experiment_mode, layout_of, make_forcing, rhs_terms
from .vessel import Vessel


class Equilibrium(eqx.Module):
    """Calm-water equilibrium: heave (sinkage, + up) [m], pitch (trim, + bow down) [rad], p_c, p_s [Pa],
    flows [m^3/s] (fan cushion, fan bag, leak bow, leak stern, bag->cushion), seal gaps [m], lift/weight
    [-] (p_c A_c / (M g)), the stern-bag solution there (warm start of the bag solve during runs),
    max |residual| (scaled) and `converged` (bool)."""

    heave: jax.Array
    pitch: jax.Array
    p_c: jax.Array
    p_s: jax.Array
    q_fan_cushion: jax.Array
    q_fan_bag: jax.Array
    q_leak_bow: jax.Array
    q_leak_stern: jax.Array
    q_bag_to_cushion: jax.Array
    gap_bow: jax.Array
    gap_stern: jax.Array
    lift_to_weight: jax.Array
    bag_solution: jax.Array
    residual: jax.Array
    converged: jax.Array

    @property
    def eta(self):
        return jnp.stack([self.heave, self.pitch])

    @property
    def p(self):
        return jnp.stack([self.p_c, self.p_s])


def _scales(vessel: Vessel):
    L = vessel.cushion_length
    zd = vessel.cushion.deck_height
    p0 = vessel.fan_cushion.pressure0
    q0 = vessel.fan_cushion.flow0
    W = vessel.weight
    return L, zd, p0, q0, W


def state_at_rest(vessel, eta, p, layout):
    """The state vector (layout.size,) of `vessel` at rest at displacement eta = (eta3 [m], eta5 [rad]) and
    plenum pressures p = (p_c, p_s) [Pa]: velocities zero, lagged fan flows at their static values
    Q(p) [m^3/s], radiation states zero, the water states under the cushion at their steady response
    to p_c (docs/design.md 3.2.1), and a hull-cushion coupling at rest with (eta, p_c) its reference
    (docs/design.md 3.2.3). The calm equilibrium and the start of every run use it."""
    y = jnp.zeros(layout.size)
    y = y.at[0].set(eta[0]).at[1].set(eta[1]).at[I_PC].set(p[0]).at[I_PS].set(p[1])
    if layout.fan_cushion_lag:
        y = y.at[layout.i_qfc].set(vessel.fan_cushion.static_flow(p[0]))
    if layout.fan_bag_lag:
        y = y.at[layout.i_qfs].set(vessel.fan_bag.static_flow(p[1]))
    if layout.n_water:
        from .cushion_water import water_steady_state

        # the water under the cushion at rest under the steady p_c (docs/design.md 3.2.1)
        y = y.at[layout.i_water:layout.i_coupling].set(water_steady_state(vessel.cushion.water, p[0]))
    if layout.n_coupling:
        # the hull-cushion coupling's reference: this state itself (docs/design.md 3.2.3)
        y = y.at[layout.i_coupling:layout.i_coupling + 3].set(jnp.stack([eta[0], eta[1], p[0]]))
    return y


def residuals(vessel: Vessel, eta, p):
    """(r, terms): the scaled residuals r = (F_z/W, M_y/(W L), flow balances / Q0) at rest in calm water, and
    the right-hand side's terms there (jaxses.dynamics.RhsTerms)."""
    layout = layout_of(vessel)
    forcing = make_forcing(vessel, amplitude=0.0, mode="captive", hold=eta)
    y = state_at_rest(vessel, eta, p, layout)
    ev = rhs_terms(vessel, layout, forcing, jnp.asarray(0.0), y)
    L, _, _, q0, W = _scales(vessel)
    f = ev.forces
    r_c = ev.q_fc + ev.q_sc - ev.q_bow - ev.q_stern
    r_s = ev.q_fs - ev.q_sc
    return jnp.stack([f[0] / W, f[1] / (W * L), r_c / q0, r_s / q0]), ev


def equilibrium(vessel: Vessel, *, captive=None, rtol=1e-12, atol=1e-12, max_steps=64) -> Equilibrium:
    """Solve the calm-water equilibrium of `vessel`: held at eta = 0 when captive (default: when the
    experiment's mode, jaxses.dynamics.experiment_mode, is "captive"), free otherwise."""
    captive = (experiment_mode(vessel.experiment) == "captive") if captive is None else captive
    L, zd, p0, _, _ = _scales(vessel)
    ps0 = vessel.fan_bag.pressure0

    def unpack(u):
        if captive:
            return jnp.zeros(2), jnp.stack([u[0] * p0, u[1] * ps0])
        return jnp.stack([u[0] * zd, u[1] * zd / L]), jnp.stack([u[2] * p0, u[3] * ps0])

    def fn(u, _):
        eta, p = unpack(u)
        r, _ = residuals(vessel, eta, p)
        return r[2:] if captive else r

    u0 = jnp.ones(2) if captive else jnp.array([0.0, 0.0, 1.0, 1.0])
    sol = optx.root_find(fn, optx.Newton(rtol=rtol, atol=atol), u0, max_steps=max_steps,
                         adjoint=optx.ImplicitAdjoint(), throw=False)
    u = sol.value
    eta, p = unpack(u)
    r, ev = residuals(vessel, eta, p)
    r = r[2:] if captive else r
    res = jnp.max(jnp.abs(r))
    converged = (sol.result == optx.RESULTS.successful) & (res < 1e-8) & jnp.all(jnp.isfinite(u))
    return Equilibrium(heave=eta[0], pitch=eta[1], p_c=p[0], p_s=p[1], q_fan_cushion=ev.q_fc,
                       q_fan_bag=ev.q_fs, q_leak_bow=ev.q_bow, q_leak_stern=ev.q_stern,
                       q_bag_to_cushion=ev.q_sc, gap_bow=ev.gap_b, gap_stern=ev.gap_s,
                       lift_to_weight=p[0] * vessel.cushion_area / vessel.weight,
                       bag_solution=jax.lax.stop_gradient(ev.bag.solution), residual=res,
                       converged=converged)


def check_equilibrium(eq: Equilibrium, vessel: Vessel) -> Equilibrium:
    """Python-side: raise a RuntimeError in words if the equilibrium did not converge or left physics."""
    if not bool(eq.converged):
        raise RuntimeError(
            f"calm-water equilibrium of {vessel.name} did not converge (max scaled residual "
            f"{float(eq.residual):.3g}); check fan characteristics, leakage coefficients and seal geometry"
        )
    if float(eq.p_c) <= 0 or float(eq.p_s) <= 0:
        raise RuntimeError(
            f"calm-water equilibrium of {vessel.name} has non-positive pressure (p_c = {float(eq.p_c):.4g} Pa, "
            f"p_s = {float(eq.p_s):.4g} Pa): the fans cannot sustain the cushion"
        )
    return eq
