"""Study: how noisy the nonlinear model's calibration loss is, and why, as a function of the integration
tolerance (docs/design.md 3.12, the Levenberg-Marquardt noise-floor stop).

The time-domain model's integration error does not vary smoothly with the parameters (the adaptive step
sequence moves with them), so the weighted residuals r_i = (p_i - m_i)/sigma_i (calibration.problem) carry
a noise e_i. Their loss L = sum r_i^2 then
carries 2 sum r_i e_i: with independent e_i its standard deviation is

    s_L = 2 sqrt(sum r_i^2 s_i^2),   s_i the standard deviation of e_i (in standard errors sigma_i),

and since sigma_i is a small fraction of the output (6 %, median, here), a relative output noise of a few
rtol is a loss noise of tens to hundreds of rtol relative to L.

For each rtol (atol = rtol / 100, as the shipped set's 1e-8 / 1e-10) this script compiles the residuals of
the A = 0.01 m rows of calibration/data/dutses_captive_nonlinear.csv (6 conditions, 54 residual components,
the sidecar's 4 parameters), evaluates them at the true parameters moved along one unconstrained parameter
z_j by h = k delta, k = -K ... K, fits a quadratic in h to each component and to L, and prints

* s_rel: the median over components of the scatter about the quadratic relative to |p_i| (the output's own
  relative noise, to compare with rtol),
* s_i: the median scatter in standard errors, and the loss's observed scatter s_L / L against the prediction
  above from the same s_i (the two agree if the noise is independent between components),
* the smooth part's decrease the quadratic predicts over the sweep against s_L (what a finite difference of
  step delta sees).

Run:  python docs/studies/nonlinear_loss_noise.py [--rtol 1e-6 1e-7 1e-8 1e-9] [--k 10] [--delta 1e-5]
      [--param 0]   (about 4 minutes per tolerance on two cores, most of it compiling the residuals)
The figures it printed are in docs/design.md 3.12.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)

DATA = Path(__file__).resolve().parents[2] / "calibration" / "data" / "dutses_captive_nonlinear.csv"


def sweep(rtol: float, k: int, delta: float, j: int, amplitude: float = 0.01):
    """Residuals [2k+1, n] and predictions' magnitudes |p| [n] along z_j at the given tolerance."""
    import equinox as eqx
    import jax.numpy as jnp

    from calibration import load_data, load_vessel, make_problem
    from calibration.models import get_model
    from calibration.problem import frequency_range, residuals
    from jaxses import Settings

    vessel = load_vessel("DUTSES")
    data = load_data(str(DATA), vessel_name=vessel.name, omega_range=frequency_range(vessel))
    md = data.metadata
    data = data.select(data.rows_at("amplitude", [amplitude]))
    settings = Settings(**{**md["settings"], "rtol": rtol, "atol": rtol / 100})
    model, prepare = get_model("nonlinear")
    params = md["fit_parameters"]
    pr = make_problem(data, vessel, params, settings=settings, model=model, prepare=prepare,
                      initial={n: md["true_parameters"][n] for n in params})
    # make_problem caps a forward-mode fit's tolerances at FORWARD_MODE_RTOL / _ATOL; the study sets its own
    pr = dataclasses.replace(pr, settings=dataclasses.replace(pr.settings, rtol=rtol, atol=rtol / 100))
    f = eqx.filter_jit(residuals)
    z0 = jnp.asarray(pr.z0)
    t = time.perf_counter()
    r0 = np.asarray(f(z0, pr))
    compile_s = time.perf_counter() - t
    hs = delta * np.arange(-k, k + 1)
    t = time.perf_counter()
    rs = np.stack([np.asarray(f(z0.at[j].add(h), pr)) for h in hs])
    run_s = (time.perf_counter() - t) / len(hs)
    # |p_i| from the residuals themselves (calibration.problem: a complex row's pair r = (Re p - m_re,
    # Im p - m_im)/sigma; an amplitude or mean row's r = (|p| - m)/sigma and a zero second component)
    n = len(r0) // 2
    sigma, mode = np.asarray(pr.sigma), np.asarray(pr.mode)
    re = np.asarray(pr.measured_re) + sigma * r0[:n]
    im = np.where(mode == 0, np.asarray(pr.measured_im) + sigma * r0[n:], 0.0)
    amp = np.concatenate([np.hypot(re, im)] * 2)
    sigma = np.concatenate([sigma] * 2)
    used = np.concatenate([np.asarray(pr.active)] * 2) & (np.abs(r0) > 0)
    return hs, rs[:, used], (amp / sigma)[used], params[j], compile_s, run_s


def scatter(hs, y):
    """Standard deviation of y about its least-squares quadratic in hs (per column), and the quadratic's
    change from the sweep's first to its last point."""
    V = np.vander(hs / hs.max(), 3)
    coef, *_ = np.linalg.lstsq(V, y, rcond=None)
    fit = V @ coef
    dof = len(hs) - 3
    return np.sqrt(np.sum((y - fit) ** 2, axis=0) / dof), fit[-1] - fit[0]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rtol", type=float, nargs="+", default=[1e-6, 1e-7, 1e-8, 1e-9])
    ap.add_argument("--k", type=int, default=10, help="points on each side of the truth (default 10)")
    ap.add_argument("--delta", type=float, default=1e-5, help="spacing in the unconstrained parameter")
    ap.add_argument("--param", type=int, default=0, help="index of the parameter moved (default 0)")
    a = ap.parse_args(argv)
    print("rtol | s_rel (median |e_i|/|p_i|, /rtol) | s_i [se] median | L | s_L/L observed | predicted | "
          "smooth change of L over the sweep / s_L | compile s | s per evaluation")
    for rtol in a.rtol:
        hs, rs, p_over_sigma, name, compile_s, run_s = sweep(rtol, a.k, a.delta, a.param)
        s_i, _ = scatter(hs, rs)
        L = np.sum(rs**2, axis=1)
        s_L, dL = scatter(hs, L)
        r_mid = rs[a.k]
        predicted = 2 * np.sqrt(np.sum(r_mid**2 * s_i**2))
        s_rel = np.median(s_i / p_over_sigma)
        print(f"{rtol:.0e} | {s_rel:.2e} ({s_rel / rtol:.2f}) | {np.median(s_i):.2e} | {L[a.k]:.4f} | "
              f"{s_L / L[a.k]:.2e} | {predicted / L[a.k]:.2e} | {abs(dL) / s_L:.3g} | {compile_s:.0f} | "
              f"{run_s:.2f}   (moved: {name}, delta {a.delta:g}, {len(hs)} points)", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
