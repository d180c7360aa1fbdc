"""Generate jaxses/vessels/hydroses_hulls.nc: zero-speed hull coefficients of the HYDROSES side hulls.

A documented STAND-IN: the forward-speed 3-D Rankine panel method (docs/design.md 3.5, jaxses.hydro)
is not ready, so the two side hulls are solved with Capytaine 3 at U = 0 in deep water (heave and pitch
radiation about the origin, diffraction in head and following seas). To be replaced by jaxses.hydro.

Geometry (docs/design.md 2 axes, origin on calm water above the CG): two Wigley side hulls, each of
length L = 153 m centred on x = 0, waterline beam b = 4.5 m, draft T = 1.2 m,

    y - y_c = +-(b/2) (1 - (2x/L)^2) (1 - (z/T)^2),   -L/2 <= x <= L/2,  -T <= z <= 0,

with centre planes y_c = +-15.25 m. The mesh is a quarter (x >= 0, y >= 0 hull, both sides) with the two
reflection symmetries (xOz and yOz) declared to Capytaine; panels are uniform in x and z.

Run:  python -m jaxses.vessels.generate_hydroses_hydro  [--nx 90 --nz 4 --dw 0.05 --levels 4 --out PATH]
"""

from __future__ import annotations

import argparse
import datetime
import math
import time
from pathlib import Path

import numpy as np

LENGTH = 153.0  # [m]
BEAM = 4.5  # waterline beam of one hull [m]
DRAFT = 1.2  # [m]
HULL_Y = 15.25  # centre-plane offset of each hull [m]
OUT = Path(__file__).with_name("hydroses_hulls.nc")
GEOMETRY = (f"two Wigley hulls y - yc = +-(b/2)(1-(2x/L)^2)(1-(z/T)^2), L = {LENGTH} m, b = {BEAM} m, "
            f"T = {DRAFT} m, yc = +-{HULL_Y} m")


def wigley_quarter_mesh(nx: int, nz: int, length=LENGTH, beam=BEAM, draft=DRAFT, hull_y=HULL_Y):
    """Vertices (n, 3) [m] and quad faces (m, 4) of the x >= 0 half of the y > 0 hull (both sides).

    Faces are ordered so that Capytaine's normals point out of the hull, into the water.
    """
    xs = np.linspace(0.0, length / 2, nx + 1)
    zs = np.linspace(-draft, 0.0, nz + 1)
    X, Z = np.meshgrid(xs, zs, indexing="ij")
    H = 0.5 * beam * (1 - (2 * X / length) ** 2) * (1 - (Z / draft) ** 2)
    verts, faces = [], []
    base = 0
    for side in (+1, -1):
        V = np.stack([X, hull_y + side * H, Z], axis=-1).reshape(-1, 3)
        idx = np.arange((nx + 1) * (nz + 1)).reshape(nx + 1, nz + 1) + base
        f = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], axis=-1).reshape(-1, 4)
        if side > 0:
            f = f[:, ::-1]
        verts.append(V)
        faces.append(f)
        base += V.shape[0]
    return np.concatenate(verts), np.concatenate(faces)


def hydroses_body(nx: int = 90, nz: int = 4):
    """Capytaine FloatingBody of both hulls (symmetric mesh), dofs Heave and Pitch about (0, 0, 0)."""
    import capytaine as cpt

    v, f = wigley_quarter_mesh(nx, nz)
    quarter = cpt.Mesh(v, f, name="hydroses_quarter")
    normals = quarter.faces_normals
    centres = quarter.faces_centers
    if not np.all(np.sign(normals[:, 1]) == np.sign(centres[:, 1] - HULL_Y)):
        raise RuntimeError("mesh normals do not point into the water")
    mesh = cpt.ReflectionSymmetricMesh(cpt.ReflectionSymmetricMesh(quarter, plane="xOz"), plane="yOz")
    dofs = cpt.rigid_body_dofs(only=["Heave", "Pitch"], rotation_center=(0.0, 0.0, 0.0))
    return cpt.FloatingBody(mesh=mesh, dofs=dofs, name="hydroses_hulls")


def _solve_frequency(solver, body, w, rho, g):
    """Capytaine dataset for one frequency: heave/pitch radiation, head and following diffraction."""
    import capytaine as cpt

    from jaxses import hydro_data

    problems = [cpt.RadiationProblem(body=body, radiating_dof=d, omega=w, rho=rho, g=g) for d in ("Heave", "Pitch")]
    if np.isfinite(w):
        problems += [cpt.DiffractionProblem(body=body, wave_direction=b, omega=w, rho=rho, g=g)
                     for b in (hydro_data.HEAD, hydro_data.FOLLOWING)]
    results = solver.solve_all(problems, progress_bar=False)
    return cpt.assemble_dataset(results, hydrostatics=False, freq=False, period=False, wavelength=False,
                                wavenumber=False)


