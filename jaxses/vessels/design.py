"""Design of the shipped vessel files: choose the assumed fan flows and seal lengths so that the SOLVED
calm-water equilibrium reproduces the paper's figures (docs/design.md 3.8).

    python -m jaxses.vessels.design            # print the chosen values and the resulting equilibrium
    python -m jaxses.vessels.design --write    # also write them into jaxses/vessels/*.toml

Targets: HYDROSES p_c = 11.11 kPa (Table 2; lift/weight 0.85 then follows from the mass), p_s = 1.02 p_c
(the DUTSES ratio 306/300, assumption), bow and stern calm-water gaps 0.10 m (assumption);
DUTSES (captive) p_c = 300 Pa, p_s = 306 Pa (Table 1), gaps 3.5 mm under the finger tips and 0.7 mm
under the bag (assumption). Unknowns: fan flows at the nominal pressure (fan_cushion.flow0,
fan_bag.flow0), bow_seal.length and stern_seal.length_aft.
Method: damped Newton on the targets with the Jacobian from jax.jacfwd through the implicitly
differentiated equilibrium solve. The gaps are those of the solved equilibrium, so with dynamic water
under the cushion (docs/design.md 3.2.1) they are measured from the steady cushion wave at the seal lines,
on which the seals ride.
"""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

import jax
import jax.numpy as jnp

from jaxses.equilibrium import equilibrium
from jaxses.vessel import get_parameter, set_parameters
from jaxses.vessel_io import load_vessel

HERE = Path(__file__).parent

DESIGNS = {
    "HYDROSES": {
        "unknowns": ["fan_cushion.flow0", "fan_bag.flow0", "bow_seal.length", "stern_seal.length_aft"],
        "targets": {"p_c": 11110.0, "p_s": 1.02 * 11110.0, "gap_bow": 0.10, "gap_stern": 0.10},
        # where Newton starts (else the vessel file's values): both seals clear of the water, so that each
        # gap depends on its seal's length (a seal in the water has gap 0 and a singular Jacobian)
        "start": {"bow_seal.length": 3.0, "stern_seal.length_aft": 13.0},
        # the same for a variant with rigid water (no steady cushion wave): shorter bag
        "start_rigid": {"bow_seal.length": 3.14, "stern_seal.length_aft": 9.0},
    },
    "DUTSES": {
        "unknowns": ["fan_cushion.flow0", "fan_bag.flow0", "bow_seal.length", "stern_seal.length_aft"],
        "targets": {"p_c": 300.0, "p_s": 306.0, "gap_bow": 3.5e-3, "gap_stern": 0.7e-3},
        "start_rigid": {"bow_seal.length": 0.1027, "stern_seal.length_aft": 0.30},
    },
}


def design(name, iterations=40, vessel=None, start=None):
    """(values, equilibrium): the unknowns of DESIGNS[name] that meet its targets, and the equilibrium there.
    vessel: a variant of the shipped vessel to design instead (e.g. another cushion.free_surface; default
    the shipped file); start: where Newton starts, {name: value} (default DESIGNS' start for the shipped
    file, else the variant's own values)."""
    spec = DESIGNS[name]
    if vessel is None:
        vessel = load_vessel(name)
        start = spec.get("start", {}) if start is None else start
    start = {} if start is None else start
    names, targets = spec["unknowns"], spec["targets"]
    x = jnp.array([float(start.get(n, get_parameter(vessel, n))) for n in names])
    tvals = jnp.array(list(targets.values()))

    @jax.jit
    def residual(x):
        eq = equilibrium(set_parameters(vessel, dict(zip(names, x))))
        return jnp.array([getattr(eq, k) for k in targets]) / tvals - 1.0

    jac = jax.jit(jax.jacfwd(residual))
    r = residual(x)
    for _ in range(iterations):
        size = float(jnp.max(jnp.abs(r)))
        if size < 1e-12:
            break
        step = jnp.linalg.solve(jac(x), r)
        # damped: halve the step until the residual is finite and smaller (a seal far from its design
        # water level, e.g. the steady cushion wave's trough at the stern, needs several such steps)
        for _ in range(30):
            x_new = x - step
            r_new = residual(x_new)
            if bool(jnp.all(jnp.isfinite(r_new))) and float(jnp.max(jnp.abs(r_new))) < size:
                break
            step = 0.5 * step
        else:
            break   # no step along the Newton direction lowers the residual: the returned eq says so
        x, r = x_new, r_new
    eq = equilibrium(set_parameters(vessel, dict(zip(names, x))))
    return dict(zip(names, map(float, x))), eq


def designed_variant(name, free_surface):
    """The shipped vessel `name` with cushion.free_surface set to "rigid", "static" or "dynamic" and its
    fan flows and seal lengths designed for the same targets (DESIGNS) above that water: how to compare
    water models at the same calm gaps, pressures and flows (the shipped seal lengths are designed above the
    dynamic water's steady cushion wave; with rigid water they would put the bag in the water). The rigid
    and static variants have no hull-cushion coupling (cushion.hull_coupling, docs/design.md 3.2.3: the
    water under the cushion is then the incident wave's, or its quasi-static depression, alone). A
    RuntimeError if the design does not converge. Checked by tests/test_vessels_design.py."""
    from jaxses.vessel_io import read_vessel_dict, vessel_from_dict

    d = read_vessel_dict(name)
    if d["cushion"].get("free_surface") == free_surface:
        return load_vessel(name)       # the shipped file is its own design (tests/test_vessels_design.py)
    d["cushion"]["free_surface"] = free_surface
    d["cushion"].pop("hull_coupling", None)
    vessel = vessel_from_dict(d, where=f"{name} ({free_surface} water)")
    start = DESIGNS[name].get("start" if free_surface == "dynamic" else "start_rigid", {})
    values, eq = design(name, vessel=vessel, start=start)
    if not bool(eq.converged):
        raise RuntimeError(f"the design of {name} with {free_surface} water did not converge")
    return set_parameters(vessel, values)


def write(name, values):
    path = HERE / f"{name.lower()}.toml"
    text = path.read_text()
    section = None
    out = []
    for line in text.splitlines():
        m = re.match(r"^\[(\w+)\]", line)
        if m:
            section = m.group(1)
        k = re.match(r"^(\w+) = \{ value = ([^,]+),", line)
        if k and f"{section}.{k.group(1)}" in values:
            v = values[f"{section}.{k.group(1)}"]
            line = line.replace(f"value = {k.group(2)},", f"value = {v:.10g},", 1)
        out.append(line)
    path.write_text("\n".join(out) + "\n")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="write the chosen values into the TOML files")
    ap.add_argument("vessels", nargs="*", default=list(DESIGNS))
    args = ap.parse_args(argv)
    for name in args.vessels:
        values, eq = design(name)
        print(f"{name}:")
        for k, v in values.items():
            print(f"  {k} = {v:.10g}")
        print(f"  -> p_c = {float(eq.p_c):.6g} Pa, p_s = {float(eq.p_s):.6g} Pa, sinkage {float(eq.heave):.4g} m, "
              f"trim {float(eq.pitch):.4g} rad, gaps bow/stern {float(eq.gap_bow):.4g}/{float(eq.gap_stern):.4g} m, "
              f"lift/weight {float(eq.lift_to_weight):.4f}, converged {bool(eq.converged)}")
        if args.write:
            if not (bool(eq.converged) and all(map(math.isfinite, values.values()))):
                print(f"  not written: the design of {name} did not converge")
                return 1
            write(name, values)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
