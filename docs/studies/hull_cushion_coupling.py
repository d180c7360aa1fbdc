"""Study: how much the hull-cushion coupling of the panel method changes the HYDROSES linear RAOs.

The simulator's water under the cushion is a pressure patch on open water (docs/design.md 3.2.1). The
panel method with the hulls and the cushion patch together gives what that patch leaves out (the shipped
table jaxses/vessels/hydroses_cushion_rankine.nc, `python -m jaxses.vessels.generate_hydroses_cushion`):
the cushion's compliance with the hulls present C_h, the water volumes the hulls' heave and pitch raise in
the cushion V_3, V_5, the hull force and moment per unit cushion pressure F_3c, F_5c and the volume of the
wave the hulls scatter into the cushion V_D (jaxses.hull_cushion). This script runs the exact linear model
(`jaxses.linear.linear_diagnostics(..., radiation="exact", hull_cushion=...)`) at the wave frequencies
0.34, 0.61 and 0.94 rad/s (head seas, 45 kn) with the terms added one group at a time:

1. the open-water patch alone (the shipped model);
2. + the hulls' compliance C_h in place of the patch's;
3. + the motions' volumes V_3, V_5 and the hull forces F_c;
4. + the scattered wave V_D (the whole coupling of the table's volumes and forces),
5. the shipped vessel's own coupling states (cushion.hull_coupling, docs/design.md 3.2.3: the same terms
   fitted, plus the seal-line elevations of the hulls' waves, on which the seals ride),

and prints heave |eta_3|/A, pitch |eta_5|/(kA), |p_c|/(rho g A) and their ratios to 1, with the table's
coefficients there and its grid check. Steps 1-4 use the vessel without its coupling states.

Run:  python docs/studies/hull_cushion_coupling.py   (a few minutes on two cores: three linear-model compiles)
The figures it printed are in docs/design.md 6; tests/test_hull_cushion.py checks that step 5 without the
seal-line elevations equals step 4 (the states against the table's exact terms).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

import jaxses.hydro as H  # noqa: E402
from jaxses import load_vessel  # noqa: E402
from jaxses.cushion_water import water_compliance  # noqa: E402
from jaxses.equilibrium import equilibrium  # noqa: E402
from jaxses.hull_cushion import coupling_at, hull_cushion_coupling  # noqa: E402
from jaxses.linear import equilibrium_forcing, linear_diagnostics, linearised_layout  # noqa: E402
from jaxses.simulate import state_scale  # noqa: E402

WAVES = (0.34, 0.61, 0.94)          # wave frequencies [rad/s]
TABLE = Path(__file__).resolve().parents[2] / "jaxses" / "vessels" / "hydroses_cushion_rankine.nc"


def main():
    vessel = load_vessel("HYDROSES")
    plain = dataclasses.replace(vessel, cushion=dataclasses.replace(vessel.cushion, hull_coupling=None))
    eq = jax.jit(equilibrium)(plain)
    rho_g = float(vessel.environment.rho_water * vessel.environment.g)
    table = H.load(str(TABLE))
    full = hull_cushion_coupling(table)
    none2, none = jnp.zeros_like(full.motion_volume), jnp.zeros_like(full.scattered_volume)
    steps = {
        "open-water patch": None,
        "+ hull compliance": dataclasses.replace(full, motion_volume=none2, scattered_volume=none, force=none2),
        "+ motions and hull forces": dataclasses.replace(full, scattered_volume=none),
        "+ scattered wave": full,
    }

    @jax.jit
    def raos(v, w, coupling):
        fo = equilibrium_forcing(v, eq, w, 1.0)
        scale = state_scale(*linearised_layout(v, fo, eq, radiation="exact"))
        _, d = linear_diagnostics(v, fo, eq, radiation="exact", difference_scale=scale, hull_cushion=coupling)
        return jnp.stack([jnp.abs(d.eta[0]), jnp.abs(d.eta[1]) / fo.wave.k, jnp.abs(d.p[0]) / rho_g]), fo.omega_e

    print("grid check of the table:", json.dumps(json.loads(table.attrs["grid_check"])))
    for w in WAVES:
        base, we = raos(plain, w, None)
        we = float(we)
        C, V, VD, F = (np.asarray(x) for x in coupling_at(full, we))
        print(f"omega = {w} rad/s (omega_e = {we:.3f}): C_open = {complex(water_compliance(vessel.cushion.water, we)):.4f}, "
              f"C_h = {complex(C):.4f} m^3/Pa; V_3 = {complex(V[0]):.1f} m^3/m, F_3c = {complex(F[0]):.1f} N/Pa; "
              f"V_5 = {complex(V[1]):.0f} m^3/rad, F_5c = {complex(F[1]):.0f} N m/Pa; V_D = {complex(VD):.1f} m^3/m")
        base = np.asarray(base)
        for name, (v, c) in [*((n, (plain, c)) for n, c in steps.items()),
                             ("the vessel's states", (vessel, None))]:
            r = np.asarray(raos(v, w, c)[0])
            print(f"    {name:28s} heave {r[0]:.4f}  pitch {r[1]:.4f}  p_c {r[2]:.4f}   / open: "
                  f"{r[0] / base[0]:.3f} {r[1] / base[1]:.3f} {r[2] / base[2]:.3f}")


if __name__ == "__main__":
    main()
