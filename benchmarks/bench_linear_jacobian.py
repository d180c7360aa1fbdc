"""Compile and warm time of the linear-model calibration residual + Jacobian: the state matrix J and the
forcing vector F_hat by central differences of the right-hand side (what `calibration.models.linear_model`
does) against forward mode (jax.jacfwd, the baseline), in one run.

    python benchmarks/bench_linear_jacobian.py [--data calibration/data/dutses_captive.csv] [--vessel DUTSES]
                                              [--repeat 5]

Both variants fit the data file's sidecar parameters through `calibration.problem.evaluate` (residuals and
their forward-mode Jacobian in the parameters), from the sidecar's start values. A fit differentiates the
model once more in the parameters, so with forward-mode J the compiled graph holds third derivatives through
the stern-bag solve; with differences, first. Printed: compile (first call) and warm times of each, their
ratios, and the largest relative difference of the residuals and of the Jacobian between the two (the
differences' step is 1e-6 of jaxses.simulate.state_scale). The baseline runs first, so the variant under
test sees any load the baseline left. One JSON record is appended to benchmarks/results.jsonl
(benchmarks/_record.py); benchmarks/README.md has the figures.
"""

from __future__ import annotations

import argparse
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))
sys.path.insert(0, HERE)

from _record import append_record, best_time, load_average  # noqa: E402


def forward_mode_pair():
    """(model, prepare) of the linear model with J and F_hat by forward mode (the baseline): the package's
    `LINEAR_MODEL` on a linearisation point without a difference scale."""
    from calibration.models import LINEAR_MODEL, LinearPoint
    from jaxses.equilibrium import equilibrium
    from jaxses.linear import calm_jacobian, equilibrium_forcing

    def prepare(vessel):
        eq = equilibrium(vessel)
        jac = calm_jacobian(vessel, equilibrium_forcing(vessel, eq, 1.0, 0.0), eq, radiation="exact")
        return LinearPoint(eq=eq, jacobian=jac, difference_scale=None)

    return LINEAR_MODEL, prepare


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=os.path.join(os.path.dirname(HERE), "calibration", "data",
                                                   "dutses_captive.csv"))
    ap.add_argument("--vessel", default="DUTSES", help="the vessel the data file was made with")
    ap.add_argument("--repeat", type=int, default=5, help="warm calls of each (best is kept)")
    a = ap.parse_args(argv)
    load_start = load_average()

    import jax
    import jax.numpy as jnp
    import numpy as np

    from calibration import load_data, load_vessel, make_problem
    from calibration.models import get_model
    from calibration.problem import evaluate, frequency_range

    vessel = load_vessel(a.vessel)
    data = load_data(a.data, vessel_name=vessel.name, omega_range=frequency_range(vessel))
    md = data.metadata
    if md.get("model") != "linear":
        raise SystemExit(f"{a.data}: made by the {md.get('model')!r} model; this benchmark needs a linear set")
    variants = {"forward_mode": forward_mode_pair(), "differences": get_model("linear")}
    print(f"{a.data}: {len(data)} rows, parameters {', '.join(md['fit_parameters'])}; jax {jax.__version__}, "
          f"cpu count {os.cpu_count()}, load average {os.getloadavg()[0]:.1f}")
    figures, outputs = {}, {}
    for name, (model, prepare) in variants.items():
        pr = make_problem(data, vessel, md["fit_parameters"], model=model, prepare=prepare,
                          initial=md["start_parameters"])
        z0 = jnp.asarray(pr.z0)
        t = time.perf_counter()
        out = jax.block_until_ready(evaluate(z0, pr))
        compile_s = time.perf_counter() - t
        warm_s, _ = best_time(lambda: jax.block_until_ready(evaluate(z0 + 1e-4, pr)), a.repeat)  # noqa: B023
        outputs[name] = [np.asarray(x) for x in out[:2]]
        figures[name] = {"compile_s": round(compile_s, 2), "warm_ms": round(warm_s * 1e3, 3)}
        print(f"  {name:13s} residual + Jacobian: compile {compile_s:7.1f} s, warm {warm_s * 1e3:8.2f} ms", flush=True)
    (jf, rf), (jd, rd) = outputs["forward_mode"], outputs["differences"]
    figures["compile_ratio"] = round(figures["forward_mode"]["compile_s"] / figures["differences"]["compile_s"], 3)
    figures["warm_ratio"] = round(figures["forward_mode"]["warm_ms"] / figures["differences"]["warm_ms"], 3)
    figures["residual_max_rel_diff"] = float(np.max(np.abs(rd - rf)) / np.max(np.abs(rf)))
    figures["jacobian_max_rel_diff"] = float(np.max(np.abs(jd - jf)) / np.max(np.abs(jf)))
    print(f"forward mode / differences: compile x{figures['compile_ratio']:.2f}, warm x{figures['warm_ratio']:.2f}; "
          f"max relative difference: residuals {figures['residual_max_rel_diff']:.2e}, "
          f"Jacobian {figures['jacobian_max_rel_diff']:.2e}")
    append_record("linear_jacobian", a, figures, load_start)
    return figures


if __name__ == "__main__":
    main()