def _needs_refinement(ds, threshold):
    """Intervals (k, k+1) where a diagonal A or B changes by more than `threshold` x its max over omega."""
    flags = np.zeros(ds.sizes["omega"] - 1, bool)
    for var in ("added_mass", "radiation_damping"):
        for d in ("Heave", "Pitch"):
            v = ds[var].sel(influenced_dof=d, radiating_dof=d).values
            flags |= np.abs(np.diff(v)) > threshold * np.max(np.abs(v))
    return flags


def generate(nx: int = 90, nz: int = 4, omega=None, out: Path = OUT, rho: float = 1025.0, g: float = 9.81,
             refine_levels: int = 4, refine_threshold: float = 0.1, verbose: bool = True):
    """Solve with Capytaine, convert with jaxses.hydro_data.from_capytaine and save to `out`.

    The base grid `omega` (default 0.1:0.05:3.0 rad/s) is refined by bisection, `refine_levels` times,
    in the intervals where a diagonal A or B jumps by more than `refine_threshold` of its maximum: at
    zero speed the gap between the hulls has sharp resonances that a uniform grid does not resolve.
    Frequencies are solved one at a time (memory stays at one BEM matrix).
    """
    import capytaine as cpt
    import xarray as xr

    from jaxses import hydro_data

    if omega is None:
        omega = np.round(np.arange(0.1, 3.0 + 1e-9, 0.05), 6)
    omega = np.asarray(omega, float)
    body = hydroses_body(nx, nz)
    solver = cpt.BEMSolver()
    t0 = time.time()
    parts = {float(w): _solve_frequency(solver, body, w, rho, g) for w in omega}
    for level in range(refine_levels):
        cds = xr.concat([parts[w] for w in sorted(parts)], dim="omega")
        flags = _needs_refinement(cds, refine_threshold)
        ws = cds["omega"].values
        new = 0.5 * (ws[:-1] + ws[1:])[flags]
        if verbose:
            print(f"refinement level {level + 1}: {new.size} new frequencies")
        if new.size == 0:
            break
        for w in new:
            parts[float(w)] = _solve_frequency(solver, body, w, rho, g)
    cds = xr.concat([parts[w] for w in sorted(parts)], dim="omega")
    inf_ds = _solve_frequency(solver, body, np.inf, rho, g)
    elapsed = time.time() - t0
    ds = hydro_data.from_capytaine(cds)
    ainf = inf_ds["added_mass"].sel(influenced_dof=["Heave", "Pitch"], radiating_dof=["Heave", "Pitch"]).values
    ainf = np.asarray(ainf).reshape(2, 2)
    omega_max = float(ds["omega"].values[-1])
    lam_top = 2 * math.pi * g / omega_max**2
    dx = LENGTH / (2 * nx)
    ds.attrs.update(
        title="HYDROSES side hulls: zero-speed hull coefficients (stand-in for jaxses.hydro)",
        source=f"Capytaine {cpt.__version__} (BEM, Delhommeau Green function), forward_speed = 0, deep water",
        warning="zero-speed stand-in: forward-speed effects are NOT included; to be replaced by jaxses.hydro",
        geometry=GEOMETRY,
        mesh=(f"{body.mesh.nb_faces} quadrilateral panels ({nx} x {nz} per quarter side x 2 sides x 4 quarters), "
              f"dx = {dx:.3f} m (wavelength/8 at omega_max = {lam_top / 8:.3f} m), xOz and yOz symmetry, no lid"),
        panel_count=int(body.mesh.nb_faces),
        frequencies=(f"{omega.size} base frequencies {omega[0]}..{omega[-1]} rad/s, bisection-refined "
                     f"({refine_levels} levels, threshold {refine_threshold}) to {ds.sizes['omega']}"),
        rotation_center="(0, 0, 0): pitch about the origin on the calm water",
        added_mass_infinity_capytaine=ainf.reshape(-1).tolist(),
        added_mass_infinity_capytaine_note="Capytaine omega = inf, [[A33, A35], [A53, A55]] row-major [kg, kg m, kg m^2]",
        generated_by="python -m jaxses.vessels.generate_hydroses_hydro",
        date=datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        solve_time_s=round(elapsed, 1),
    )
    hydro_data.save_hydro_dataset(ds, out)
    return ds, elapsed


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--nx", type=int, default=90, help="panels along x per quarter (default 90: dx = 0.85 m)")
    p.add_argument("--nz", type=int, default=4, help="panels over the draft per side (default 4)")
    p.add_argument("--dw", type=float, default=0.05, help="base frequency step [rad/s] on [0.1, wmax]")
    p.add_argument("--levels", type=int, default=4, help="bisection refinement levels near resonances")
    p.add_argument("--wmax", type=float, default=3.0, help="highest frequency [rad/s]")
    p.add_argument("--out", type=Path, default=OUT)
    a = p.parse_args(argv)
    omega = np.round(np.arange(0.1, a.wmax + 1e-9, a.dw), 6)
    ds, elapsed = generate(a.nx, a.nz, omega, a.out, refine_levels=a.levels)
    print(f"wrote {a.out}: {ds.sizes['omega']} frequencies {omega[0]}..{omega[-1]} rad/s (refined), "
          f"{ds.attrs['panel_count']} panels, {elapsed:.0f} s")


if __name__ == "__main__":
    main()
