"""The README picture: linear RAOs with rigid against dynamic water under the cushion (docs/design.md 3.2.1),
HYDROSES free at 45 kn and DUTSES captive at 3.72 m/s, from `jaxses.linear_raos` on the shipped vessel files
with `cushion.free_surface` switched; prints the values at three frequencies per vessel. Each variant has its
seals designed (jaxses.vessels.design) for the same calm gaps above its own water: the shipped lengths are
designed above the steady cushion wave of the dynamic water, on which the seals ride, and with rigid water
the same lengths would put the bag deep in the water. HYDROSES has a third curve: the shipped vessel (dynamic
water and the hull-cushion coupling, docs/design.md 3.2.3) beside the same vessel without the coupling (the
open-water patch alone; the same equilibrium); the ratios printed are to the rigid variant.

    python docs/figures/make_linear_raos_rigid_vs_dynamic.py docs/figures/linear_raos_rigid_vs_dynamic.png

(about 12-16 minutes on two shared cores, mostly compilation: 714 s and 943 s for the four vessels and the two
designs, the second run beside another job; 11 minutes with the fifth, HYDROSES without its coupling, beside
another job).
"""
import dataclasses
import sys
import time

import jax
import numpy as np

jax.config.update("jax_enable_x64", True)
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from jaxses.sweep import linear_raos
from jaxses.vessels.design import designed_variant

OPEN = "dynamic, no hull coupling"
cases = {"HYDROSES": ("free", [0.34, 0.61, 0.94], np.linspace(0.2, 1.4, 25), ["heave_rao", "pitch_rao", "cushion_pressure_rao"]),
         "DUTSES": ("captive", [2.5, 4.0, 6.0], np.linspace(2.0, 7.0, 26), ["heave_force_rao", "pitch_moment_rao", "cushion_pressure_rao"])}
fig, axes = plt.subplots(2, 3, figsize=(12, 6.5), constrained_layout=True)
for row, (name, (exp, om3, band, qs)) in enumerate(cases.items()):
    out = {}
    om = np.unique(np.concatenate([om3, band]))
    for fs in ("rigid", "dynamic"):
        t0 = time.perf_counter()
        v = designed_variant(name, fs)   # the seals designed for the same calm gaps above this water
        assert v.experiment == exp
        out[fs] = linear_raos(v, om)
        print(name, fs, f"{time.perf_counter() - t0:.0f} s", flush=True)
        if v.cushion.hull_coupling is not None:
            t0 = time.perf_counter()
            plain = dataclasses.replace(v, cushion=dataclasses.replace(v.cushion, hull_coupling=None))
            out[OPEN] = linear_raos(plain, om)
            print(name, OPEN, f"{time.perf_counter() - t0:.0f} s", flush=True)
    labels = {"rigid": "rigid water", OPEN: "dynamic water, open-water patch",
              "dynamic": "dynamic water" + (" + hull coupling" if OPEN in out else "")}
    for j, q in enumerate(qs):
        r = out["rigid"][q].sel(omega=om3).values
        for fs in [k for k in (OPEN, "dynamic") if k in out]:
            dd = out[fs][q].sel(omega=om3).values
            print(name, exp, q, fs, " ".join(f"w={w}: {a:.4g} -> {b:.4g} (x{b/a:.3f})" for w, a, b in zip(om3, r, dd)),
                  flush=True)
        ax = axes[row, j]
        for fs, style in (("rigid", "--"), (OPEN, ":"), ("dynamic", "-")):
            if fs in out:
                ax.plot(out[fs].omega, out[fs][q], style, label=labels[fs])
        ax.set_xlabel("wave frequency omega [rad/s]")
        ax.set_ylabel(f"{out['rigid'][q].attrs['long_name']} [{out['rigid'][q].attrs['units']}]")
        ax.set_title(f"{name} {exp}")
        ax.legend()
fig.suptitle("Linear model: rigid water vs the dynamic water under the cushion (docs/design.md 3.2.1, 3.2.3)")
fig.savefig(sys.argv[1], dpi=90)
