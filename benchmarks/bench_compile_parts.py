"""What the compile time of one nonlinear simulation is made of.

Each piece that `jaxses.simulate` puts into its compiled graph is lowered and compiled on its own (JAX's
persistent compilation cache off, so every figure is a real compile), for one vessel and condition:

    warm_start        jaxses.simulate.initial_state with the warm start (the linear steady state at t = 0)
    bag_continuation  jaxses.simulate.initial_bag_solution (the bag solve continued to the initial state)
    rhs               jaxses.dynamics.rhs_with_bag_guess (one right-hand side with the volume derivatives)
    diagnostics       jaxses.dynamics.diagnostics (what a run records at each output time)
    simulate_cold     jaxses.simulate without the warm start
    simulate          jaxses.simulate as the sweeps run it

and prints, per piece, the time to trace and lower, the XLA compile time and the size of the lowered
program (StableHLO text, MB): the size is deterministic, the times depend on the machine's load. A dated
record goes to benchmarks/results.jsonl (benchmarks/_record.py).

    python benchmarks/bench_compile_parts.py [--vessel DUTSES] [--experiment captive] [--only PIECE ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("JAX_ENABLE_COMPILATION_CACHE", "false")  # every figure a real compile

sys.path.insert(0, str(Path(__file__).resolve().parent))
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import jaxses  # noqa: E402
from jaxses import dynamics  # noqa: E402
from jaxses.linear import equilibrium_forcing  # noqa: E402
from jaxses.simulate import initial_bag_solution, initial_state  # noqa: E402

from _record import append_record, load_average  # noqa: E402

PIECES = ("warm_start", "bag_continuation", "rhs", "diagnostics", "simulate_cold", "simulate")


def compile_figures(f, *args) -> dict:
    t0 = time.perf_counter()
    low = jax.jit(f).lower(*args)
    t1 = time.perf_counter()
    low.compile()
    t2 = time.perf_counter()
    return {"trace_lower_s": round(t1 - t0, 2), "compile_s": round(t2 - t1, 2),
            "hlo_mb": round(len(low.as_text()) / 1e6, 3)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vessel", default="DUTSES")
    ap.add_argument("--experiment", default="captive")
    ap.add_argument("--omega", type=float, default=3.0)
    ap.add_argument("--amplitude", type=float, default=0.01)
    ap.add_argument("--only", nargs="*", choices=PIECES, default=list(PIECES))
    args = ap.parse_args(argv)
    load0 = load_average()
    v = dataclasses.replace(jaxses.load_vessel(args.vessel), experiment=args.experiment)
    eq = jaxses.equilibrium(v)
    layout = dynamics.layout_of(v)
    a = args.amplitude

    def forcing(w):
        return equilibrium_forcing(v, eq, w, a)

    def cold(w):
        return initial_state(v, forcing(w), eq, layout, False)

    settings = jaxses.Settings(n_transient=1, n_periods=2)
    fns = {
        "warm_start": lambda w: initial_state(v, forcing(w), eq, layout, True),
        "bag_continuation": lambda w: initial_bag_solution(v, forcing(w), eq, cold(w))[0],
        "rhs": lambda w: dynamics.rhs_with_bag_guess(0.1, cold(w), (v, layout, forcing(w)), eq.bag_solution, 16)[:2],
        "diagnostics": lambda w: dynamics.diagnostics(0.1, cold(w), (v, layout, forcing(w)), eq.bag_solution, 16),
        "simulate_cold": lambda w: jaxses.simulate(v, forcing(w), eq,
                                                   dataclasses.replace(settings, warm_start=False)).d.p,
        "simulate": lambda w: jaxses.simulate(v, forcing(w), eq, settings).d.p,
    }
    figures = {}
    for name in args.only:
        figures[name] = compile_figures(fns[name], jnp.asarray(args.omega))
        fig = figures[name]
        print(f"{name:>17}: trace+lower {fig['trace_lower_s']:6.1f} s, compile {fig['compile_s']:6.1f} s, "
              f"HLO {fig['hlo_mb']:.2f} MB", flush=True)
    append_record("compile_parts", args, figures, load0)


if __name__ == "__main__":
    main()
