"""Where one step of the nonlinear simulation spends its time.

At a state of a real run (the state `jaxses.simulate` reaches after the transient of one condition) it
times, warm and jit-compiled, each piece of one right-hand side of `jaxses.simulate`:

    residual        one evaluation of the stern bag's 9 residuals (jaxses.seals.stern_bag.bag_residual)
    newton_step     one damped Newton iteration (Jacobian by forward mode, solve, 5 trial step lengths)
    bag_warm        the warm-started bag solve as the simulator calls it (stern_bag_response with the
                    carried guess: a residual check, 0-2 Newton iterations)
    seals           both seals (bow finger closed form + warm bag solve): jaxses.dynamics.seal_states
    volumes_jac     the plenum volumes and their forward-mode derivatives through the seal solutions
                    (jaxses.dynamics.volumes_and_derivatives: 5 tangents through the implicit bag solve)
    rhs             the whole right-hand side (jaxses.dynamics.rhs_with_bag_guess)
    rhs_rigid_seals the right-hand side with the seals' outputs frozen (the rest: radiation and water
                    states, forces, fans, leakage, the 2 x 2 plenum solve) = rhs - volumes_jac, measured

and, from a run of the same condition, the number of solver steps (accepted and rejected) per period,
the right-hand sides per step (Tsit5: 6, first same as last) and the run's wall time against
steps x 6 x rhs (the solver's own overhead is the rest). Each time is the median of `--repeat` calls of
a jitted loop of `--inner` evaluations (inputs perturbed so nothing is hoisted). A dated record goes to
benchmarks/results.jsonl (benchmarks/_record.py).

    python benchmarks/bench_step_cost.py [--vessel DUTSES] [--omega 3] [--amplitude 0.01]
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

    # the run: its steps, and a state on its trajectory
    run_fn = jax.jit(lambda: jaxses.simulate(vessel, forcing, eq, settings))
    t0 = time.perf_counter()
    run = jax.block_until_ready(run_fn())
    compile_and_run = time.perf_counter() - t0
    run_s = timed(run_fn, repeat=max(1, args.repeat // 2))
    n_steps = int(run.n_steps)
    total_periods = settings.n_transient + settings.n_periods
    # a state on the run: the warm-start state with the run's pressures (and motions) at its first output
    # time; the carried bag guess is the bag solution there (solved once from the equilibrium's)
    t_s = float(run.t[0])
    from jaxses.simulate import initial_state

    y = initial_state(vessel, forcing, eq, layout, True)
    y = y.at[jnp.array([dynamics.I_PC, dynamics.I_PS])].set(run.d.p[0])
    if forcing.mode == "free":
        y = y.at[jnp.array([dynamics.I_ETA3, dynamics.I_ETA5])].set(run.d.eta[0])
    q, _ = forcing.motion(t_s, y)
    p = y[jnp.array([dynamics.I_PC, dynamics.I_PS])]
    wave = forcing.wave
    seal = vessel.stern_seal
    xs = vessel.stern_seal.x_front
    guess = dynamics.seal_states(vessel, q, p, t_s, wave, eq.bag_solution, 16)[1].solution
    args3 = (vessel, layout, forcing)
    prm = stern_bag.solve_parameters(seal, q[0], q[1], p[0], p[1], wave.elevation(xs, t_s), wave.slope(xs, t_s))
    fun = lambda u: stern_bag.bag_residual(u, prm)  # noqa: E731
    u_s = guess

    pieces = {
        "residual": lambda e: fun(u_s * (1 + e)),
        "newton_step": lambda e: stern_bag.newton_step(fun, u_s * (1 + e), fun(u_s * (1 + e)))[0],
        "bag_warm": lambda e: dynamics.seal_states(vessel, q, p * (1 + e), t_s, wave, guess, 16)[1].solution,
        "seals": lambda e: jax.tree_util.tree_leaves(dynamics.seal_states(vessel, q, p * (1 + e), t_s, wave, guess, 16)),
        "volumes_jac": lambda e: dynamics.volumes_and_derivatives(vessel, q, p * (1 + e), t_s, wave, guess, 16)[:2],
        "rhs": lambda e: dynamics.rhs_with_bag_guess(t_s + e, y * (1 + e), args3, guess, 16)[:2],
    }
    per_call = {}
    for name, f in pieces.items():
        fn = looped(f, args.inner)
        per_call[name] = timed(fn, repeat=args.repeat) / args.inner
        print(f"{name:>16}: {1e6 * per_call[name]:9.1f} us per call", flush=True)
    per_call["rhs_rest"] = max(per_call["rhs"] - per_call["volumes_jac"], 0.0)
    print(f"{'rhs - volumes_jac':>16}: {1e6 * per_call['rhs_rest']:9.1f} us (radiation, water, forces, fans, plenums)")
    n_rhs = 6 * n_steps
    model_s = n_rhs * per_call["rhs"]
    print(f"run: {n_steps} steps over {total_periods} periods ({n_steps / total_periods:.0f} per period of "
          f"{T:.3f} s, accepted and rejected); run {run_s:.3f} s warm "
          f"(first call incl. compile {compile_and_run:.1f} s); 6 x steps x rhs = {model_s:.3f} s "
          f"= {model_s / run_s:.2f} of the run; solver overhead and outputs {max(run_s - model_s, 0):.3f} s")
    figures = {"per_call_us": {k: round(1e6 * v, 2) for k, v in per_call.items()},
               "steps": n_steps, "periods": total_periods, "steps_per_period": round(n_steps / total_periods, 1),
               "run_s": round(run_s, 4), "first_call_s": round(compile_and_run, 2),
               "rhs_share_of_run": round(model_s / run_s, 3)}
    append_record("step_cost", args, figures, load0)


if __name__ == "__main__":
    main()
