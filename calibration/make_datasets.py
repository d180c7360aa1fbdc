"""Make the SYNTHETIC tank-data sets shipped in calibration/data/ (they are simulator output, not measurements).

    python -m calibration.make_datasets [--only NAME ...] [--out calibration/data]

Each set is simulated by jaxses -- by the model named in its spec: "linear" (jaxses' linear frequency-domain
model, `calibration.models.linear_model`; what the shipped sets use, because the nonlinear time-domain model
takes many minutes to compile on two shared cores) or "nonlinear" (`jaxses.response`) -- for a vessel whose
calibratable parameters are set to documented "true" values (the shipped vessel file's assumed values times stated factors), on a test matrix laid out like
the paper's (Moulijn 1998, section 3): DUTSES captive wave-force tests at 3.72 m/s with wave amplitudes
0.01-0.04 m and omega 2-7 rad/s; DUTSES free sailing at 3.72 m/s; HYDROSES free sailing at the paper's
steepness levels kA = 0.01, 0.05, 0.10, 0.15 and omega 0.2-1.4 rad/s (every 0.1 rad/s). The DUTSES matrices
are thinned (fewer frequencies and levels than the paper).

Noise model ("realistic" tank scatter): for every row the standard deviation is
    sigma = rel * |a| + floor * max_rows_of_that_quantity |a|
(rel = 3 %, floor = 1 %; added resistance 10 % and 3 %), and the measured value is drawn as
    harmonic with phase:  a_meas = a + sigma (n1 + i n2)   (circular Gaussian; value = |a_meas|,
                                                             phase = arg a_meas)
    harmonic, no phase:   value = |a + sigma (n1 + i n2)|   (the amplitude of a noisy harmonic: never < 0;
                                                             ~ |a| + sigma n for |a| >> sigma)
    mean:                 value = a + sigma n1
with n1, n2 ~ N(0, 1) from numpy.random.default_rng(seed). The stated uncertainty is sigma. The JSON sidecar
of every CSV records the true parameters, the start values (the vessel file's), the parameters meant to be
fitted, the simulation settings, the noise model and the seed, so the set can be regenerated exactly.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time

import numpy as np

from jaxses import Settings, load_vessel
from jaxses._files import write_text

from .parameters import get_parameter

__all__ = ["DATASETS", "DatasetSpec", "draw", "synthesize", "template_rows", "drop_failed_conditions", "stop_reasons",
           "make_all", "main"]


@dataclasses.dataclass(frozen=True)
class DatasetSpec:
    """A synthetic test matrix. levels are amplitudes [m] (by="amplitude") or steepnesses kA (by="steepness");
    factors: true value = factor * vessel-file value of each parameter that differs from the vessel file;
    fit: the parameters meant to be fitted (default: all of the factors' names); units: display unit per
    quantity in the file; phases: quantities given with a phase; settings: jaxses.Settings keywords."""

    name: str
    vessel: str
    experiment: str
    omega: tuple
    levels: tuple
    by: str
    quantities: tuple
    factors: dict
    units: dict
    phases: tuple
    settings: dict
    rel: float = 0.03
    floor: float = 0.01
    rel_mean: float = 0.10
    floor_mean: float = 0.03
    seed: int = 0
    description: str = ""
    model: str = "nonlinear"
    fit: tuple = ()

    @property
    def params(self):
        """The parameters meant to be fitted: `fit` if given (a subset of the factors' names), else all."""
        return list(self.fit) if self.fit else list(self.factors)


DATASETS = {
    s.name: s
    for s in (
        DatasetSpec(
            name="dutses_captive", vessel="DUTSES", experiment="captive",
            omega=(2.0, 3.0, 4.0, 5.0, 6.0, 7.0), levels=(0.01, 0.04), by="amplitude",
            quantities=("heave_force", "pitch_moment", "cushion_pressure", "bag_pressure"),
            factors={"leakage.bow_coefficient": 1.25, "leakage.stern_coefficient": 0.8, "fan_cushion.slope": 1.2},
            units={"heave_force": "N", "pitch_moment": "N m", "cushion_pressure": "Pa", "bag_pressure": "Pa"},
            phases=("heave_force", "pitch_moment", "cushion_pressure", "bag_pressure"),
            settings={"n_transient": 3, "n_periods": 6, "samples_per_period": 32}, seed=1, model="linear",
            # at the truth the stern bag rests on the calm water (stern leakage 0.2 % of the bow's), so the
            # linear model cannot identify the stern coefficient (calibration/data/README.md): not fitted
            fit=("leakage.bow_coefficient", "fan_cushion.slope"),
            description="DUTSES captive wave-force tests (motions held at the calm-water equilibrium) at 3.72 m/s: "
                        "heave force, pitch moment, cushion and bag pressure amplitudes and phases; amplitudes "
                        "0.01 and 0.04 m (the paper's range), omega 2-7 rad/s."),
        DatasetSpec(
            name="dutses_captive_nonlinear", vessel="DUTSES", experiment="captive",
            omega=(2.0, 3.0, 4.0, 5.0, 6.0, 7.0), levels=(0.01, 0.02, 0.04), by="amplitude",
            quantities=("heave_force", "pitch_moment", "cushion_pressure", "bag_pressure", "added_resistance"),
            factors={"leakage.bow_coefficient": 1.25, "leakage.stern_coefficient": 0.8, "fan_cushion.slope": 1.2,
                     "bow_seal.length": 1.02},
            units={"heave_force": "N", "pitch_moment": "N m", "cushion_pressure": "Pa", "bag_pressure": "Pa",
                   "added_resistance": "N"},
            phases=("heave_force", "pitch_moment", "cushion_pressure", "bag_pressure"),
            settings={"n_transient": 3, "n_periods": 6, "samples_per_period": 32, "rtol": 1e-8, "atol": 1e-10},
            seed=5, model="nonlinear",
            description="DUTSES captive wave-force tests at 3.72 m/s made by the NONLINEAR time-domain model: "
                        "heave force, pitch moment, cushion and bag pressure amplitudes and phases and the mean "
                        "added resistance (paper eq. 4) at the paper's amplitudes 0.01, 0.02 and 0.04 m, omega "
                        "2-7 rad/s (the runs that stop, at 0.04 m where the cushion pressure falls below "
                        "ambient, are dropped and named in the sidecar); the truth includes a seal-geometry "
                        "parameter (the bow finger's length)."),
        DatasetSpec(
            name="hydroses_free", vessel="HYDROSES", experiment="free",
            omega=(0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4),
            levels=(0.01, 0.05, 0.10, 0.15), by="steepness",
            quantities=("heave_rao", "pitch_rao", "cushion_pressure_rao"),
            factors={"leakage.stern_coefficient": 0.8, "fan_cushion.slope": 1.2},
            units={"heave_rao": "m/m", "pitch_rao": "rad/rad", "cushion_pressure_rao": "-"},
            phases=("heave_rao", "pitch_rao", "cushion_pressure_rao"),
            settings={"n_transient": 3, "n_periods": 6, "samples_per_period": 32}, seed=3, model="linear",
            description="HYDROSES (full scale) free sailing at 45 kn: heave, pitch and cushion-pressure RAO "
                        "amplitudes and phases (relative to the incident crest at the centre of gravity, as a "
                        "tank measures them against its wave probe) at the paper's four steepness levels "
                        "kA = 0.01, 0.05, 0.10, 0.15 and its frequency range omega = 0.2-1.4 rad/s in steps of "
                        "0.1 rad/s (13 frequencies, across the pitch and cushion resonances)."),
        DatasetSpec(
            name="hydroses_free_nonlinear", vessel="HYDROSES", experiment="free",
            omega=(0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4),
            levels=(0.05, 0.10, 0.15), by="steepness",
            quantities=("heave_rao", "pitch_rao", "cushion_pressure_rao", "added_resistance_rao"),
            factors={"leakage.stern_coefficient": 0.8, "fan_cushion.slope": 1.2, "stern_seal.length_aft": 1.01},
            units={"heave_rao": "m/m", "pitch_rao": "rad/rad", "cushion_pressure_rao": "-",
                   "added_resistance_rao": "kN/m^2"},
            phases=("heave_rao", "pitch_rao", "cushion_pressure_rao"),
            settings={"n_transient": 3, "n_periods": 6, "samples_per_period": 32, "rtol": 1e-8, "atol": 1e-10},
            seed=7, model="nonlinear",
            description="HYDROSES (full scale) free sailing at 45 kn made by the NONLINEAR time-domain model: "
                        "heave, pitch and cushion-pressure RAO amplitudes and phases (relative to the incident "
                        "crest at the centre of gravity) and the added-resistance operator R_add/A^2 (paper "
                        "eq. 4) at the paper's steepness levels kA = 0.05, 0.10, 0.15 and its frequencies "
                        "omega = 0.2-1.4 rad/s every 0.1 rad/s (the runs that stop are dropped and named in the "
                        "sidecar); the truth includes a seal-geometry parameter (the stern bag's aft membrane "
                        "length, +1 %: the calm gap under the bag 0.086 m instead of 0.109 m)."),
    )
}


def template_rows(spec: DatasetSpec, speed: float):
    rows = []
    for lev in spec.levels:
        for w in spec.omega:
            for q in spec.quantities:
                r = dict(vessel=spec.vessel, experiment=spec.experiment, speed=speed, omega=float(w), quantity=q,
                         value=1.0, phase=0.0 if q in spec.phases else None, uncertainty=1.0,
                         unit=spec.units.get(q), run=f"{spec.name}-{len(rows) // len(spec.quantities) + 1:03d}")
                r["amplitude" if spec.by == "amplitude" else "steepness"] = float(lev)
                rows.append(r)
    return rows


def true_values(spec: DatasetSpec, vessel) -> dict:
    """{name: factor * vessel-file value}."""
    return {n: f * float(get_parameter(vessel, n)) for n, f in spec.factors.items()}


def draw(p, sigma, mean, has_phase, seed, noise: bool = True):
    """The documented noise (module docstring) on the exact complex model output p [n] with standard deviations
    sigma [n]; mean, has_phase: bool [n] per row. Returns (value, phase) (phase NaN where has_phase is False).
    noise=False returns the exact values (the random numbers are still drawn)."""
    p, sigma = np.asarray(p, dtype=complex), np.asarray(sigma, dtype=float)
    rng = np.random.default_rng(seed)
    n1, n2 = rng.standard_normal(len(p)), rng.standard_normal(len(p))
    k = 1.0 if noise else 0.0
    pm = p + k * sigma * (n1 + 1j * n2)
    value = np.where(mean, p.real + k * sigma * n1, np.abs(pm))
    phase = np.where(has_phase, np.angle(pm), np.nan)
    return value, phase


def drop_failed_conditions(spec: DatasetSpec, template, p, reasons=None):
    """Rows whose model output is not finite (a nonlinear run that stopped: p_c < 0, the wet deck, the bag
    model) are dropped by condition (omega, level): every row of such a condition goes, and the condition is
    named in the returned list (for the sidecar) and printed, with its reason: reasons(conditions) -> one
    sentence per (omega, level) (`stop_reasons`: the simulation's own words), else a generic one. A matrix
    with no condition left is refused."""
    lev = template.amplitude if spec.by == "amplitude" else template.steepness
    bad = ~np.isfinite(p)
    conds = sorted({(float(w), float(a)) for w, a, b in zip(template.omega, lev, bad) if b})
    if not conds:
        return template, p, []
    drop = np.zeros(len(p), bool)
    for w, a in conds:
        drop |= (template.omega == w) & (lev == a)
    if drop.all():
        raise RuntimeError(f"{spec.name}: the {spec.model} model gave no finite result at any condition of the matrix")
    generic = (f"the {spec.model} model gave no finite result (a run that left its physical range; `jaxses raos` "
               "names why)")
    said = reasons(conds) if reasons is not None else [generic] * len(conds)
    dropped = [{"omega": w, spec.by: a, "reason": r} for (w, a), r in zip(conds, said)]
    for d in dropped:
        print(f"{spec.name}: condition omega = {d['omega']:g} rad/s, {spec.by} = {d[spec.by]:g} dropped: "
              f"{d['reason']}")
    return template.select(~drop), p[~drop], dropped


def stop_reasons(spec: DatasetSpec, vessel, settings):
    """reasons(conditions) for `drop_failed_conditions`: the stopped (omega, level) conditions simulated again by
    one jaxses.raos call (the vessel at the set's truth, the set's settings, on the grid of their frequencies
    and levels: one equilibrium, one compile) and each one's stop in the simulation's words
    (jaxses.simulate.describe_failures), e.g. "the wet deck at the bow seal's attachment reached the water at
    t = 1.26 s ...". A vessel whose experiment is not the set's gets None (the generic reason)."""
    import jaxses

    if vessel.experiment != spec.experiment:
        return None

    def reasons(conds):
        ws, levels = sorted({w for w, _ in conds}), sorted({a for _, a in conds})
        status = jaxses.raos(vessel, ws, settings=settings, on_failure="mask", **{spec.by: levels})["status"].values
        out = []
        for w, a in conds:
            said = str(status[levels.index(a), ws.index(w)]).replace(f"{spec.by}={a:g}, omega={w:g} rad/s: ", "")
            out.append(said if said != "ok" else "the simulation run again gives a result (the stop was not "
                       "reproduced)")
        return out

    return reasons


def synthesize(spec: DatasetSpec, *, noise: bool = True, seed=None, values: dict | None = None,
               with_prediction: bool = False):
    """Simulate the test matrix of `spec` at the true parameters (or `values`) and return TankData (SI units
    inside, display units per row). noise=False gives the exact model output (twin experiments) with the same
    sigma. Returns (data, vessel), or (data, vessel, p) with with_prediction: p [n] the exact complex model
    output per row (normalised like the row's quantity), which the noise of `draw` is added to."""
    from .problem import make_problem, predict
    from .tankdata import QUANTITIES, TankData

    vessel = load_vessel(spec.vessel)
    truth = true_values(spec, vessel) if values is None else dict(values)
    start = {n: float(get_parameter(vessel, n)) for n in spec.params}
    template = TankData.from_rows(template_rows(spec, float(vessel.speed)))
    # settings only matter for the nonlinear model (None otherwise, so the fit's compiled function is reused)
    settings = Settings(**spec.settings) if spec.model == "nonlinear" else None
    from .models import get_model

    model, prepare = get_model(spec.model)
    # every parameter of the truth is set (the fitted ones, spec.params, may be a subset)
    pr = make_problem(template, vessel, list(truth), settings=settings, initial=truth, model=model,
                      prepare=prepare)
    p = predict(pr, pr.z0, reuse_fit_graph=False)
    reasons = stop_reasons(spec, pr.vessel_at(pr.z0), settings) if spec.model == "nonlinear" else None
    template, p, dropped = drop_failed_conditions(spec, template, p, reasons)
    q = template.quantity
    mean = np.array([QUANTITIES[x].kind == "mean" for x in q])
    size = np.where(mean, np.abs(p.real), np.abs(p))
    sigma = np.empty(len(p))
    for name in np.unique(q):
        m = q == name
        rel, floor = (spec.rel_mean, spec.floor_mean) if QUANTITIES[name].kind == "mean" else (spec.rel, spec.floor)
        sigma[m] = rel * size[m] + floor * max(size[m].max(), 1e-300)
    has_phase = np.isfinite(template.phase)
    value, phase = draw(p, sigma, mean, has_phase, spec.seed if seed is None else seed, noise=noise)
    metadata = {
        "synthetic": True,
        "description": spec.description + " SYNTHETIC: made by calibration/make_datasets.py with jaxses, "
                                          "not measured.",
        "true_parameters": truth,
        "start_parameters": start,
        "fit_parameters": spec.params,
        "model": spec.model,
        "settings": dict(spec.settings),
        "dropped_conditions": dropped,
        "noise": {"model": "sigma = rel*|a| + floor*max|a| per quantity; circular Gaussian for phased rows",
                  "rel": spec.rel, "floor": spec.floor, "rel_mean": spec.rel_mean, "floor_mean": spec.floor_mean,
                  "seed": spec.seed if seed is None else seed, "applied": bool(noise)},
    }
    data = dataclasses.replace(template, value=value, phase=phase, uncertainty=sigma, metadata=metadata,
                               source=f"synthetic:{spec.name}")
    return (data, vessel, p) if with_prediction else (data, vessel)


def write_dataset(data, folder, name) -> list[str]:
    """CSV (+ JSON sidecar with units and metadata) and netCDF copies, written atomically."""
    from .tankdata import save_csv, save_netcdf

    csv_path = os.path.join(folder, f"{name}.csv")
    save_csv(data, csv_path)
    side = {"units": {"speed": "m/s", "omega": "rad/s", "amplitude": "m", "phase": "rad"},
            "metadata": {k: v for k, v in data.metadata.items() if k != "units"}}
    write_text(os.path.join(folder, f"{name}.json"), json.dumps(side, indent=1) + "\n")
    nc_path = os.path.join(folder, f"{name}.nc")
    save_netcdf(data, nc_path)
    return [csv_path, nc_path]


def make_all(names=None, folder=None) -> dict:
    folder = folder or os.path.join(os.path.dirname(__file__), "data")
    os.makedirs(folder, exist_ok=True)
    out = {}
    for name in names or list(DATASETS):
        t0 = time.perf_counter()
        data, _ = synthesize(DATASETS[name])
        out[name] = write_dataset(data, folder, name)
        print(f"{name}: {len(data)} rows in {time.perf_counter() - t0:.1f} s -> {', '.join(out[name])}")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description="Make the synthetic tank-data sets of calibration/data/.")
    p.add_argument("--only", nargs="*", choices=list(DATASETS), help="make only these sets")
    p.add_argument("--out", default=None, help="output folder (default: calibration/data)")
    a = p.parse_args(argv)
    make_all(a.only, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
