"""Second-process start-up with JAX's persistent compilation cache (target: a second
`jaxses raos HYDROSES --n-omega 8 --periods 30` spends <= 10 s compiling).

Runs the same `jaxses raos` command twice, each in a fresh process sharing one fresh cache folder
($JAXSES_CACHE_DIR in a temporary folder), with JAX's compile log on (jax_log_compiles), and reports for each
process: the wall time, the time JAX spent tracing, lowering and compiling every program (summed from its
log lines "Finished tracing", "Finished jaxpr to MLIR module conversion", "Finished XLA
compilation"), the cache hits, and the ratio second/first. A dated record goes to benchmarks/results.jsonl
(benchmarks/_record.py).

    python benchmarks/bench_compilation_cache.py [--vessel HYDROSES] [--n-omega 8] [--periods 30]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _record import append_record, load_average  # noqa: E402

PHASES = {"trace_s": r"Finished tracing .*? in ([0-9.e+-]+) sec",
          "lower_s": r"Finished jaxpr to MLIR module conversion .*? in ([0-9.e+-]+) sec",
          "compile_s": r"Finished XLA compilation of .*? in ([0-9.e+-]+) sec"}


def one_process(cmd, env) -> dict:
    t0 = time.perf_counter()
    res = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if res.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{res.stderr[-3000:]}")
    log = res.stderr
    fig = {"wall_s": round(wall, 2)}
    for key, pat in PHASES.items():
        fig[key] = round(sum(float(x) for x in re.findall(pat, log)), 2)
    fig["cache_hits"] = len(re.findall(r"[Pp]ersistent compilation cache hit", log))
    fig["sweep_from_cache"] = "cache hit for 'jit__response_grid'" in log
    # the programs that still compiled (no cache hit), longest first
    slow = sorted(((float(t), n) for n, t in re.findall(r"Finished XLA compilation of (.*?) in ([0-9.e+-]+) sec", log)),
                  reverse=True)
    fig["longest_compiles"] = [f"{n} {t:.1f} s" for t, n in slow[:5]]
    return fig


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vessel", default="HYDROSES")
    ap.add_argument("--n-omega", type=int, default=8)
    ap.add_argument("--periods", type=int, default=30)
    ap.add_argument("--extra", nargs=argparse.REMAINDER, default=[], help="further `jaxses raos` arguments")
    args = ap.parse_args(argv)
    load0 = load_average()
    with tempfile.TemporaryDirectory() as tmp:
        env = {k: v for k, v in os.environ.items() if k not in ("JAX_COMPILATION_CACHE_DIR", "EQX_ON_ERROR")}
        env.update(JAXSES_CACHE_DIR=str(Path(tmp) / "cache"), JAXSES_COMPILATION_CACHE="1", JAX_LOG_COMPILES="1")
        runs = []
        for i in range(2):
            cmd = [sys.executable, "-m", "jaxses.cli", "raos", args.vessel, "--n-omega", str(args.n_omega),
                   "--periods", str(args.periods), "--quiet", "--out", str(Path(tmp) / f"out{i}"), *args.extra]
            runs.append(one_process(cmd, env))
            print(f"process {i + 1}: " + ", ".join(f"{k} {v}" for k, v in runs[-1].items()), flush=True)
    first, second = runs
    ratio = second["wall_s"] / first["wall_s"]
    print(f"second / first wall time: {ratio:.3f}; second process compiling (XLA) {second['compile_s']} s, "
          f"tracing {second['trace_s']} s, lowering {second['lower_s']} s (target: <= 10 s compiling)")
    append_record("compilation_cache", args, {"first": first, "second": second, "wall_ratio": round(ratio, 4)},
                  load0)


if __name__ == "__main__":
    main()
