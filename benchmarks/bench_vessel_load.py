"""Loading a shipped vessel in a new process: with the shipped fitted models against fitting afresh.

Each case runs `jaxses.load_vessel(NAME)` in a fresh Python process with an empty user cache
($JAXSES_CACHE_DIR in a temporary folder): "shipped" as a user's first run has it (the fits of the shipped
vessels are found in jaxses/vessels/fitted, docs/design.md 3.13), "fit" with the shipped fits hidden, so the
hull radiation state space and the cushion-water model are fitted as they were in every process before the
fits were kept (the patch spectrum is still read from the package). Reports the load time of each (inside
the process, after the imports) and the ratio fit/shipped; a dated record goes to benchmarks/results.jsonl
(benchmarks/_record.py).

    python benchmarks/bench_vessel_load.py [--vessel HYDROSES]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _record import append_record, load_average  # noqa: E402

SCRIPT = """
import json, sys, time
import jaxses
from jaxses import _fitted_models
if sys.argv[2] == "fit":
    _fitted_models.SHIPPED_FITS = _fitted_models.SHIPPED_FITS.parent / "no-shipped-fits"
t0 = time.perf_counter()
jaxses.load_vessel(sys.argv[1])
print(json.dumps({"load_s": time.perf_counter() - t0}))
"""


def one(vessel, case):
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "JAXSES_CACHE_DIR": tmp}
        res = subprocess.run([sys.executable, "-c", SCRIPT, vessel, case], env=env, capture_output=True, text=True)
        if res.returncode:
            raise SystemExit(f"{case} failed:\n{res.stderr[-3000:]}")
        return round(json.loads(res.stdout.strip().splitlines()[-1])["load_s"], 3)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vessel", default="HYDROSES")
    args = ap.parse_args(argv)
    load_start = load_average()
    shipped = one(args.vessel, "shipped")
    fit = one(args.vessel, "fit")
    print(f"{args.vessel}: load {shipped:.3f} s with the shipped fits, {fit:.1f} s fitting afresh "
          f"(x{fit / shipped:.0f})")
    append_record("vessel_load", args, {"shipped_s": shipped, "fit_s": fit, "ratio": round(fit / shipped, 1)},
                  load_start)


if __name__ == "__main__":
    main()
