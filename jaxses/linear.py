"""Linear frequency-domain model (uniform-pressure SES model linearised about the calm equilibrium).

The nonlinear right-hand side y' = f(t, y; a) (jaxses.dynamics) is linearised at the equilibrium y_0 by
forward-mode differentiation (jax.jacfwd): y = y_0 + Re{y_hat exp(i w_e t)}, with
    (i w_e I - J) y_hat = F_hat,       J = df/dy (y_0),
and F_hat the complex amplitude of the first-order forcing d f / d a (wave amplitude a, or forced
motion amplitude). J does not depend on the frequency (`calm_jacobian`: a sweep computes it once).
A signal linear in t and periodic, s(t) = Re{s_hat exp(i w t)}, has
s_hat = s(0) - i s(pi / (2 w)), which is how every complex amplitude here is read off.
Two radiation treatments:
* `radiation="state_space"`: the fitted state-space kernel, exactly the time-domain model's (the check
  of the nonlinear simulation at small amplitude, and its warm start);
* `radiation="exact"`: the memory is replaced by its exact frequency-domain value
  -Z(w) v_hat, Z = s [i w (A(w) - A_inf) + B(w) - B_inf - C_inf/(i w)] + C_inf/(i w) (Ogilvie,
  docs/design.md 3.1; jaxses.radiation.radiation_impedance), s = hulls.damping_scale; and with
  dynamic water under the cushion (docs/design.md 3.2.1) its volume states by the exact compliance:
  those states are frozen at their steady values (they keep the steady memory volume (C(0) - D) p_c0 in the
  air volume V_c) and the cushion volume rate i w (C(w) - D) p_c_hat enters the plenum equations through
  M^{-1}, M the plenum compliance matrix at the equilibrium (jaxses.dynamics.plenum_compliance). The
  states of the water's seal-line elevations, on which the seals ride, stay dynamic in both treatments
  (their fit reproduces E(w) within 1.6 % of max |E|, docs/design.md 3.2.1): only the volume's states are
  replaced by the exact compliance.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .dynamics import (
    I_ETA3,
    I_ETA5,
    I_PC,
    I_PS,
    I_V3,
    I_V5,
    diagnostics,
    layout_of,
    make_forcing,
    mass_matrix,
    plenum_compliance,
    rhs,
    wave_response_mode,
)
from .equilibrium import Equilibrium, state_at_rest
from .radiation import radiation_impedance


def complex_amplitude(fun, omega):
    """s_hat = s(0) - i s(pi/(2 omega)) for a signal s(t) = Re{s_hat exp(i omega t)} (any pytree)."""
    a = fun(jnp.asarray(0.0))
    b = fun(jnp.pi / (2.0 * omega))

    def combine(x, y):
        if x.dtype == jax.dtypes.float0:  # tangent of a boolean flag: no amplitude
            return jnp.zeros(x.shape, complex)
        return x - 1j * y

    return jax.tree_util.tree_map(combine, a, b)


def strip_state_space(vessel):
    """The vessel without the hull radiation's state-space memory states (the direct convolution and the
    exact linear model supply that force themselves)."""
    rad = vessel.hulls.radiation
    if rad is None:
        return vessel
    empty = rad.__class__(**{**{f: getattr(rad, f) for f in rad.__dataclass_fields__},
                             "ss_A": jnp.zeros((0, 0)), "ss_B": jnp.zeros((0, 2)), "ss_C": jnp.zeros((2, 0))})
    return eqx.tree_at(lambda v: v.hulls.radiation, vessel, empty)


def _freeze_water_states(vessel):
    """The vessel with the water's volume states frozen (x' = 0 for the first n_volume states): they keep
    holding the steady memory volume C x_0 = (C(0) - D) p_c0 of the equilibrium, part of the air volume
    V_c and so of the plenum stiffness, while the exact linear model supplies their dynamic part itself
    (the instantaneous D p_c stays). The seal-line elevation states (the rest; the two blocks do not
    couple) stay dynamic: the seals ride on them. Checked by
    tests/test_linear.py::test_state_space_radiation_matches_exact_frequency_domain (HYDROSES free, whose
    air compliance the steady depression changes by a third)."""
    water = vessel.cushion.water
    if water is None:
        return vessel
    n = water.n_volume
    return eqx.tree_at(lambda v: (v.cushion.water.ss_A, v.cushion.water.ss_B), vessel,
                       (water.ss_A.at[:n].set(0.0), water.ss_B.at[:n].set(0.0)))


def _water_memory_compliance(vessel, omega_e):
    """C(omega_e) - D [m^3/Pa]: the memory part of the exact water compliance (0 without dynamic water)."""
    from .cushion_water import water_compliance

    water = vessel.cushion.water
    if water is None:
        return jnp.zeros((), complex)
    return water_compliance(water, omega_e) - water.instantaneous


def _check_radiation(radiation):
    if radiation not in ("state_space", "exact"):
        raise ValueError(f"radiation must be 'state_space' or 'exact', got {radiation!r}")


def _linearisation_point(vessel, forcing, eq: Equilibrium, radiation):
    """(vessel, layout, y0, forcing): the vessel as linearised ("exact" drops the hull radiation's
    state-space memory states and freezes the water's at their steady values), its state layout, the calm
    equilibrium state y0 and the forcing held at the equilibrium (free mode: hold = eq.eta)."""
    _check_radiation(radiation)
    if radiation == "exact":
        vessel = strip_state_space(vessel)
    layout = layout_of(vessel)
    y0 = state_at_rest(vessel, eq.eta, eq.p, layout)
    if radiation == "exact":
        vessel = _freeze_water_states(vessel)   # after y0: the steady states come from the water's own model
    hold = forcing.hold if forcing.mode != "free" else eq.eta
    return vessel, layout, y0, eqx.tree_at(lambda f: f.hold, forcing, hold)


def calm_forcing(forcing):
    """The forcing with its wave and forced-motion amplitudes set to zero (calm water at the hold)."""
    return eqx.tree_at(lambda f: (f.wave.amplitude, f.motion_amplitude), forcing,
                       (jnp.zeros_like(forcing.wave.amplitude), jnp.zeros_like(forcing.motion_amplitude)))


def equilibrium_forcing(vessel, eq: Equilibrium, omega, amplitude=1.0, *, heading="head"):
    """The forcing of the linear model about `eq`: a regular wave (omega [rad/s], amplitude [m]) in the
    mode of vessel.experiment (jaxses.dynamics.wave_response_mode: "free", or "captive" held at eq.eta; a
    forced experiment raises ValueError), the bag solve warm-started from eq. jaxses.response and
    calm_diagnostics drive the nonlinear model with it too."""
    mode = wave_response_mode(vessel)
    return make_forcing(vessel, omega, amplitude, mode=mode, heading=heading,
                        hold=eq.eta if mode == "captive" else None, bag_guess=eq.bag_solution)


FD_STEP = 1e-6
"""Relative step of the central differences of `linear_state(..., difference_scale=...)` [-]."""

DIFFERENCE_CHUNK = 128
"""Most right-hand sides the central differences evaluate in one vmap [-]: their 2 n + 4 states go in equal
vmapped chunks of at most this many, one after another (`_map_states`), so the bag's batched 9 x 9
factorisations stay below the 2e5 FLOP (128 x 729 = 93 312) at which jaxlib's CPU LAPACK kernels split a
batch over XLA's thread pool and can deadlock (jaxses.sweep, module docstring). HYDROSES has n = 311 states:
626 at once gave such calls in every run. tests/test_sweep.py::test_a_run_s_graph_gives_lapack_no_batch_it_splits."""


def _map_states(f, xs):
    """f over the leading axis of the pytree xs in ceil(m / DIFFERENCE_CHUNK) equal vmapped chunks (the last
    row repeated to fill the last; those results dropped): the values of jax.vmap(f)(xs)."""
    m = jax.tree.leaves(xs)[0].shape[0]
    chunks = -(-m // DIFFERENCE_CHUNK)
    size = -(-m // chunks)
    pad = chunks * size - m
    padded = jax.tree.map(lambda x: jnp.concatenate([x, jnp.repeat(x[-1:], pad, axis=0)]), xs)
    out = jax.lax.map(lambda x: f(*x), padded, batch_size=size)
    return jax.tree.map(lambda y: y[:m], out)


def linearised_layout(vessel, forcing, eq: Equilibrium, *, radiation="state_space"):
    """(vessel, layout) as the linear model linearises them for `radiation` ("exact": without the hull
    radiation's state-space states, the water's volume states frozen): the state vector a
    `difference_scale` of `calm_jacobian` / `linear_state` has to match, e.g.
    jaxses.simulate.state_scale(*linearised_layout(...))."""
    vessel, layout, _, _ = _linearisation_point(vessel, forcing, eq, radiation)
    return vessel, layout


def calm_jacobian(vessel, forcing, eq: Equilibrium, *, radiation="state_space", difference_scale=None):
    """State matrix J = df/dy (y_0) of the linear model [1/s and mixed units of the state vector]: the
    Jacobian of the nonlinear right-hand side at the calm equilibrium y_0, with the forcing's wave and
    forced-motion amplitudes set to zero (module docstring). With the amplitudes zero the right-hand
    side does not depend on the forcing's frequency, so a frequency sweep (one vessel, speed and mode)
    computes J once and passes it to `linear_state` / `linear_diagnostics` as `jacobian=`; only the
    forcing's mode, hold, speed and bag guess enter. `radiation` as in `linear_state` ("exact" drops the
    state-space memory states). difference_scale None: forward mode (exact); an array of the linearised
    state's typical sizes (`linearised_layout`): central differences with steps FD_STEP * difference_scale
    in vmapped chunks of the right-hand side (`DIFFERENCE_CHUNK`), as `linear_state` takes them (a far
    smaller graph: no second derivatives through the bag solve)."""
    vessel, layout, y0, forcing = _linearisation_point(vessel, forcing, eq, radiation)
    f = lambda y: rhs(0.0, y, (vessel, layout, calm_forcing(forcing)))  # noqa: E731
    if difference_scale is None:
        return jax.jacfwd(f)(y0)
    n = y0.shape[0]
    h = FD_STEP * jnp.asarray(difference_scale)
    out = _map_states(f, (jnp.concatenate([y0 + jnp.diag(h), y0 - jnp.diag(h)]),))
    return ((out[:n] - out[n:]) / (2.0 * h[:, None])).T


def linear_system(vessel, forcing, eq: Equilibrium, *, radiation="state_space", jacobian=None,
                  difference_scale=None, hull_cushion=None):
    """The linear model as the complex system K y_hat = F_hat of the first-order steady response to
    `forcing` (module docstring): K = i omega_e I - J plus, for radiation "exact", the hull radiation
    impedance in the velocity rows and the water's memory compliance i omega_e (C(omega_e) - D) in the
    plenum rows through M^{-1} (docs/design.md 3.10). Returns (K, F_hat, y0, args) with args = (vessel,
    layout, forcing) as linearised (`linear_state` solves it; a study can add terms to K and F_hat: the
    plenum rows' M is `jaxses.dynamics.plenum_compliance(0, y0, (vessel, layout, calm_forcing(forcing)))`, the velocity rows'
    mass `jaxses.dynamics.mass_matrix`). jacobian and difference_scale as in `linear_state`; hull_cushion: a
    `jaxses.hull_cushion.HullCushionCoupling` whose terms are added (radiation "exact" only; rigid or
    dynamic water; head seas at the coupling's speed)."""
    _check_hull_cushion(vessel, forcing, radiation, hull_cushion)
    vessel_lin, layout, y0, forcing_lin = _linearisation_point(vessel, forcing, eq, radiation)
    w = forcing_lin.omega_e

    def f_of(y, eps, t):
        fo = eqx.tree_at(lambda f: (f.wave.amplitude, f.motion_amplitude), forcing_lin,
                         (eps * forcing_lin.wave.amplitude, eps * forcing_lin.motion_amplitude))
        return rhs(t, y, (vessel_lin, layout, fo))

    if difference_scale is None:
        J = calm_jacobian(vessel, forcing, eq, radiation=radiation) if jacobian is None else jacobian
        F_hat = complex_amplitude(lambda t: jax.jacfwd(lambda e: f_of(y0, e, t))(0.0), w)
    else:
        # the right-hand side over the 2 n states y0 +- h_i e_i in calm water (J, unless given) and over
        # amplitudes +-FD_STEP at t = 0 and pi/(2 w) (F_hat), in vmapped chunks (DIFFERENCE_CHUNK)
        n = y0.shape[0]
        h = FD_STEP * jnp.asarray(difference_scale)
        m = 0 if jacobian is not None else 2 * n
        ys = jnp.concatenate([y0 + jnp.diag(h), y0 - jnp.diag(h)])[:m]
        ys = jnp.concatenate([ys, jnp.tile(y0, (4, 1))])
        eps = jnp.concatenate([jnp.zeros(m), FD_STEP * jnp.array([1.0, -1.0, 1.0, -1.0])])
        ts = jnp.concatenate([jnp.zeros(m + 2), jnp.full(2, jnp.pi / (2.0 * w))])
        out = _map_states(f_of, (ys, eps, ts))
        J = ((out[:n] - out[n:m]) / (2.0 * h[:, None])).T if jacobian is None else jacobian
        d = (out[m::2] - out[m + 1::2]) / (2.0 * FD_STEP)
        F_hat = d[0] - 1j * d[1]
    vessel, forcing = vessel_lin, forcing_lin
    K = 1j * w * jnp.eye(layout.size) - J
    if radiation == "exact" and vessel.hulls.radiation is not None:
        gamma = -radiation_impedance(vessel.hulls.radiation, w, vessel.hulls.damping_scale)
        if forcing.mode == "free":
            rows = jnp.array([I_V3, I_V5])
            block = jnp.linalg.solve(mass_matrix(vessel), gamma)
            K = K.at[rows[:, None], rows[None, :]].add(-block)
    exact_water = radiation == "exact" and vessel.cushion.water is not None
    if exact_water or hull_cushion is not None:
        # the plenum compliance matrix at rest, once: a seal solve with the volume derivatives
        M = plenum_compliance(0.0, y0, (vessel, layout, calm_forcing(forcing)))
    if exact_water:
        # M (p_c', p_s') = ... - (i w (C(w) - D) p_c_hat, 0): the exact water memory (docs/design.md 3.2.1)
        col = jnp.linalg.solve(M, jnp.array([1.0, 0.0])) * (1j * w * _water_memory_compliance(vessel, w))
        K = K.at[jnp.array([I_PC, I_PS]), I_PC].add(col)
    if hull_cushion is not None:
        from .hull_cushion import coupling_terms

        dK, dF = coupling_terms(hull_cushion, _water_compliance(vessel, w), w, forcing.wave.amplitude, M,
                                mass_matrix(vessel), forcing.mode, layout.size)
        K, F_hat = K + dK, F_hat + dF
    return K, F_hat, y0, (vessel, layout, forcing)


def _water_compliance(vessel, omega_e):
    """C(omega_e) [m^3/Pa] of the vessel's own water model (0 with rigid water)."""
    if vessel.cushion.water is None:
        return jnp.zeros((), complex)
    return _water_memory_compliance(vessel, omega_e) + vessel.cushion.water.instantaneous


def _check_hull_cushion(vessel, forcing, radiation, coupling):
    """ValueError for a hull-cushion coupling the linear model cannot take (`linear_system`)."""
    if coupling is None:
        return
    if vessel.cushion.hull_coupling is not None:
        raise ValueError("hull_cushion: the vessel holds its own hull-cushion coupling (cushion.hull_coupling, "
                         "states of the model); a second one would count the hulls twice")
    if radiation != "exact":
        raise ValueError("hull_cushion needs radiation='exact': the state-space (time-domain) model has no "
                         "hull-cushion states")
    if vessel.cushion.free_surface == "static":
        raise ValueError("hull_cushion needs cushion.free_surface = 'rigid' or 'dynamic' (the coupling's "
                         "compliance replaces the water's own), got 'static'")
    if forcing.wave.heading != "head":
        raise ValueError(f"hull_cushion holds head seas only; got heading = {forcing.wave.heading!r}")
    from ._checks import is_concrete

    if is_concrete(vessel.speed) and abs(float(vessel.speed) - coupling.speed) > 1e-3 * max(coupling.speed, 1e-9):
        raise ValueError(f"hull_cushion was solved at {coupling.speed:g} m/s; vessel.speed = "
                         f"{float(vessel.speed):g} m/s (they must agree within 0.1 %)")


def linear_state(vessel, forcing, eq: Equilibrium, *, radiation="state_space", jacobian=None,
                 difference_scale=None, hull_cushion=None):
    """Complex state amplitude y_hat of the first-order steady response to `forcing` (any amplitude:
    the result is linear in it), the solution of `linear_system`. jacobian: J from `calm_jacobian` for the
    same vessel, mode and hold (computed here if None). Returns (y0, y_hat, args) with args = (vessel,
    layout, forcing).

    difference_scale None (default): J and F_hat by forward-mode differentiation, exact. An array of the
    state components' typical sizes (n,): J by central differences with steps FD_STEP * difference_scale
    and F_hat by central differences in the amplitude (step FD_STEP of it), relative error about 1e-6
    from the bag solve's tolerance. The right-hand side already holds forward-mode derivatives through
    the stern-bag solve (the volume rates), so forward-mode J holds second derivatives through it, and its
    compiled graph is larger than the whole simulation's; the differences need the right-hand side only.
    The simulator's warm start uses them (jaxses.simulate.initial_state; checked by
    tests/test_linear.py::test_difference_warm_start_equals_forward_mode)."""
    K, F_hat, y0, args = linear_system(vessel, forcing, eq, radiation=radiation, jacobian=jacobian,
                                       difference_scale=difference_scale, hull_cushion=hull_cushion)
    return y0, jnp.linalg.solve(K, F_hat), args


def linear_diagnostics(vessel, forcing, eq: Equilibrium, *, radiation="state_space", jacobian=None,
                       difference_scale=None, hull_cushion=None):
    """Complex first-harmonic amplitudes of every `Diagnostics` quantity in the linear model, plus
    the radiation correction of the forces for the exact frequency-domain treatment (jacobian and
    difference_scale: as in `linear_state`; with difference_scale the state amplitude comes from central
    differences of the right-hand side, a far smaller graph, equal to the forward-mode one within 1e-7
    relative, tests/test_linear.py::test_difference_warm_start_equals_forward_mode)."""
    y0, y_hat, args = linear_state(vessel, forcing, eq, radiation=radiation, jacobian=jacobian,
                                   difference_scale=difference_scale, hull_cushion=hull_cushion)
    v_lin, layout, fo = args
    w = fo.omega_e

    def diag_at(t):
        def g(eps):
            y = y0 + eps * jnp.real(y_hat * jnp.exp(1j * w * t))
            f2 = eqx.tree_at(lambda f: (f.wave.amplitude, f.motion_amplitude), fo,
                             (eps * fo.wave.amplitude, eps * fo.motion_amplitude))
            return diagnostics(t, y, (v_lin, layout, f2))

        return jax.jvp(g, (0.0,), (1.0,))[1]

    out = complex_amplitude(diag_at, w)
    rad = v_lin.hulls.radiation
    if radiation == "exact" and rad is not None:
        if fo.mode == "free":
            v_hat = y_hat[jnp.array([I_V3, I_V5])]
        else:
            v_hat = 1j * w * fo.motion_hat
        f_mem = -radiation_impedance(rad, w, v_lin.hulls.damping_scale) @ v_hat
        out = eqx.tree_at(lambda d: (d.force_z, d.moment_y), out, (out.force_z + f_mem[0], out.moment_y + f_mem[1]))
    if radiation == "exact" and v_lin.cushion.water is not None:
        dv = _water_memory_compliance(v_lin, w) * y_hat[I_PC]
        out = eqx.tree_at(lambda d: d.volumes, out, out.volumes.at[0].add(dv))
    if hull_cushion is not None:
        from .hull_cushion import coupling_at

        C_h, V, V_D, F = coupling_at(hull_cushion, w)
        p_hat = y_hat[I_PC]
        dv = (C_h - _water_compliance(v_lin, w)) * p_hat - V_D * fo.wave.amplitude
        if fo.mode == "free":
            dv = dv - V @ y_hat[jnp.array([I_ETA3, I_ETA5])]
        out = eqx.tree_at(lambda d: (d.force_z, d.moment_y, d.volumes), out,
                          (out.force_z + F[0] * p_hat, out.moment_y + F[1] * p_hat, out.volumes.at[0].add(dv)))
    return y_hat, out


def linear_response(vessel, omega, amplitude=1.0, eq=None, *, radiation="exact", heading="head"):
    """First-order complex amplitudes per unit forcing for one wave frequency omega [rad/s]:
    returns (forcing, y_hat, diagnostics_hat)."""
    from .equilibrium import equilibrium

    eq = equilibrium(vessel) if eq is None else eq
    forcing = make_forcing(vessel, omega, amplitude, heading=heading, bag_guess=eq.bag_solution)
    y_hat, d_hat = linear_diagnostics(vessel, forcing, eq, radiation=radiation)
    return forcing, y_hat, d_hat
