"""The benchmark scripts' plumbing (not their timings): each parses its arguments (--help), and
benchmarks/_record.py appends one JSON record per run in the format benchmarks/README.md describes."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCH))
import _record  # noqa: E402


def test_append_record_writes_one_json_line_per_run(tmp_path):
    path = tmp_path / "results.jsonl"
    load = _record.load_average()
    assert len(load) == 3 and all(isinstance(x, float) for x in load)
    rec = _record.append_record("demo", {"n": 2}, {"warm_s": np.float64(1.25), "steps": np.arange(3)}, load,
                                path=path)
    _record.append_record("demo", {"n": 3}, {"warm_s": 2.0}, load, path=path)
    lines = path.read_text().splitlines()
    assert len(lines) == 2
    first = json.loads(lines[0])
    assert first == rec
    assert set(first) == {"benchmark", "date", "machine", "jax", "load_start", "load_end", "args", "warm_s",
                          "steps"}
    assert first["benchmark"] == "demo" and first["args"] == {"n": 2} and first["load_start"] == load
    assert first["warm_s"] == 1.25 and first["steps"] == [0, 1, 2] and len(first["load_end"]) == 3
    assert json.loads(lines[1])["args"] == {"n": 3}
    with pytest.raises(TypeError, match="object is not JSON serialisable"):
        _record.append_record("demo", {}, {"bad": object()}, load, path=tmp_path / "other.jsonl")


def test_best_time_is_the_fastest_of_repeat_calls_and_returns_the_last_result():
    calls = []
    t, out = _record.best_time(lambda: calls.append(len(calls)) or len(calls), 3)
    assert calls == [0, 1, 2] and out == 3 and 0.0 <= t < 1.0


@pytest.mark.parametrize("script, option", [("bench_calibration.py", "--optimizers"),
                                            ("bench_simulator.py", "--baseline-conditions"),
                                            ("bench_hydro.py", "--skip-capytaine"),
                                            ("bench_mesh_waterline.py", "--panels-per-wavelength"),
                                            ("bench_compilation_cache.py", "--n-omega"),
                                            ("bench_step_cost.py", "--inner"),
                                            ("bench_compile_parts.py", "--only"),
                                            ("bench_linear_jacobian.py", "--repeat"),
                                            ("bench_vessel_load.py", "--vessel")])
def test_benchmark_parses_its_arguments(script, option):
    """--help prints the usage and exits 0 (the script imports and builds its parser; nothing is run)."""
    root = BENCH.parent
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, str(BENCH / script), "--help"], capture_output=True, text=True,
                          cwd=root, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.startswith("usage:") and option in proc.stdout


def test_step_cost_stability_limit_against_closed_forms():
    """bench_step_cost.stability_limit, the explicit Runge-Kutta stability boundary along a ray: Heun's
    method (R = 1 + z + z^2/2) reaches |R| = 1 at z = -2 on the real axis and Bosh3's solution (any
    3-stage third-order method, R = 1 + z + z^2/2 + z^3/6) at z = -2.5127; on the imaginary axis Heun has
    |R(iy)|^2 = 1 + y^4/4 > 1 at once, and the third-order methods reach |R(iy)| = 1 at y = sqrt(3)."""
    import diffrax
    from bench_step_cost import stability_limit

    assert abs(stability_limit(diffrax.Heun.tableau, -1.0) - 2.0) < 2e-3
    assert abs(stability_limit(diffrax.Bosh3.tableau, -1.0) - 2.5127) < 2e-3
    assert stability_limit(diffrax.Heun.tableau, 1j) < 5e-3  # the grid's first points, within rounding
    assert abs(stability_limit(diffrax.Bosh3.tableau, 1j) - np.sqrt(3)) < 2e-3
