"""The `jaxses` command line.

    jaxses raos VESSEL [options]        RAO table (netCDF + CSV) and plots from the nonlinear simulation
    jaxses linear VESSEL [options]      the same from the linear frequency-domain model (fast)
    jaxses equilibrium VESSEL           calm-water sinkage, trim, pressures, flows and gaps
    jaxses hydro VESSEL_OR_MESH ...     hull hydromechanics with the panel method (jaxses.hydro)
    jaxses calibrate DATA ...           fit model parameters to tank data (calibration package)

VESSEL is a shipped name (HYDROSES, DUTSES) or a path to a TOML vessel file.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from .simulate import Settings

# The simulation settings of `jaxses raos`: the library's Settings() except where the command line
# deliberately differs (each such option's help says why). The option defaults are read from RAO_SETTINGS,
# and SETTINGS_OPTIONS names the Settings field behind each option (tests/test_command_line.py::
# test_defaults_come_from_settings checks both against Settings()).
RAO_SETTINGS_OVERRIDES = dict(n_transient=10)
RAO_SETTINGS = Settings(**RAO_SETTINGS_OVERRIDES)
SETTINGS_OPTIONS = {"periods": "n_periods", "transient_periods": "n_transient",
                    "samples_per_period": "samples_per_period"}

DEFAULT_GRIDS = {
    # omega range [rad/s] and levels as in the paper's figures
    "HYDROSES": dict(omega=(0.2, 1.4), steepness=[0.01, 0.05, 0.10, 0.15]),
    "DUTSES": dict(omega=(2.0, 7.0), amplitude=[0.01, 0.02, 0.03, 0.04]),
}


def _grid_args(p):
    p.add_argument("--omega-min", type=float, help="lowest wave frequency [rad/s] (> 0)")
    p.add_argument("--omega-max", type=float, help="highest wave frequency [rad/s]")
    p.add_argument("--n-omega", type=int, default=16, help="number of wave frequencies (default 16)")
    p.add_argument("--omega", type=float, nargs="+", help="explicit wave frequencies [rad/s] (overrides the range)")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--steepness", type=float, nargs="+", help="wave steepness levels kA (e.g. 0.01 0.05 0.10 0.15)")
    g.add_argument("--amplitude", type=float, nargs="+", help="wave amplitudes [m] (e.g. 0.01 0.02 0.03 0.04)")
    p.add_argument("--heading", choices=["head", "following"], default="head", help="wave heading (default head)")
    p.add_argument("--experiment", choices=["free", "captive"],
                   help="override the vessel file's experiment type: free (heave+pitch) or captive (wave forces)")


def _grid(args, vessel_name):
    d = DEFAULT_GRIDS.get(vessel_name.upper(), DEFAULT_GRIDS["HYDROSES"])
    if args.omega:
        omega = np.asarray(args.omega, float)
    else:
        lo = args.omega_min if args.omega_min is not None else d["omega"][0]
        hi = args.omega_max if args.omega_max is not None else d["omega"][1]
        if args.n_omega < 1:
            raise SystemExit("error: --n-omega must be >= 1")
        omega = np.linspace(lo, hi, args.n_omega)
    if args.steepness:
        return omega, dict(steepness=args.steepness)
    if args.amplitude:
        return omega, dict(amplitude=args.amplitude)
    return omega, {k: d[k] for k in ("steepness", "amplitude") if k in d}


def _load(args):
    import dataclasses

    from .vessel_io import load_vessel

    v = load_vessel(args.vessel)
    if getattr(args, "experiment", None):
        v = dataclasses.replace(v, experiment=args.experiment)  # a static field: a new pytree structure
    return v


def cmd_raos(args, linear=False):
    from . import io
    from .sweep import linear_raos, raos

    vessel = _load(args)
    omega, level = _grid(args, vessel.name)
    out = Path(args.out or f"raos_{vessel.name.lower()}")
    out.mkdir(parents=True, exist_ok=True)
    if linear:
        ds = linear_raos(vessel, omega, heading=args.heading)
        stem = f"{vessel.name.lower()}_linear"
    else:
        settings = Settings(**{field: getattr(args, dest) for dest, field in SETTINGS_OPTIONS.items()})
        ds = raos(vessel, omega, **level, settings=settings, heading=args.heading, progress=not args.quiet,
                  on_failure=args.on_failure)
        stem = vessel.name.lower()
    if "status" in ds:
        bad = ds["status"].values[ds["status"].values != "ok"]
        for msg in bad:
            print(f"warning: {msg}", file=sys.stderr)
    nc = io.save_netcdf(ds, out / f"{stem}_raos.nc")
    csv = io.save_csv(ds, out / f"{stem}_raos.csv")
    pngs = io.save_plots(ds, out, stem)
    if not args.quiet:
        print(io.describe(ds))
    print(f"wrote {nc}, {csv} and {len(pngs)} plots in {out}/")
    return 0


def cmd_equilibrium(args):
    from .equilibrium import check_equilibrium, equilibrium

    vessel = _load(args)
    eq = check_equilibrium(equilibrium(vessel), vessel)
    units = dict(heave="m", pitch="rad", p_c="Pa", p_s="Pa", gap_bow="m", gap_stern="m", lift_to_weight="-",
                 residual="-")
    for f in eq.__dataclass_fields__:
        if f == "bag_solution":
            continue
        print(f"{f:>18} = {float(getattr(eq, f)):.6g} {units.get(f, 'm^3/s' if f.startswith('q_') else '')}")
    _print_steady_cushion_wave(vessel, float(eq.p_c))
    return 0


def _print_steady_cushion_wave(vessel, p_c):
    """The steady cushion wave of the mean cushion pressure p_c [Pa]: the water's elevation at the bow and
    stern seal lines [m] and the wave resistance R = p_c B_c (zeta_bow - zeta_stern) [N] (docs/design.md
    3.2.2). With dynamic water it is the model's own, part of the equilibrium above (the water states at rest
    under p_c, `jaxses.cushion_water.water_steady_state`, at the vessel's depth; the seal gaps are measured
    from it); with rigid or static water it is not in the model, and the pressure patch on deep water
    (`jaxses.cushion_steady`) gives it as an estimate. Checked by tests/test_command_line.py."""
    import math

    L, B, U = float(vessel.cushion_length), float(vessel.cushion.beam), float(vessel.speed)
    water = vessel.cushion.water
    if water is not None:
        from .cushion_water import water_edge_elevation, water_steady_state

        z_bow, z_stern = (float(z) for z in water_edge_elevation(water, water_steady_state(water, p_c), p_c))
        r_w = p_c * B * (z_bow - z_stern)
        depth = float(vessel.environment.depth)
        where = "deep water" if math.isinf(depth) else f"{depth:g} m deep water"
        head = f"steady cushion wave (dynamic water, {where}), in the equilibrium above:"
    else:
        from .cushion_steady import steady_elevation, steady_wave_resistance

        env = vessel.environment
        rho, g = float(env.rho_water), float(env.g)
        note = "" if math.isinf(float(env.depth)) else f"; the water is {float(env.depth):g} m deep"
        z_bow, z_stern = (p_c * float(z) for z in steady_elevation([0.5 * L, -0.5 * L], L, B, U, rho=rho, g=g))
        r_w = steady_wave_resistance(p_c, L, B, U, rho=rho, g=g)
        head = (f"steady cushion wave (deep-water estimate{note}), not in the equilibrium above "
                f"(cushion.free_surface = {vessel.cushion.free_surface!r}):")
    print(head)
    print(f"{'zeta_bow_seal':>18} = {z_bow:.6g} m")
    print(f"{'zeta_stern_seal':>18} = {z_stern:.6g} m")
    print(f"{'wave_resistance':>18} = {r_w:.6g} N")


def cmd_hydro(argv):
    try:
        from .hydro.cli import main as hydro_main
    except ImportError as e:  # pragma: no cover - the panel solver ships with the package
        print(f"error: the panel-method command is not available ({e})", file=sys.stderr)
        return 2
    return hydro_main(argv)


def cmd_calibrate(argv):
    try:
        from calibration.cli import main as cal_main
    except ImportError as e:  # pragma: no cover
        print(f"error: the calibration package is not available ({e})", file=sys.stderr)
        return 2
    return cal_main(argv)


def build_parser():
    ap = argparse.ArgumentParser(prog="jaxses", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="command", required=True)
    for name, help_ in (("raos", "RAOs and added resistance from the nonlinear time-domain simulation"),
                        ("linear", "RAOs from the linear frequency-domain model")):
        p = sub.add_parser(name, help=help_, description=help_)
        p.add_argument("vessel", help="shipped vessel name (HYDROSES, DUTSES) or path to a vessel TOML file")
        _grid_args(p)
        p.add_argument("--out", help="output folder (default raos_<vessel>)")
        p.add_argument("--quiet", action="store_true", help="no progress bar and no table on the terminal")
        if name == "raos":
            p.add_argument("--periods", type=int, default=RAO_SETTINGS.n_periods,
                           help="encounter periods analysed (default %(default)s, Settings.n_periods)")
            p.add_argument("--transient-periods", type=int, default=RAO_SETTINGS.n_transient,
                           help="encounter periods discarded before the analysis (default %(default)s; the "
                                f"library's Settings.n_transient is {Settings().n_transient}: the run starts "
                                "from the linear steady state, scaled down where its cushion or bag pressure "
                                "amplitude would exceed half the mean pressure, as in steep waves "
                                "(docs/design.md 3.9); a RAO table over the paper's steepness levels has such "
                                "runs, and the longer transient covers their nonlinear settling)")
            p.add_argument("--samples-per-period", type=int, default=RAO_SETTINGS.samples_per_period,
                           help="output samples per period (default %(default)s, Settings.samples_per_period)")
            p.add_argument("--on-failure", choices=["raise", "mask"], default="mask",
                           help="a condition that leaves physics (e.g. kA = 0.15 in very long waves, where A is "
                                "tens of metres): write NaN with the reason in the 'status' variable and print "
                                "it (mask, default) or stop with the reason (raise)")
    p = sub.add_parser("equilibrium", help="calm-water equilibrium of a vessel")
    p.add_argument("vessel", help="shipped vessel name or TOML path")
    sub.add_parser("hydro", help="panel-method hydromechanics (see 'jaxses hydro --help')", add_help=False)
    sub.add_parser("calibrate", help="fit parameters to tank data (see 'jaxses calibrate --help')", add_help=False)
    return ap


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv and argv[0] == "hydro":
        return cmd_hydro(argv[1:])
    if argv and argv[0] == "calibrate":
        return cmd_calibrate(argv[1:])
    args = build_parser().parse_args(argv)
    try:
        if args.command == "raos":
            return cmd_raos(args)
        if args.command == "linear":
            return cmd_raos(args, linear=True)
        if args.command == "equilibrium":
            return cmd_equilibrium(args)
    except (ValueError, RuntimeError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 1


if __name__ == "__main__":
    raise SystemExit(main())
