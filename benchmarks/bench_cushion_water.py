"""Cost of the dynamic water under the cushion (docs/design.md 3.2.1, 3.2.3) in the nonlinear sweep.

    python benchmarks/bench_cushion_water.py [--vessel HYDROSES] [--n-omega 8] [--steepness 0.05]
        [--periods 10] [--transient 5] [--repeat 2]

Runs the same jit-compiled sweep (jaxses.sweep.response_grid: one steepness x n_omega frequencies,
the full nonlinear model) with cushion.free_surface = "rigid" and "dynamic" in one process, interleaved
`--repeat` times, and prints each one's compile time, its best warm time, the steps taken, the number of
valid runs and the ratio dynamic / rigid of the warm times (the target: at most 1.3). The dynamic vessel is
the shipped file; the rigid one is `jaxses.vessels.design.designed_variant(name, "rigid")`, the same design
targets (pressures, calm seal gaps) met with rigid water (docs/design.md 3.8): the shipped seal lengths with
rigid water would put the bag in the water. Where the shipped vessel has hull-cushion coupling states
(cushion.hull_coupling, docs/design.md 3.2.3), a third sweep runs it without them ("dynamic, no coupling":
the same equilibrium) and the ratio coupled / uncoupled is their cost (the target: at most 1.3). The time
to build each vessel (the water model's fit, the coupling's fit, the rigid variant's design solve) is
printed separately. One JSON record per run is appended to benchmarks/results.jsonl (benchmarks/_record.py).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import jax
import numpy as np

from jaxses.simulate import Settings, valid
from jaxses.sweep import response_grid
from jaxses.vessels.design import designed_variant

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _record import append_record, load_average  # noqa: E402

UNCOUPLED = "dynamic, no coupling"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vessel", default="HYDROSES")
    ap.add_argument("--n-omega", type=int, default=8)
    ap.add_argument("--omega-min", type=float, default=0.3)
    ap.add_argument("--omega-max", type=float, default=1.2)
    ap.add_argument("--steepness", type=float, default=0.05)
    ap.add_argument("--periods", type=int, default=10)
    ap.add_argument("--transient", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)
    jax.config.update("jax_enable_x64", True)

    load_start = load_average()
    settings = Settings(n_transient=args.transient, n_periods=args.periods)
    omega = np.linspace(args.omega_min, args.omega_max, args.n_omega)
    from jaxses.waves import wavenumber

    vessels, build = {}, {}
    for fs in ("rigid", "dynamic"):
        t0 = time.perf_counter()
        vessels[fs] = designed_variant(args.vessel, fs)  # the shipped file for its own water
        build[fs] = time.perf_counter() - t0
    if vessels["dynamic"].cushion.hull_coupling is not None:
        import dataclasses

        v = vessels["dynamic"]
        vessels[UNCOUPLED] = dataclasses.replace(v, cushion=dataclasses.replace(v.cushion, hull_coupling=None))
        build[UNCOUPLED] = 0.0
    depth = vessels["rigid"].environment.depth
    amplitude = args.steepness / np.asarray(wavenumber(omega, depth))
    fns, compile_s, warm, out = {}, {}, {fs: [] for fs in vessels}, {}
    for fs, v in vessels.items():
        fns[fs] = jax.jit(lambda w, a, v=v: response_grid(v, w, a, settings))
        t0 = time.perf_counter()
        out[fs] = jax.block_until_ready(fns[fs](omega, amplitude))
        compile_s[fs] = time.perf_counter() - t0
        print(f"{fs}: vessel built in {build[fs]:.1f} s, sweep compile + first run {compile_s[fs]:.1f} s", flush=True)
    for _ in range(args.repeat):
        for fs in vessels:
            t0 = time.perf_counter()
            out[fs] = jax.block_until_ready(fns[fs](omega, amplitude))
            warm[fs].append(time.perf_counter() - t0)
    fig = {}
    for fs in vessels:
        r = out[fs]
        n_valid = int(np.sum(np.asarray(valid(r))))
        steps = int(np.sum(np.asarray(r.n_steps)))
        fig[fs] = {"build_s": round(build[fs], 2), "compile_s": round(compile_s[fs], 1),
                   "warm_s": round(min(warm[fs]), 3), "steps": steps, "valid": n_valid}
        print(f"{fs}: warm sweep {min(warm[fs]):.2f} s (best of {args.repeat}), steps {steps}, "
              f"valid runs {n_valid}/{omega.size}", flush=True)
    base = UNCOUPLED if UNCOUPLED in vessels else "dynamic"
    fig["ratio_warm"] = round(min(warm[base]) / min(warm["rigid"]), 3)
    if UNCOUPLED in vessels:
        fig["ratio_warm_coupling"] = round(min(warm["dynamic"]) / min(warm[UNCOUPLED]), 3)
    rec = append_record("cushion_water", args, fig, load_start)
    print(f"{base} / rigid warm sweep: {rec['ratio_warm']:.2f} (target <= 1.3)", flush=True)
    if UNCOUPLED in vessels:
        print(f"dynamic (coupled) / {UNCOUPLED} warm sweep: {rec['ratio_warm_coupling']:.2f} (target <= 1.3)",
              flush=True)
    print(f"load {load_start} -> {rec['load_end']}", flush=True)


if __name__ == "__main__":
    main()
