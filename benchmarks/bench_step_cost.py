"""Where one step of the nonlinear simulation spends its time.

At a state of a real run (the state `jaxses.simulate` reaches after the transient of one condition) it
times, warm and jit-compiled, each piece of one right-hand side of `jaxses.simulate`:

    residual        one evaluation of the stern bag's 9 residuals (jaxses.seals.stern_bag.bag_residual)
    newton_step     one damped Newton iteration (Jacobian by forward mode, solve, 5 trial step lengths)
    bag_warm        the warm-started bag solve as the simulator calls it, from the converged guess
                    (stern_bag_response with the carried guess: a residual check, the chord's Jacobian)
    bag_stage       the same from a guess 1e-5 relative off (max|residual| ~1e-4, as at the stages of a
                    step: chord iterations, jaxses.seals.stern_bag._warm_solve)
    seals           both seals (bow finger closed form + warm bag solve): jaxses.dynamics.seal_states
    volumes_jac     the plenum volumes and their forward-mode derivatives through the seal solutions
                    (jaxses.dynamics.volumes_and_derivatives: 5 tangents through the implicit bag solve)
    rhs             the whole right-hand side (jaxses.dynamics.rhs_with_bag_guess)
    rhs_rest        the rest of the right-hand side (radiation and water states, forces, fans, leakage,
                    the 2 x 2 plenum solve) = rhs - volumes_jac
    diagnostics     the recorded quantities at one output time (jaxses.dynamics.diagnostics: the seals
                    again, the forces, the resistance terms), called at every output time of a run

and the two parts of a run that do not repeat per step (each timed alone, jitted):

    warm_start      the run's initial state (jaxses.simulate.initial_state: the linear steady state)
    continuation    the initial bag shape by continuation from the calm equilibrium
                    (jaxses.simulate.initial_bag_solution), which the run's final status check repeats

From two runs of the same condition, of --periods and --periods-long analysed periods, the number of solver
steps (accepted and rejected) and the wall time: their difference gives the in-situ cost of one step
(everything that repeats per step: the 6 right-hand sides of Tsit5, first same as last, the step control,
the events' checks and the outputs falling in the step) and the intercept the per-run cost, against the
pieces above (steps x 6 x rhs, outputs x diagnostics, warm start + 2 continuations). Why the run takes
that many steps: the eigenvalue of the right-hand side's Jacobian at the state that the solver's stability
region bounds first (the region from the solver's Butcher tableau) against the run's mean step, and the
steps of the same run at 100 times looser tolerances (an accuracy-bound step grows about 2.5 times, a
stability-bound one does not). Each piece's time is
the median of `--repeat` calls of a jitted loop of `--inner` evaluations (inputs perturbed so nothing is
hoisted). A dated record goes to benchmarks/results.jsonl (benchmarks/_record.py).

    python benchmarks/bench_step_cost.py [--vessel DUTSES] [--omega 3] [--amplitude 0.01] [--periods 6]
                                         [--periods-long 18]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import jaxses  # noqa: E402
from jaxses import dynamics  # noqa: E402
from jaxses.linear import equilibrium_forcing  # noqa: E402
from jaxses.seals import stern_bag  # noqa: E402

from _record import append_record, load_average  # noqa: E402


def timed(fn, *args, repeat=5):
    """Median wall time of fn(*args) over `repeat` calls after one warm-up call (compile) [s]."""
    jax.block_until_ready(fn(*args))
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def stability_limit(tableau, direction):
    """Where the stability region ends along the ray of `direction` (a complex number): the first r on a grid
    of step 1e-3 up to 8 with |R(r e^{i theta})| > 1 (inf if none) [-], R(z) = 1 + z b^T (I - z A)^-1 1 the
    explicit Runge-Kutta stability function of the diffrax tableau. Checked against closed forms by
    tests/test_benchmarks.py::test_step_cost_stability_limit_against_closed_forms."""
    n = len(tableau.b_sol)
    a = np.zeros((n, n))
    for i, row in enumerate(tableau.a_lower):
        a[i + 1, :len(row)] = row
    b = np.asarray(tableau.b_sol)
    r = np.linspace(1e-3, 8.0, 8000)
    z = r * direction / abs(direction)
    stage = np.linalg.solve(np.eye(n) - z[:, None, None] * a, np.ones((z.size, n, 1)))[..., 0]
    outside = np.abs(1 + z * (stage @ b)) > 1 + 1e-12
    return r[np.argmax(outside)] if outside.any() else np.inf


def looped(f, inner):
    """jit(loop of `inner` calls of f(eps) with eps = 1e-9 i): the per-call time is total / inner."""

    @jax.jit
    def run():
        def body(i, acc):
            out = f(1e-9 * i)
            return acc + sum(jnp.sum(jnp.real(x)) for x in jax.tree_util.tree_leaves(out))
        return jax.lax.fori_loop(0, inner, body, 0.0)

    return run


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vessel", default="DUTSES")
    ap.add_argument("--experiment", default=None, help="override the vessel's experiment (free / captive)")
    ap.add_argument("--omega", type=float, default=3.0, help="wave frequency [rad/s]")
    ap.add_argument("--amplitude", type=float, default=0.01, help="wave amplitude [m]")
    ap.add_argument("--periods", type=int, default=6)
    ap.add_argument("--periods-long", type=int, default=18, help="analysed periods of the second run")
    ap.add_argument("--inner", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args(argv)
    load0 = load_average()
    vessel = jaxses.load_vessel(args.vessel)
    if args.experiment:
        vessel = dataclasses.replace(vessel, experiment=args.experiment)
    eq = jaxses.equilibrium(vessel)
    forcing = equilibrium_forcing(vessel, eq, args.omega, args.amplitude)
    settings = jaxses.Settings(n_transient=2, n_periods=args.periods)
    layout = dynamics.layout_of(vessel)
    T = 2 * np.pi / float(forcing.omega_e)

    # the runs: their steps and wall times, and a state on the first one's trajectory
    def measured_run(periods):
        st = jaxses.Settings(n_transient=2, n_periods=periods)
        fn = jax.jit(lambda: jaxses.simulate(vessel, forcing, eq, st))
        t0 = time.perf_counter()
        out = jax.block_until_ready(fn())
        first = time.perf_counter() - t0
        return out, first, timed(fn, repeat=max(1, args.repeat // 2)), st

    run, compile_and_run, run_s, settings = measured_run(args.periods)
    n_steps = int(run.n_steps)
    total_periods = settings.n_transient + settings.n_periods
    long_run, _, long_s, _ = measured_run(args.periods_long)
    n_long = int(long_run.n_steps)
    # a state on the run: the warm-start state with the run's pressures (and motions) at its first output
    # time; the carried bag guess is the bag solution there (solved once from the equilibrium's)
    t_s = float(run.t[0])
    from jaxses.simulate import initial_state, state_scale

    y = initial_state(vessel, forcing, eq, layout, True)
    y = y.at[jnp.array([dynamics.I_PC, dynamics.I_PS])].set(run.d.p[0])
    if forcing.mode == "free":
        y = y.at[jnp.array([dynamics.I_ETA3, dynamics.I_ETA5])].set(run.d.eta[0])
    q, _ = forcing.motion(t_s, y)
    p = y[jnp.array([dynamics.I_PC, dynamics.I_PS])]
    wave = forcing.wave
    seal = vessel.stern_seal
    xs = vessel.stern_seal.x_front
    # the water's own seal-line elevations there (dynamic water, hull-cushion coupling), as rhs_terms forms
    # them, and the bag solution the right-hand side itself converges to at (t_s, y): pieces timed from an
    # inconsistent guess would each run the bag's Newton iterations to their cap
    coupled = None
    if layout.n_coupling:
        from jaxses.hull_cushion import coupling_response

        coupled = coupling_response(vessel.cushion.hull_coupling, layout.coupling_states(y), q, p[0],
                                    forcing.motion(t_s, y)[1], wave, t_s).elevation
    mem = dynamics.water_line_memory(vessel, layout, y, forcing, t_s, coupled)
    guess = eq.bag_solution
    for _ in range(4):
        guess = dynamics.rhs_with_bag_guess(t_s, y, (vessel, layout, forcing), guess, 16)[2]
    args3 = (vessel, layout, forcing)
    prm = stern_bag.solve_parameters(seal, q[0], q[1], p[0], p[1], wave.elevation(xs, t_s), wave.slope(xs, t_s))
    fun = lambda u: stern_bag.bag_residual(u, prm)  # noqa: E731
    u_s = guess

    pieces = {
        "residual": lambda e: fun(u_s * (1 + e)),
        "newton_step": lambda e: stern_bag.newton_step(fun, u_s * (1 + e), fun(u_s * (1 + e)))[0],
        "bag_warm": lambda e: dynamics.seal_states(vessel, q, p * (1 + e), t_s, wave, guess, 16, mem)[1].solution,
        "bag_stage": lambda e: dynamics.seal_states(vessel, q, p * (1 + e), t_s, wave, guess * (1 + 1e-5), 16,
                                                    mem)[1].solution,
        "seals": lambda e: jax.tree_util.tree_leaves(dynamics.seal_states(vessel, q, p * (1 + e), t_s, wave, guess, 16,
                                                                          mem)),
        # (the memory's rate only scales the time column: zero costs the same)
        "volumes_jac": lambda e: dynamics.volumes_and_derivatives(vessel, q, p * (1 + e), t_s, wave, guess, 16,
                                                                  mem, jnp.zeros_like(mem))[:2],
        "rhs": lambda e: dynamics.rhs_with_bag_guess(t_s + e, y * (1 + e), args3, guess, 16)[:2],
        "diagnostics": lambda e: jax.tree_util.tree_leaves(dynamics.diagnostics(t_s + e, y * (1 + e), args3, guess,
                                                                                16)),
    }
    from jaxses.simulate import initial_bag_solution

    once = {
        "warm_start": jax.jit(lambda: initial_state(vessel, forcing, eq, layout, True)),
        "continuation": jax.jit(lambda: initial_bag_solution(vessel, forcing, eq, y, iterations=16)),
    }
    # why this many steps: the eigenvalue of the right-hand side's Jacobian at (t_s, y) that the solver's
    # stability region bounds first, against the run's mean step
    jac = jax.jacfwd(lambda yy: dynamics.rhs_with_bag_guess(t_s, yy, args3, guess, 16)[0])(y)
    eig, vecs = np.linalg.eig(np.asarray(jac))
    solver = settings.solver
    limits = np.array([stability_limit(type(solver).tableau, lam) / abs(lam) if abs(lam) > 0 else np.inf
                       for lam in eig])
    k = int(np.argmin(limits))
    h_mean = total_periods * T / n_steps  # over the steps taken, accepted and rejected
    vec = np.abs(vecs[:, k]) / np.asarray(state_scale(vessel, layout))
    top = int(np.argmax(vec))
    stiff_state = {dynamics.I_PC: "p_c", dynamics.I_PS: "p_s"}.get(top, f"state {top}")
    # the same run at 100 times looser tolerances: a step bound by accuracy grows (by about 100^(1/5)), one
    # bound by stability does not
    loose = dataclasses.replace(settings, rtol=100 * settings.rtol, atol=100 * settings.atol)
    n_loose = int(jax.jit(lambda: jaxses.simulate(vessel, forcing, eq, loose))().n_steps)
    print(f"stiffest eigenvalue {eig[k]:.4g} 1/s (mode of {stiff_state}): step limit {limits[k]:.4g} s "
          f"({type(solver).__name__} stability region), mean step {h_mean:.4g} s = {h_mean / limits[k]:.2f} of it; "
          f"at rtol {loose.rtol:g} the run takes {n_loose} steps against {n_steps} "
          f"({'stability' if n_loose > 0.8 * n_steps else 'accuracy'}-bound)")
    per_call = {}
    for name, f in pieces.items():
        fn = looped(f, args.inner)
        per_call[name] = timed(fn, repeat=args.repeat) / args.inner
        print(f"{name:>16}: {1e6 * per_call[name]:9.1f} us per call", flush=True)
    per_call["rhs_rest"] = max(per_call["rhs"] - per_call["volumes_jac"], 0.0)
    print(f"{'rhs - volumes_jac':>16}: {1e6 * per_call['rhs_rest']:9.1f} us (radiation, water, forces, fans, plenums)")
    per_run = {name: timed(fn, repeat=args.repeat) for name, fn in once.items()}
    for name, t in per_run.items():
        print(f"{name:>16}: {1e3 * t:9.1f} ms per run", flush=True)
    # in situ: run time = fixed + steps x per_step, from the two runs
    per_step = (long_s - run_s) / (n_long - n_steps)
    fixed = run_s - n_steps * per_step
    spp = settings.samples_per_period
    outputs_per_step = spp * (args.periods_long - args.periods) / (n_long - n_steps)
    parts = {"6 rhs": 6 * per_call["rhs"], "outputs": outputs_per_step * per_call["diagnostics"],
             "events": per_call["seals"]}
    rest = per_step - sum(parts.values())
    print(f"run: {n_steps} steps over {total_periods} periods ({n_steps / total_periods:.0f} per period of "
          f"{T:.3f} s, accepted and rejected), {run_s:.3f} s warm (first call incl. compile "
          f"{compile_and_run:.1f} s); {n_long} steps over {args.periods_long + settings.n_transient} periods, "
          f"{long_s:.3f} s")
    print(f"per step in situ {1e6 * per_step:.1f} us: " + ", ".join(f"{k} {1e6 * v:.1f} us" for k, v in parts.items())
          + f" ({outputs_per_step:.2f} outputs per step); the rest (step control, stage combinations, the "
          f"solver's loop) {1e6 * rest:.1f} us = {rest / per_step:.2f}")
    expected_fixed = per_run["warm_start"] + 2 * per_run["continuation"]
    print(f"per run {1e3 * fixed:.1f} ms, of which warm start + 2 continuations {1e3 * expected_fixed:.1f} ms")
    n_rhs = 6 * n_steps
    model_s = n_rhs * per_call["rhs"]
    print(f"6 x steps x rhs = {model_s:.3f} s = {model_s / run_s:.2f} of the short run")
    figures = {"per_call_us": {k: round(1e6 * v, 2) for k, v in per_call.items()},
               "per_run_ms": {k: round(1e3 * v, 2) for k, v in per_run.items()},
               "steps": n_steps, "periods": total_periods, "steps_per_period": round(n_steps / total_periods, 1),
               "run_s": round(run_s, 4), "first_call_s": round(compile_and_run, 2),
               "long_run": {"steps": n_long, "periods": args.periods_long + settings.n_transient,
                            "run_s": round(long_s, 4)},
               "per_step_us": round(1e6 * per_step, 2), "per_step_rest_us": round(1e6 * rest, 2),
               "outputs_per_step": round(outputs_per_step, 3), "per_run_fixed_ms": round(1e3 * fixed, 2),
               "rhs_share_of_run": round(model_s / run_s, 3),
               "stiffest_eigenvalue": [round(float(eig[k].real), 4), round(float(eig[k].imag), 4)],
               "stiff_mode": stiff_state, "step_limit_s": round(float(limits[k]), 6),
               "mean_step_over_limit": round(float(h_mean / limits[k]), 3), "steps_at_100x_rtol": n_loose}
    append_record("step_cost", args, figures, load0)


if __name__ == "__main__":
    main()
