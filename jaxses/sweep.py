"""RAOs and added resistance: one condition (`response`), and vmapped sweeps over steepness x frequency.

Definitions (docs/design.md 2): heave RAO |eta3_hat|/A, pitch RAO |eta5_hat|/(k A), cushion-pressure RAO
|p_c_hat|/(rho_w g A); added resistance of the air cushion (paper eqs. 4-5, docs/design.md 3.6)
R_add = mean over whole periods of p_c (zeta_b - zeta_s) B_c, the total water elevation where the
cushion air meets the water, plus the momentum flux of the leaking air and the fans' intake, in waves
minus its calm-water value, and the cross-check from the seal connection forces (paper eq. 6)
R = -F_x,stern - F_x,bow - p_c A_d eta5 (mean in waves minus calm value; jaxses.dynamics.resistance_terms). Complex
amplitudes follow a(t) = Re{a_hat exp(i omega_e t)} with phases relative to the incident wave crest at
x = 0. The vessel's `experiment` decides what is free (jaxses.dynamics.wave_response_mode): "free" (heave
and pitch), "captive" (held at the design reference; the heave force and pitch moment are the measured
quantities); a forced-oscillation experiment is refused with a ValueError.

`response` runs one condition (jaxses.simulate from the equilibrium, then jaxses.analysis.harmonics over
whole periods); `response_grid` and `raos` sweep frequency x steepness or amplitude in one jit-compiled
call per level, `linear_raos` gives the linear model's RAOs (jaxses.linear). Units: omega [rad/s], A [m],
heave [m], pitch [rad], pressures [Pa], forces [N], moments [N m]. Checked by tests/test_simulate.py
(small-amplitude agreement with the linear model, vmapped sweep equal to a loop, gradients against finite
differences) and tests/test_sweep.py (the forcing of the nonlinear runs).

Runs on a CPU go one at a time (`map_runs`, the policy of every batch of runs: sweeps, the linear RAOs and
calibration's conditions), for two reasons. Speed: a vmapped adaptive solve advances every run until the
slowest ends, and on a CPU vectorising gains almost nothing (benchmarks/README.md, history). And a
deadlock: jaxlib's CPU LAPACK kernels (jaxlib/cpu/lapack_kernels.cc, ParallelBatchMap, jaxlib 0.10.2)
split a batched factorisation or triangular solve whose batch x cost reaches 2e5 FLOP over XLA's intra-op
thread pool and then block the pool thread that called them until the pieces are done; two such calls
running at once on a pool of two threads (two cores) each wait for pieces queued behind the other, and
the process hangs at 0 % CPU for ever. A calibration of 14 DUTSES conditions vmapped had two: the warm
starts' 14 complex 58 x 58 factorisations and the bag's 14 x 120 9 x 9 ones in the linearisation
(gdb: both pool threads in ParallelBatchMap's wait). Mapped one at a time, what is left batched is the
linearisation's bag matrices, 2 n + 4 of them, which go in chunks of at most 128 (jaxses.linear.
DIFFERENCE_CHUNK, 93 000 FLOP; HYDROSES's 626 at once were split), and jaxlib runs those inline.
tests/test_sweep.py::test_runs_on_a_cpu_give_lapack_no_batch_it_splits and
test_a_run_s_graph_gives_lapack_no_batch_it_splits check the graphs.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import xarray as xr

from .analysis import harmonics, period_to_period_change
from .dynamics import diagnostics, layout_of, wave_response_mode
from .equilibrium import Equilibrium, check_equilibrium, equilibrium, state_at_rest
from .linear import equilibrium_forcing
from .simulate import PhysicsError, Run, Settings, describe_failures, simulate
from .waves import HEADINGS, check_wave_inputs

# The first-harmonic complex amplitudes of a wave response, by the names a Response carries them under:
# heave [m], pitch [rad], cushion_pressure, bag_pressure [Pa], heave_force [N], pitch_moment [N m]. The one
# list of them: calibration's linear model (calibration.models.LinearResponse) has its fields from it, and
# tests/test_calibration_jaxses.py::test_response_fields_have_one_home checks that every harmonic tank-data
# quantity (calibration.tankdata.QUANTITIES) is one of them and that each is a Response field.
FIRST_HARMONICS = ("heave", "pitch", "cushion_pressure", "bag_pressure", "heave_force", "pitch_moment")


class Response(eqx.Module):
    """Steady periodic response to one regular wave (see module docstring for conventions).

    Complex first-harmonic amplitudes (FIRST_HARMONICS): heave [m], pitch [rad], cushion_pressure,
    bag_pressure [Pa], heave_force [N], pitch_moment [N m] (sum of external forces; the captive rig measures
    them).
    Second and third harmonics: heave_h, pitch_h, cushion_pressure_h (3,) (index 0 = first).
    Means (docs/design.md 3.6; each resistance mean minus its calm-water value): added_resistance [N]
    (paper eq. 4 with the leakage and fan momentum: added_resistance_pressure + added_resistance_momentum),
    added_resistance_seal_forces [N] (eq. 6), added_resistance_terms (3,) [N] (those of r_cushion_water,
    r_gap, r_bag: eq. 6 = added_resistance_pressure + [1] + [2]; [0] is part of the pressure term); sinkage [m] and trim [rad] (mean
    motion minus the calm equilibrium), mean_cushion_pressure [Pa]. omega, omega_e [rad/s], k [rad/m],
    amplitude [m]. steady_state_change [-]: relative change of the heave/pressure first harmonic between
    the first and last analysed period. Status: solver_ok, finite, bag_ok, min_pc [Pa], t_min_pc [s],
    n_steps (solver steps taken), left_physics, left_bag_model, t_stop, bag_status, bow_deck_wet,
    pressure_below_ambient (see jaxses.simulate.Run).
    """

    omega: jax.Array
    omega_e: jax.Array
    k: jax.Array
    amplitude: jax.Array
    heave: jax.Array
    pitch: jax.Array
    cushion_pressure: jax.Array
    bag_pressure: jax.Array
    heave_force: jax.Array
    pitch_moment: jax.Array
    heave_h: jax.Array
    pitch_h: jax.Array
    cushion_pressure_h: jax.Array
    added_resistance: jax.Array
    added_resistance_seal_forces: jax.Array
    added_resistance_pressure: jax.Array
    added_resistance_momentum: jax.Array
    added_resistance_terms: jax.Array
    sinkage: jax.Array
    trim: jax.Array
    mean_cushion_pressure: jax.Array
    steady_state_change: jax.Array
    solver_ok: jax.Array
    finite: jax.Array
    bag_ok: jax.Array
    min_pc: jax.Array
    t_min_pc: jax.Array
    n_steps: jax.Array
    left_physics: jax.Array
    left_bag_model: jax.Array
    t_stop: jax.Array
    bag_status: jax.Array
    bow_deck_wet: jax.Array
    pressure_below_ambient: jax.Array


def calm_diagnostics(vessel, eq: Equilibrium, heading="head"):
    """Diagnostics at rest in calm water at the equilibrium (the reference of every 'added' quantity)."""
    layout = layout_of(vessel)
    forcing = equilibrium_forcing(vessel, eq, 1.0, 0.0, heading=heading)
    y = state_at_rest(vessel, eq.eta, eq.p, layout)
    return diagnostics(jnp.asarray(0.0), y, (vessel, layout, forcing))


def analyse(run: Run, forcing, eq: Equilibrium, calm, settings: Settings) -> Response:
    """Harmonic analysis of a run into a Response."""
    t, d, w = run.t, run.d, run.omega_e
    wave = forcing.wave
    m_eta, h_eta = harmonics(t, d.eta.T, w, 3)
    m_p, h_p = harmonics(t, d.p.T, w, 3)
    m_f, h_f = harmonics(t, jnp.stack([d.force_z, d.moment_y]), w, 1)
    change = period_to_period_change(t, jnp.stack([d.eta[:, 0], d.p[:, 0]]), w, settings.samples_per_period)
    return Response(
        omega=wave.omega, omega_e=w, k=wave.k, amplitude=wave.amplitude,
        heave=h_eta[0, 0], pitch=h_eta[1, 0], cushion_pressure=h_p[0, 0], bag_pressure=h_p[1, 0],
        heave_force=h_f[0, 0], pitch_moment=h_f[1, 0], heave_h=h_eta[0], pitch_h=h_eta[1],
        cushion_pressure_h=h_p[0],
        added_resistance=jnp.mean(d.r_cushion + d.r_momentum) - calm.r_cushion - calm.r_momentum,
        added_resistance_seal_forces=jnp.mean(d.r_seals) - calm.r_seals,
        added_resistance_pressure=jnp.mean(d.r_cushion) - calm.r_cushion,
        added_resistance_momentum=jnp.mean(d.r_momentum) - calm.r_momentum,
        added_resistance_terms=jnp.stack([jnp.mean(d.r_cushion_water) - calm.r_cushion_water,
                                          jnp.mean(d.r_gap) - calm.r_gap, jnp.mean(d.r_bag) - calm.r_bag]),
        sinkage=m_eta[0] - eq.heave, trim=m_eta[1] - eq.pitch, mean_cushion_pressure=m_p[0],
        steady_state_change=jnp.max(change),
        solver_ok=run.solver_ok, finite=run.finite, bag_ok=run.bag_ok, min_pc=run.min_pc, t_min_pc=run.t_min_pc,
        n_steps=run.n_steps, left_physics=run.left_physics, left_bag_model=run.left_bag_model,
        t_stop=run.t_stop, bag_status=run.bag_status, bow_deck_wet=run.bow_deck_wet,
        pressure_below_ambient=run.pressure_below_ambient,
    )


def response(vessel, omega, amplitude, settings: Settings | None = None, eq: Equilibrium | None = None,
             heading="head") -> Response:
    """Simulate one regular wave (frequency omega [rad/s], amplitude [m]) and analyse it.

    Pure and differentiable in every vessel leaf (the equilibrium is re-solved inside, with implicit
    gradients, unless `eq` is given); vmap over omega/amplitude for sweeps.
    """
    settings = Settings() if settings is None else settings
    eq = equilibrium(vessel) if eq is None else eq
    forcing = equilibrium_forcing(vessel, eq, omega, amplitude, heading=heading)
    run = simulate(vessel, forcing, eq, settings)
    calm = calm_diagnostics(vessel, eq, heading)
    return analyse(run, forcing, eq, calm, settings)


def map_runs(f, xs, batch_size="auto"):
    """f mapped over the leading axis of the pytree xs (runs or conditions), sharing a device as
    batch_size (static) says: "all" every run vmapped at once; an int B in vmapped batches of B, one batch
    after another (jax.lax.map); None one run after another (jax.lax.map); "auto" (default): "all" on an
    accelerator, None on a CPU (module docstring: speed, and a jaxlib deadlock of batched LAPACK calls).
    Checked by tests/test_sweep.py::test_runs_on_a_cpu_give_lapack_no_batch_it_splits."""
    if batch_size == "auto":
        batch_size = None if jax.default_backend() == "cpu" else "all"
    if batch_size == "all":
        return jax.vmap(f)(xs)
    return jax.lax.map(f, xs, batch_size=batch_size)


def response_grid(vessel, omega, amplitude, settings: Settings, heading="head", batch_size="auto") -> Response:
    """Responses on flat arrays omega (n,), amplitude (n,): one jit-compiled call over all runs.

    batch_size (static) says how the runs share a device:
    * "all": every run vmapped at once (one batched adaptive solve);
    * an int B: batches of B runs vmapped, one batch after another (jax.lax.map);
    * None: one run after another;
    * "auto" (default): "all" on an accelerator, None on a CPU (`map_runs`).
    A vmapped adaptive solve advances every run of its batch until the slowest one ends, so a batch
    costs max(steps) x B right-hand sides. On a CPU the batch gains almost nothing from vectorising
    (benchmarks/README.md, history), and batched LAPACK calls can deadlock there (module docstring), so
    the runs go one at a time, sorted by frequency.
    With several devices (several GPUs, or CPU cores exposed as devices by setting
    XLA_FLAGS=--xla_force_host_platform_device_count=N before JAX starts) the runs are dealt out over
    the devices in order of frequency (shard_map), so each device gets a similar mix of short and long
    runs. The result of a run does not depend on the batching beyond
    floating-point rounding, which can change an adaptive solve's step sequence: the RAOs then differ at
    the level of the integration tolerance (1e-4 relative at rtol 1e-5)."""
    return _response_grid(vessel, omega, amplitude, settings, heading, batch_size, jax.device_count())


@eqx.filter_jit
def _response_grid(vessel, omega, amplitude, settings, heading, batch_size, n_devices):
    eq = equilibrium(vessel)

    def runs(w, a):
        return map_runs(lambda wa: response(vessel, wa[0], wa[1], settings, eq, heading), (w, a), batch_size)

    n = omega.shape[0]
    order = jnp.argsort(omega)
    if n_devices > 1 and n > 1:
        from jax.sharding import NamedSharding, PartitionSpec

        # sorted runs dealt round-robin, device d gets sorted[d::n_devices]; padded with copies of the
        # last run (index n), dropped again below
        per = -(-n // n_devices)
        idx = jnp.concatenate([order, jnp.full(per * n_devices - n, n)])
        idx = idx.reshape(per, n_devices).T.reshape(-1)
        w_ext = jnp.concatenate([omega, omega[order[-1:]]])
        a_ext = jnp.concatenate([amplitude, amplitude[order[-1:]]])
        mesh = jax.make_mesh((n_devices,), ("runs",))
        spec = PartitionSpec("runs")
        shard = lambda x: jax.reshard(x, NamedSharding(mesh, spec))  # noqa: E731
        resp = jax.shard_map(runs, mesh=mesh, in_specs=(spec, spec), out_specs=spec, check_vma=False)(
            shard(w_ext[idx]), shard(a_ext[idx]))
        pos = jnp.argsort(idx)[:n]  # where run i sits in idx
        whole = lambda x: jax.reshard(x, NamedSharding(mesh, PartitionSpec()))  # noqa: E731  gathered, then indexed
        return jax.tree.map(lambda x: whole(x)[pos], resp)
    resp = runs(omega[order], amplitude[order])
    return jax.tree.map(lambda x: x[jnp.argsort(order)], resp)


def _validate_sweep(vessel, omega, steepness, amplitude, heading):
    wave_response_mode(vessel)  # a forced experiment is refused before anything is compiled
    if (steepness is None) == (amplitude is None):
        raise ValueError("give exactly one of steepness (kA) or amplitude (m)")
    env = vessel.environment
    omega, k = check_wave_inputs(omega, steepness=steepness, amplitude=amplitude, depth=env.depth,
                                 speed=float(vessel.speed), heading=heading, g=float(env.g))
    check_hull_table(vessel, omega, k, heading)
    return omega, k


def check_hull_table(vessel, omega, k, heading) -> None:
    """Python-side check that the vessel's hull-coefficient table covers the requested waves.

    The excitation table holds one heading and is interpolated without extrapolation (jaxses.radiation:
    clamped under jit), at the encounter frequency for a table computed at forward speed and at the wave
    frequency for a zero-speed table (radiation.excitation_frequency); the radiation force extrapolates the
    damping beyond the table by its power tail, to at most 4 times the table's top frequency.
    ValueError naming the frequencies otherwise.
    """
    from .hydro_data import wave_direction_to_radians
    from .radiation import excitation_frequency

    rad = vessel.hulls.radiation
    if rad is None:
        return
    if abs(np.cos(wave_direction_to_radians(heading)) - np.cos(rad.wave_direction)) > 1e-6:
        raise ValueError(
            f"heading = {heading!r}: the vessel's hull-coefficient table was loaded for wave_direction = "
            f"{rad.wave_direction:.4g} rad (pi = head seas); a table with this heading is needed")
    we = omega + HEADINGS[heading] * k * float(vessel.speed)       # waves.encounter_frequency, given k
    lo, hi = float(rad.omega_table[0]), float(rad.omega_table[-1])
    wx = excitation_frequency(rad, omega, we)
    kind = "wave" if rad.forward_speed == 0.0 else "encounter"
    bad = (wx < lo) | (wx > hi)
    if np.any(bad):
        raise ValueError(
            f"{kind} frequencies {wx[bad][:3]} rad/s lie outside the hull excitation table [{lo:.3g}, {hi:.3g}] "
            "rad/s (it is interpolated, not extrapolated); narrow the omega range or provide coefficients for it")
    bad = (we < lo) | (we > hi * 4.0)
    if np.any(bad):
        raise ValueError(
            f"encounter frequencies {we[bad][:3]} rad/s lie outside the hull-coefficient table "
            f"[{lo:.3g}, {hi:.3g}] rad/s (the radiation tail is extrapolated to at most 4x its top); "
            "narrow the omega range or provide coefficients for it"
        )


def raos(vessel, omega, steepness=None, amplitude=None, *, settings: Settings | None = None, heading="head",
         progress=False, on_failure="raise") -> xr.Dataset:
    """RAOs and added resistance on a grid (steepness or amplitude) x omega, as an xarray Dataset.

    One jit-compiled call per steepness row (`response_grid`; the same compiled function each time), so a
    progress bar can follow long sweeps; pass progress=True for a tqdm bar. on_failure: "raise" (a
    PhysicsError naming each failed condition in words) or "mask" (failed entries become NaN and the
    `status` variable says why, never silently).
    """
    settings = Settings() if settings is None else settings
    omega, k = _validate_sweep(vessel, omega, steepness, amplitude, heading)
    check_equilibrium(equilibrium(vessel), vessel)
    by = "steepness" if steepness is not None else "amplitude"
    levels = np.atleast_1d(np.asarray(steepness if steepness is not None else amplitude, float))
    rows = []
    iterator = levels
    if progress:
        from tqdm import tqdm

        iterator = tqdm(levels, desc=f"{vessel.name} sweep ({len(omega)} frequencies per {by})", unit=by)
    for lev in iterator:
        amp = lev / k if by == "steepness" else np.full_like(omega, lev)
        rows.append(jax.device_get(response_grid(vessel, jnp.asarray(omega), jnp.asarray(amp), settings, heading)))
    resp = jax.tree_util.tree_map(lambda *xs: np.stack(xs), *rows)
    return to_dataset(vessel, resp, by, levels, omega, heading, on_failure)


def to_dataset(vessel, resp: Response, by, levels, omega, heading="head", on_failure="raise") -> xr.Dataset:
    """Arrange stacked Responses (n_levels, n_omega) as a Dataset with units and RAO definitions."""
    msgs = np.full(resp.omega.shape, "", dtype=object)
    for i in range(resp.omega.shape[0]):
        for j in range(resp.omega.shape[1]):
            one = jax.tree_util.tree_map(lambda x: x[i, j], resp)
            m = describe_failures(one, f"{by}={levels[i]:g}, omega={omega[j]:g} rad/s")
            msgs[i, j] = "; ".join(m)
    failed = msgs != ""
    if failed.any() and on_failure == "raise":
        raise PhysicsError("; ".join(msgs[failed][:8]))
    env = vessel.environment
    rho_g = float(env.rho_water * env.g)
    A = resp.amplitude
    k = resp.k
    dims = (by, "omega")

    def var(x, units, long):
        x = np.where(failed, np.nan, x)
        return xr.DataArray(x, dims=dims, attrs={"units": units, "long_name": long})

    L_c, B_c = float(vessel.cushion_length), float(vessel.cushion.beam)
    ds = xr.Dataset(
        {
            "heave_rao": var(np.abs(resp.heave) / A, "m/m", "heave RAO |eta3|/A"),
            "pitch_rao": var(np.abs(resp.pitch) / (k * A), "rad/rad", "pitch RAO |eta5|/(kA)"),
            "cushion_pressure_rao": var(np.abs(resp.cushion_pressure) / (rho_g * A), "-",
                                        "cushion pressure RAO |p_c|/(rho_w g A)"),
            "bag_pressure_rao": var(np.abs(resp.bag_pressure) / (rho_g * A), "-", "bag pressure RAO |p_s|/(rho_w g A)"),
            "heave_phase": var(np.angle(resp.heave), "rad", "phase of heave relative to the wave crest at x=0"),
            "pitch_phase": var(np.angle(resp.pitch), "rad", "phase of pitch"),
            "cushion_pressure_phase": var(np.angle(resp.cushion_pressure), "rad", "phase of cushion pressure"),
            "heave_force_rao": var(np.abs(resp.heave_force) / A, "N/m", "heave force amplitude per wave amplitude"),
            "pitch_moment_rao": var(np.abs(resp.pitch_moment) / A, "N m/m", "pitch moment amplitude per wave amplitude"),
            "heave_force_phase": var(np.angle(resp.heave_force), "rad", "phase of the heave force"),
            "added_resistance": var(resp.added_resistance, "N", "added resistance of the air cushion (eqs. 4-5)"),
            "added_resistance_operator": var(resp.added_resistance / A**2, "N/m^2", "R_add / A^2"),
            "added_resistance_nondim": var(resp.added_resistance / (rho_g * A**2 * B_c**2 / L_c), "-",
                                           "R_add / (rho_w g A^2 B_c^2 / L_c)"),
            "added_resistance_seal_forces": var(resp.added_resistance_seal_forces, "N",
                                                "added resistance from seal connection forces (eq. 6)"),
            "added_resistance_pressure": var(resp.added_resistance_pressure, "N",
                                             "added resistance, cushion pressure on the water (eq. 4)"),
            "added_resistance_momentum": var(resp.added_resistance_momentum, "N",
                                             "added resistance, leakage jets and fan intake momentum"),
            "sinkage": var(resp.sinkage, "m", "mean heave minus calm-water equilibrium (+ up)"),
            "trim": var(resp.trim, "rad", "mean pitch minus calm-water equilibrium (+ bow down)"),
            "mean_cushion_pressure": var(resp.mean_cushion_pressure, "Pa", "mean cushion excess pressure"),
            "heave_harmonics": xr.DataArray(np.abs(resp.heave_h) / A[..., None], dims=dims + ("harmonic",),
                                            attrs={"units": "m/m", "long_name": "|eta3_n|/A, n = 1..3"}),
            "cushion_pressure_harmonics": xr.DataArray(np.abs(resp.cushion_pressure_h) / (rho_g * A[..., None]),
                                                       dims=dims + ("harmonic",),
                                                       attrs={"units": "-", "long_name": "|p_c,n|/(rho_w g A)"}),
            "amplitude_m": var(A, "m", "wave amplitude"),
            "omega_e": var(resp.omega_e, "rad/s", "encounter frequency"),
            "steady_state_change": var(resp.steady_state_change, "-",
                                       "relative first-harmonic change first vs last analysed period"),
            "status": xr.DataArray(np.where(failed, msgs, "ok").astype(str), dims=dims),
        },
        coords={by: levels, "omega": xr.DataArray(omega, dims="omega", attrs={"units": "rad/s"}),
                "harmonic": [1, 2, 3]},
        attrs={"vessel": vessel.name, "experiment": vessel.experiment, "heading": heading,
               "forward_speed": float(vessel.speed), "convention": "a(t) = Re{a exp(+i omega_e t)}",
               "source": "jaxses nonlinear time-domain simulation"},
    )
    return ds


def linear_raos(vessel, omega, *, heading="head", radiation="exact") -> xr.Dataset:
    """RAOs of the linear frequency-domain model (jaxses.linear) for each omega (one jit call over the
    frequencies, `map_runs`)."""
    from .linear import calm_jacobian, linear_diagnostics

    wave_response_mode(vessel)  # a forced experiment is refused before anything is compiled
    env = vessel.environment
    omega, k = check_wave_inputs(omega, depth=env.depth, speed=float(vessel.speed), heading=heading, g=float(env.g))
    check_hull_table(vessel, omega, k, heading)
    eq = check_equilibrium(equilibrium(vessel), vessel)

    def forcing_at(w):
        return equilibrium_forcing(vessel, eq, w, 1.0, heading=heading)

    @jax.jit
    def sweep(omegas):
        # the state matrix does not depend on the frequency: once for the sweep (jaxses.linear.calm_jacobian)
        jac = calm_jacobian(vessel, forcing_at(omegas[0]), eq, radiation=radiation)

        def one(w):
            forcing = forcing_at(w)
            y_hat, d = linear_diagnostics(vessel, forcing, eq, radiation=radiation, jacobian=jac)
            return d, forcing.omega_e

        return map_runs(one, omegas)

    d, we = jax.device_get(sweep(jnp.asarray(omega)))
    rho_g = float(env.rho_water * env.g)
    dims = ("omega",)
    mk = lambda x, u, n: xr.DataArray(x, dims=dims, attrs={"units": u, "long_name": n})  # noqa: E731
    return xr.Dataset(
        {
            "heave_rao": mk(np.abs(d.eta[:, 0]), "m/m", "heave RAO"),
            "pitch_rao": mk(np.abs(d.eta[:, 1]) / k, "rad/rad", "pitch RAO |eta5|/(kA)"),
            "cushion_pressure_rao": mk(np.abs(d.p[:, 0]) / rho_g, "-", "|p_c|/(rho_w g A)"),
            "bag_pressure_rao": mk(np.abs(d.p[:, 1]) / rho_g, "-", "|p_s|/(rho_w g A)"),
            "heave_phase": mk(np.angle(d.eta[:, 0]), "rad", "phase of heave"),
            "pitch_phase": mk(np.angle(d.eta[:, 1]), "rad", "phase of pitch"),
            "cushion_pressure_phase": mk(np.angle(d.p[:, 0]), "rad", "phase of cushion pressure"),
            "heave_force_rao": mk(np.abs(d.force_z), "N/m", "heave force per wave amplitude"),
            "pitch_moment_rao": mk(np.abs(d.moment_y), "N m/m", "pitch moment per wave amplitude"),
            "heave_force_phase": mk(np.angle(d.force_z), "rad", "phase of heave force"),
            "omega_e": mk(we, "rad/s", "encounter frequency"),
        },
        coords={"omega": xr.DataArray(omega, dims="omega", attrs={"units": "rad/s"})},
        attrs={"vessel": vessel.name, "experiment": vessel.experiment, "heading": heading,
               "source": f"jaxses linear frequency-domain model (radiation={radiation})"},
    )
