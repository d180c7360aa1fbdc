"""Benchmark of the nonlinear simulator: a HYDROSES RAO sweep, its SciPy baseline and its exact gradient.

    python benchmarks/bench_simulator.py [--n-omega 32] [--periods 30] [--baseline-conditions 4]
        [--grad-runs N] [--grad-params n] [--skip-grad] [--cpu-devices N]

Figures printed, each as soon as it is known (with the load average at start and end: the figures are
only comparable on a quiet machine):
* compile time and warm time of one jit-compiled HYDROSES sweep (jaxses.sweep.response_grid), 4 steepnesses
  kA = 0.01, 0.05, 0.10, 0.15 x n_omega frequencies 0.2-1.4 rad/s, full nonlinear model, `--periods`
  encounter periods analysed after `--transient` ones, and the number of valid runs;
* peak resident memory of the process after the forward sweep and at the end (the gradient's compile
  included);
* the baseline: the same equations integrated by scipy.integrate.solve_ivp (RK45, same tolerances), one
  condition at a time from Python, in a fresh child process with one CPU device (`--baseline-only`),
  with the right-hand side evaluated by NumPy calls into the same model function (jitted per call: the
  straightforward way to drive these equations from SciPy). The baseline runs `--baseline-conditions`
  conditions spread over the mildest steepness and is scaled to the full sweep (stated in the output). It
  runs before the gradient, so its figures survive a gradient that takes too long;
* the exact gradient of a least-squares loss (heave RAO amplitudes against a target, over the valid runs)
  with respect to the first `--grad-params` of GRAD_PARAMETERS: its trace+lower and compile times and its
  run time as a ratio to the warm forward time. `--grad-runs N`: the gradient over N runs spread over the
  sweep instead; the forward sweep of those runs is then compiled and timed too, and the ratio is to it
  (the output says so). `--grad-mode forward` (default): forward mode, jax.jacfwd over the parameters,
  with diffrax.ForwardMode (Settings(adjoint=diffrax.ForwardMode())); the tangents ride along the same solver steps.
  `--grad-mode reverse`: jax.grad through diffrax.RecursiveCheckpointAdjoint (`--checkpoints`); its compile
  is impractical on a small machine (benchmarks/README.md). The gradient is compiled ahead of time
  (jit(...).lower(x).compile()), so its run time contains no compilation.
XLA's multithreaded Eigen CPU kernels are switched off (XLA_FLAGS=--xla_cpu_multi_thread_eigen=false;
--eigen-threads keeps them): with them the gradient's run deadlocked in the XLA CPU runtime.
Targets: warm sweep <= 20 s, >= 30x faster than the SciPy baseline, gradient <= 5x forward, peak memory
<= 4 GB. Each run (not the --baseline-only child) appends one JSON record to benchmarks/results.jsonl
(benchmarks/_record.py); benchmarks/README.md has the latest figures and their history.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

if "--eigen-threads" not in sys.argv:
    # the forward-mode gradient's run deadlocked in the XLA CPU runtime with the multithreaded Eigen
    # kernels (see the docstring); single-threaded Eigen avoids it. Set before jax is imported.
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + " --xla_cpu_multi_thread_eigen=false").strip()
if "--cpu-devices" in sys.argv:
    # expose CPU cores as separate JAX devices: jaxses.sweep.response_grid then deals the runs out over them
    n_dev = sys.argv[sys.argv.index("--cpu-devices") + 1]
    os.environ["XLA_FLAGS"] = (os.environ.get("XLA_FLAGS", "") + f" --xla_force_host_platform_device_count={n_dev}").strip()
import resource
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import diffrax
import jax
import jax.numpy as jnp
import numpy as np

import jaxses
from jaxses.dynamics import layout_of, make_forcing, rhs
from jaxses.equilibrium import equilibrium
from jaxses.simulate import Settings, initial_state, state_scale, valid
from jaxses.sweep import response_grid
from jaxses.vessel import set_parameters

from _record import append_record, load_average as load_triple

GRAD_PARAMETERS = ["leakage.bow_coefficient", "leakage.stern_coefficient", "fan_cushion.slope"]


def peak_rss_gb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2


def say(msg):
    print(msg, flush=True)


def load_average():
    return "load average {:.2f}, {:.2f}, {:.2f} (1, 5, 15 min) on {} CPUs".format(*os.getloadavg(), os.cpu_count())


def sub_sweep(n, m):
    """m run indices spread evenly over the n runs of the sweep (all of them when m >= n)."""
    return np.arange(n) if m is None or m >= n else np.unique(np.linspace(0, n - 1, m).round().astype(int))


def baseline(vessel, settings, W, A, args):
    """(full-sweep time scaled from `--baseline-conditions` runs [s], RHS calls, runs): scipy solve_ivp
    (RK45, the sweep's tolerances) of the same right-hand side, one condition at a time from Python."""
    from scipy.integrate import solve_ivp

    n = W.size
    eq = jax.jit(equilibrium)(vessel)
    layout = layout_of(vessel)
    scale = np.asarray(state_scale(vessel, layout))
    m = min(args.baseline_conditions, n)
    # baseline conditions spread over the mildest steepness (runs that stay inside the model's range)
    idx = np.linspace(0, args.n_omega - 1, m).astype(int)
    f_jit = jax.jit(lambda t, y, w, a: rhs(t, y, (vessel, layout, make_forcing(vessel, w, a, bag_guess=eq.bag_solution))))
    y0_jit = jax.jit(lambda w, a: initial_state(vessel, make_forcing(vessel, w, a, bag_guess=eq.bag_solution), eq, layout))
    jax.block_until_ready(f_jit(0.0, jnp.asarray(y0_jit(1.0, 0.1)), 1.0, 0.1))
    t0 = time.perf_counter()
    nfev = 0
    for i in idx:
        w, a = float(W[i]), float(A[i])
        we = float(make_forcing(vessel, w, a).omega_e)
        T = 2 * np.pi / we
        y0 = np.asarray(y0_jit(w, a)) / scale
        sol = solve_ivp(lambda t, z: np.asarray(f_jit(t, z * scale, w, a)) / scale, (0.0, (args.transient + args.periods) * T),
                        y0, method="RK45", rtol=settings.rtol, atol=settings.atol,
                        t_eval=T * (args.transient + np.arange(args.periods * 32) / 32))
        nfev += sol.nfev
    return (time.perf_counter() - t0) * n / m, nfev, m


def baseline_in_child(args, t_warm):
    """The baseline in a fresh child process with one CPU device (see main); returns what `baseline` returns."""
    argv = [sys.executable, os.path.abspath(__file__), "--baseline-only", "--warm-time", repr(t_warm),
            "--vessel", args.vessel, "--n-omega", str(args.n_omega), "--periods", str(args.periods),
            "--transient", str(args.transient), "--baseline-conditions", str(args.baseline_conditions)]
    argv += ["--eigen-threads"] if args.eigen_threads else []
    env = dict(os.environ, XLA_FLAGS=" ".join(f for f in os.environ.get("XLA_FLAGS", "").split()
                                              if not f.startswith("--xla_force_host_platform_device_count")))
    proc = subprocess.run(argv, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"the baseline's child process failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}")
    out = proc.stdout
    line = next(x for x in out.splitlines() if x.startswith("BASELINE "))
    d = json.loads(line[len("BASELINE "):])
    return d["t_base"], d["nfev"], d["m"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vessel", default="HYDROSES")
    ap.add_argument("--n-omega", type=int, default=32)
    ap.add_argument("--periods", type=int, default=30)
    ap.add_argument("--transient", type=int, default=5)
    ap.add_argument("--baseline-conditions", type=int, default=4)
    ap.add_argument("--skip-grad", action="store_true")
    ap.add_argument("--cpu-devices", type=int, default=1,
                    help="expose this many CPU devices (XLA_FLAGS --xla_force_host_platform_device_count): the "
                         "sweep's runs are dealt out over them, one device per core (default 1)")
    ap.add_argument("--eigen-threads", action="store_true",
                    help="keep XLA's multithreaded Eigen CPU kernels (by default they are off: with them the gradient run deadlocked)")
    ap.add_argument("--grad-mode", choices=["forward", "reverse"], default="forward",
                    help="forward: jax.jacfwd with diffrax.ForwardMode; reverse: jax.grad, RecursiveCheckpointAdjoint")
    ap.add_argument("--grad-params", type=int, default=len(GRAD_PARAMETERS),
                    help=f"differentiate w.r.t. the first n of {GRAD_PARAMETERS}")
    ap.add_argument("--grad-runs", type=int, default=None,
                    help="gradient over this many runs spread over the sweep (default: the whole sweep); the "
                         "forward sweep of the same runs is then compiled and timed too, for the ratio")
    ap.add_argument("--checkpoints", type=int, default=None,
                    help="RecursiveCheckpointAdjoint checkpoints for --grad-mode reverse (default: diffrax's)")
    ap.add_argument("--baseline-only", action="store_true",
                    help="run only the baseline (with --warm-time) and print its figures as a JSON line")
    ap.add_argument("--warm-time", type=float, default=None,
                    help="skip the jaxses sweep and compare the baseline with this measured warm sweep time [s]")
    args = ap.parse_args(argv)

    vessel = jaxses.load_vessel(args.vessel)
    settings = Settings(n_transient=args.transient, n_periods=args.periods, samples_per_period=32)
    omega = np.linspace(0.2, 1.4, args.n_omega) if args.vessel.upper() == "HYDROSES" else np.linspace(2, 7, args.n_omega)
    steep = np.array([0.01, 0.05, 0.10, 0.15])
    k = omega**2 / 9.81
    W = jnp.asarray(np.repeat(omega[None, :], 4, 0).ravel())
    A = jnp.asarray((steep[:, None] / k[None, :]).ravel())
    n = W.size
    say(f"{vessel.name}: {len(steep)} steepnesses x {args.n_omega} frequencies = {n} runs, "
        f"{args.transient} + {args.periods} encounter periods each, devices {jax.devices()}")
    say(f"start: {load_average()}")
    load_start = load_triple()
    fig = {"runs": n}

    if args.warm_time is None:
        t0 = time.perf_counter()
        r = response_grid(vessel, W, A, settings)
        jax.block_until_ready(r)
        t_first = time.perf_counter() - t0
        t0 = time.perf_counter()
        r = response_grid(vessel, W, A * 1.0000001, settings)
        jax.block_until_ready(r)
        t_warm = time.perf_counter() - t0
        ok = int(np.sum(np.asarray(valid(r))))
        say(f"sweep: compile+first run {t_first:.1f} s, warm run {t_warm:.2f} s ({ok}/{n} runs valid)")
        fig.update(compile_first_s=round(t_first, 1), warm_s=round(t_warm, 2), valid=ok)
    else:
        t_warm = args.warm_time
        say(f"sweep: using the given warm time {t_warm:.2f} s")
    rss_forward = peak_rss_gb()
    say(f"peak resident memory after the forward sweep: {rss_forward:.2f} GB")
    fig["peak_rss_forward_gb"] = round(rss_forward, 2)

    # Baseline: scipy solve_ivp, one condition at a time (before the gradient, whose compile is long).
    if args.baseline_only:
        t_base, nfev, m = baseline(vessel, settings, W, A, args)
    else:
        # In a fresh child process with one CPU device, as a SciPy user would run it. In the process that
        # had just run the sweep the same baseline runs took about twice as long (the cause was not found;
        # benchmarks/README.md), which flattered the ratio; the child gives the conservative figure.
        t_base, nfev, m = baseline_in_child(args, t_warm)
    say(f"baseline scipy solve_ivp(RK45): {m} runs in {t_base * m / n:.1f} s ({nfev} RHS calls"
        f"{'' if args.baseline_only else ', in a fresh process with one CPU device'}) "
        f"-> {t_base:.1f} s for the full sweep (scaled); jaxses warm sweep is {t_base / t_warm:.1f} x faster")
    if args.baseline_only:
        print("BASELINE " + json.dumps({"t_base": t_base, "nfev": int(nfev), "m": int(m)}), flush=True)
        return
    fig["baseline"] = {"conditions": int(m), "rhs_calls": int(nfev), "scaled_s": round(t_base, 1),
                       "ratio": round(t_base / t_warm, 2)}

    if not args.skip_grad and args.warm_time is None:
        sel = sub_sweep(n, args.grad_runs)
        Wg, Ag = W[sel], A[sel]
        ng = len(sel)
        t_ref = t_warm
        if ng < n:
            # the ratio needs the forward time of the same runs: compile and time that sub-sweep too
            jax.block_until_ready(response_grid(vessel, Wg, Ag, settings))
            t0 = time.perf_counter()
            jax.block_until_ready(response_grid(vessel, Wg, Ag * 1.0000001, settings))
            t_ref = time.perf_counter() - t0
            say(f"gradient on a sub-sweep of {ng} of the {n} runs (indices {sel.tolist()}): its forward sweep "
                f"runs warm in {t_ref:.2f} s")
        # the loss is over the valid runs only (a run stopped outside the model has no RAO); where() picks
        # the tangents too, so the stopped runs contribute exactly zero, not NaN
        ok_g = jnp.asarray(np.asarray(valid(r))[sel])
        target = jax.lax.stop_gradient(jnp.where(ok_g, jnp.abs(r.heave[sel]), 0.0))
        names = GRAD_PARAMETERS[: args.grad_params]
        x0 = {nm: jaxses.get_parameter(vessel, nm) for nm in names}
        forward = args.grad_mode == "forward"
        gset = Settings(n_transient=args.transient, n_periods=args.periods, samples_per_period=32,
                        adjoint=diffrax.ForwardMode() if forward else
                        diffrax.RecursiveCheckpointAdjoint(checkpoints=args.checkpoints))

        def loss(x):
            v = set_parameters(vessel, x)
            rr = response_grid(v, Wg, Ag, gset)
            return jnp.sum(jnp.where(ok_g, jnp.abs(rr.heave) * 1.01 - target, 0.0) ** 2)

        g = jax.jit(jax.jacfwd(loss) if forward else jax.grad(loss))
        how = (f"forward mode, jax.jacfwd over {len(names)} parameters, diffrax.ForwardMode" if forward else
               f"reverse mode, jax.grad, diffrax.RecursiveCheckpointAdjoint(checkpoints={args.checkpoints})")
        say(f"gradient ({how}) of the least-squares loss over {ng} runs: tracing ({load_average()})")
        t0 = time.perf_counter()
        lowered = g.lower(x0)
        t_gl = time.perf_counter() - t0
        say(f"  trace+lower {t_gl:.1f} s; compiling")
        t0 = time.perf_counter()
        compiled = lowered.compile()
        t_gc = time.perf_counter() - t0
        say(f"  compile {t_gc:.1f} s; running ({load_average()})")
        t0 = time.perf_counter()
        grad = jax.block_until_ready(compiled(x0))
        t_g = time.perf_counter() - t0
        say(f"  run {t_g:.2f} s = {t_g / t_ref:.2f} x the warm forward sweep of the same {ng} runs")
        say("  d loss / d " + ", ".join(f"{nm} = {float(grad[nm]):.6g}" for nm in names))
        fig["gradient"] = {"mode": args.grad_mode, "runs": int(ng), "trace_lower_s": round(t_gl, 1),
                           "compile_s": round(t_gc, 1), "run_s": round(t_g, 2), "forward_s": round(t_ref, 2),
                           "ratio": round(t_g / t_ref, 2), "value": {nm: float(grad[nm]) for nm in names}}

    say(f"peak resident memory: {rss_forward:.2f} GB after the forward sweep, {peak_rss_gb():.2f} GB at the end")
    say(f"end: {load_average()}")
    say("targets: warm sweep <= 20 s, >= 30x baseline, gradient <= 5x forward, memory <= 4 GB")
    fig["peak_rss_end_gb"] = round(peak_rss_gb(), 2)
    append_record("simulator", args, fig, load_start)


if __name__ == "__main__":
    main()
