"""Study: how much the hull-cushion coupling of the panel method changes the HYDROSES linear RAOs.

The simulator's water under the cushion is a pressure patch on open water (docs/design.md 3.2.1). The
panel method (`jaxses.hydro.solve` with the hulls and a cushion patch between them) also gives what that
patch leaves out: the cushion's compliance with the hulls present, the water volume the hulls' heave and
pitch raise inside the cushion (V_3 [m^3/m], V_5 [m^3/rad], cushion_volume), the hull force and moment per
unit cushion pressure (F_3c [N/Pa], F_5c [N m/Pa], cushion_force) and the wave the hulls scatter into the
cushion (V_D [m^3/m], cushion_volume_diffraction). This script

1. solves the HYDROSES side hulls (the shipped table's grid, `generate_hydroses_rankine`) with the cushion
   box x = -70..74 m, |y| < 13 m at 45 kn, at omega_e = 0.613, 1.488, 3.025 rad/s (waves of 0.34, 0.61,
   0.94 rad/s in head seas), and again with 60 instead of 40 hull stations (a grid check);
2. adds these terms, exactly in the frequency domain, to the linear model with the exact radiation
   (`jaxses.linear.linear_system`, K y_hat = F_hat):
   * compliance: the plenum rows gain M^-1 e_c i omega_e (C_hull - C_open) in the p_c column, C = -V_c the
     air-volume change per unit p_c (C_open the open-water patch the vessel holds);
   * motions: the air volume changes by -(V_3 eta_3 + V_5 eta_5): the plenum rows gain -M^-1 e_c i omega_e V_j
     in the eta_j columns;
   * hull forces: the velocity rows gain -M_b^-1 (F_3c, F_5c) in the p_c column (M_b = mass_matrix);
   * scattered wave: F_hat gains M^-1 e_c i omega_e V_D per unit wave amplitude;
3. prints heave |eta_3|/A, pitch |eta_5|/(kA) and |p_c|/(rho g A) at each step, and the ratio to the
   open-water model.

Run:  python docs/studies/hull_cushion_coupling.py   (about 3 minutes on two cores)
The figures it printed are in the issue's closing note; they are not checked by a test: the coupling is
not part of the model yet (docs/design.md 6).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

import jaxses.hydro as H  # noqa: E402
from jaxses import load_vessel  # noqa: E402
from jaxses.cushion_water import water_compliance  # noqa: E402
from jaxses.dynamics import I_ETA3, I_ETA5, I_PC, I_PS, I_V3, I_V5, mass_matrix, plenum_compliance  # noqa: E402
from jaxses.equilibrium import equilibrium  # noqa: E402
from jaxses.linear import calm_forcing, equilibrium_forcing, linear_system, linearised_layout  # noqa: E402
from jaxses.simulate import state_scale  # noqa: E402
from jaxses.vessels.generate_hydroses_rankine import GRID, SPEED, hydroses_hulls  # noqa: E402

WAVES = (0.34, 0.61, 0.94)          # wave frequencies [rad/s]
BOX = (-70.0, 74.0, 13.0)           # the cushion: stern seal x_front, bow seal x_attach, B_c / 2 [m]


def panel_terms(omega_e, nx):
    mesh = hydroses_hulls(nx, 3)
    fs = H.free_surface_grid(mesh, omega_e, speed=SPEED, cushion=BOX, **GRID)
    ds = H.solve(mesh, [omega_e], speed=SPEED, free_surface=fs, wave_directions=("head",))
    v = ds.cushion_volume.values[0]
    return dict(C=-complex(v[2]), V=np.asarray(v[:2]), F=np.asarray(ds.cushion_force.values[0]),
                VD=complex(ds.cushion_volume_diffraction.values[0, 0]))


def main():
    vessel = load_vessel("HYDROSES")
    eq = jax.jit(equilibrium)(vessel)
    rho_g = float(vessel.environment.rho_water * vessel.environment.g)

    @jax.jit
    def system(w):
        fo = equilibrium_forcing(vessel, eq, w, 1.0)
        scale = state_scale(*linearised_layout(vessel, fo, eq, radiation="exact"))
        K, F, y0, (v, layout, fl) = linear_system(vessel, fo, eq, radiation="exact", difference_scale=scale)
        M = plenum_compliance(0.0, y0, (v, layout, calm_forcing(fl)))
        return K, F, jnp.linalg.solve(M, jnp.array([1.0, 0.0])), jnp.linalg.inv(mass_matrix(v)), fl.omega_e, fo.wave.k

    pp, vv = jnp.array([I_PC, I_PS]), jnp.array([I_V3, I_V5])
    for w in WAVES:
        K, F, m_c, Mb_inv, we, k = system(w)
        we = float(we)
        terms = panel_terms(we, 40)
        fine = panel_terms(we, 60)
        c_open = complex(water_compliance(vessel.cushion.water, we))

        def raos(K, F):
            y = np.asarray(jnp.linalg.solve(K, F))
            return np.array([abs(y[I_ETA3]), abs(y[I_ETA5]) / float(k), abs(y[I_PC]) / rho_g])

        base = raos(K, F)
        K1 = K.at[pp, I_PC].add(m_c * 1j * we * (terms["C"] - c_open))
        K2 = (K1.at[pp, I_ETA3].add(-m_c * 1j * we * terms["V"][0]).at[pp, I_ETA5].add(-m_c * 1j * we * terms["V"][1])
              .at[vv, I_PC].add(-Mb_inv @ jnp.asarray(terms["F"])))
        F3 = F.at[pp].add(m_c * 1j * we * terms["VD"])
        print(f"omega = {w} rad/s (omega_e = {we:.3f}): C_open = {c_open:.4f}, C_hull = {terms['C']:.4f} m^3/Pa"
              f" (60 stations {fine['C']:.4f}); V_3 = {terms['V'][0]:.1f} m^3/m, F_3c = {terms['F'][0]:.1f} N/Pa;"
              f" V_5 = {terms['V'][1]:.0f} m^3/rad, F_5c = {terms['F'][1]:.0f} N m/Pa; V_D = {terms['VD']:.1f} m^3/m")
        for name, r in (("open-water patch", base), ("+ hull compliance", raos(K1, F)),
                        ("+ motions and hull forces", raos(K2, F)), ("+ scattered wave", raos(K2, F3))):
            print(f"    {name:26s} heave {r[0]:.4f}  pitch {r[1]:.4f}  p_c {r[2]:.4f}   / open: "
                  f"{r[0] / base[0]:.3f} {r[1] / base[1]:.3f} {r[2] / base[2]:.3f}")


if __name__ == "__main__":
    main()
