"""The benchmarks' results file: one JSON record per run appended to benchmarks/results.jsonl.

A record holds "benchmark" (its name), "date" (local time, ISO 8601 to the second), "machine" (architecture
and CPU count), "jax" (version), "load_start" and "load_end" (the 1, 5 and 15 minute load averages when the
run began and ended: timings are only comparable between quiet runs), "args" (the command-line arguments)
and the benchmark's own figures as further keys (times in seconds unless the key says otherwise), the format
benchmarks/bench_cushion_water.py writes. benchmarks/README.md describes each benchmark's figures.
`best_time` is the timing loop the scripts share. Checked by tests/test_benchmarks.py.
"""

from __future__ import annotations

import datetime
import json
import os
import platform
import time
from pathlib import Path

RESULTS = Path(__file__).resolve().parent / "results.jsonl"


def load_average() -> list[float]:
    """The 1, 5 and 15 minute load averages, rounded to 0.01."""
    return [round(x, 2) for x in os.getloadavg()]


def best_time(f, repeat):
    """(best wall time [s], last result) of `repeat` calls of f()."""
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = f()
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def append_record(benchmark: str, args, figures: dict, load_start, path=None) -> dict:
    """Append one record (module docstring) to `path` (default benchmarks/results.jsonl) and return it.
    `args`: an argparse.Namespace or a dict; `figures`: JSON-serialisable values (NumPy scalars are turned
    into Python numbers); `load_start`: load_average() taken when the run began."""
    import jax

    rec = {"benchmark": benchmark, "date": datetime.datetime.now().isoformat(timespec="seconds"),
           "machine": f"{platform.machine()} {os.cpu_count()} CPUs", "jax": jax.__version__,
           "load_start": list(load_start), "load_end": load_average(),
           "args": dict(args if isinstance(args, dict) else vars(args))}
    rec.update(figures)
    line = json.dumps(rec, default=_plain)
    with open(RESULTS if path is None else path, "a") as f:
        f.write(line + "\n")
    return json.loads(line)


def _plain(x):
    """NumPy and JAX scalars and arrays as Python numbers and lists (json's fallback)."""
    if hasattr(x, "tolist"):
        return x.tolist()
    raise TypeError(f"{type(x).__name__} is not JSON serialisable")
