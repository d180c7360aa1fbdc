"""`jaxses hydro` command: coefficients of a hull over a frequency range (docs/design.md 3.5, 3.5.1).

    jaxses hydro MESH_OR_SHAPE [--shape hemisphere|barge|catamaran|wigley] --speed U --depth H
                 --omega-min W0 --omega-max W1 --n-omega N [--half] [--cushion X0,X1,Y|between]
                 [--desingularise ALPHA] [--cache] --out DIR
    jaxses hydro VESSEL.toml [--out DIR]

VESSEL.toml: a vessel file whose hulls are a mesh ([hulls] mesh = "file"): its hull coefficients are
computed with the vessel's own settings (speed, depth, frequencies, grid) and cached beside the mesh,
exactly as loading the vessel does on first use (jaxses.vessel_io.vessel_hull_coefficients), so that
later loads only read them; the other options do not apply.

MESH: any file meshio reads (STL, OBJ, VTK, PLY, Gmsh, ...) or a WAMIT/Nemoh .gdf, read by
jaxses.hydro.read_hull (cut at z = 0, a half hull mirrored, inward normals flipped with a
note, checked); --cache keeps the coefficients beside the mesh file, keyed by a hash of the
mesh and the settings (jaxses.hydro.cached_solve), and reuses them. Writes DIR/hydro.nc (complex split into real/imag, read back with jaxses.hydro.load) and
DIR/added_mass.png, DIR/damping.png, DIR/excitation.png. Units: SI (rad/s, m/s, m).
"""

from __future__ import annotations

import argparse
import logging
import math
import os
import sys

import numpy as np

from ._io import save

_SHAPES = ("hemisphere", "barge", "catamaran", "wigley")


def _build_mesh(args):
    from . import _mesh as M

    name = args.shape or args.vessel
    if name in _SHAPES:
        if name == "hemisphere":
            return M.hemisphere(1.0, 8, 24)
        if name == "barge":
            return M.barge(2.0, 1.0, 0.5, nx=8, ny=4, nz=3)
        if name == "catamaran":
            return M.catamaran(1.2, "barge", length=2.0, beam=0.3, draft=0.25, nx=8, ny=2, nz=3)
        return M.wigley(2.0, 0.2, 0.125, nx=16, nz=4)
    if name is None:
        raise ValueError("give a mesh file or --shape")
    if not os.path.exists(name):
        raise ValueError(f"{name!r} is neither a mesh file nor one of the shapes {_SHAPES}")
    from ._meshfile import read_hull

    return read_hull(name, half=True if args.half else None)


def _cushion(text):
    """--cushion: None, 'between' or (x_stern, x_bow, y_half) [m] from 'X0,X1,Y'
    (tests/test_hydro_meshfile.py::test_cli_reads_mesh_file)."""
    if text is None or text == "between":
        return text
    try:
        c = tuple(float(t) for t in text.split(","))
    except ValueError:
        c = ()
    if len(c) != 3 or not c[0] < c[1] or not c[2] > 0:
        raise ValueError(f"--cushion must be 'between' or X_STERN,X_BOW,Y_HALF in m with X_STERN < X_BOW and"
                         f" Y_HALF > 0; got {text!r}")
    return c


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status (0 on success, 2 on bad input)."""
    p = argparse.ArgumentParser(prog="jaxses hydro", description=__doc__.splitlines()[0])
    p.add_argument("vessel", nargs="?", help="mesh file (meshio), a shape name, or a vessel file (.toml) naming"
                                             " a hull mesh")
    p.add_argument("--shape", choices=_SHAPES)
    p.add_argument("--speed", type=float, default=0.0, help="forward speed U [m/s]")
    p.add_argument("--depth", type=float, default=math.inf, help="water depth [m] (inf: deep)")
    p.add_argument("--omega-min", type=float, default=1.0, help="[rad/s]")
    p.add_argument("--omega-max", type=float, default=6.0, help="[rad/s]")
    p.add_argument("--n-omega", type=int, default=6)
    p.add_argument("--panels-per-wavelength", type=float, default=8.0)
    p.add_argument("--half", action="store_true",
                   help="the mesh is the y >= 0 half of a symmetric hull: mirror it (found by itself when the"
                        " mesh is open along y = 0)")
    p.add_argument("--cushion", default=None,
                   help="cushion patch: 'between' (the strip between the hulls) or X_STERN,X_BOW,Y_HALF [m]")
    p.add_argument("--desingularise", type=float, default=0.0,
                   help="free-surface sources raised ALPHA sqrt(panel area) (speed 0 only; 0: on the surface)")
    p.add_argument("--cache", action="store_true",
                   help="mesh files: reuse / write the coefficients beside the file (<stem>.hydro-<hash>.nc)")
    p.add_argument("--out", default="hydro_out")
    args = p.parse_args(argv)

    # the library's notes (logger jaxses.hydro, e.g. a half mesh mirrored) go to this call's standard output,
    # through a handler that lives for this call only (a handler kept from an earlier call would write to the
    # stdout of that call, e.g. another test's captured stream)
    log = logging.getLogger("jaxses.hydro")
    handler = logging.StreamHandler(sys.stdout)
    handler.setFormatter(logging.Formatter("jaxses hydro: note: %(message)s"))
    level = log.level
    log.addHandler(handler)
    log.setLevel(logging.INFO)
    try:
        return _run(args)
    finally:
        log.removeHandler(handler)
        log.setLevel(level)


def _run(args) -> int:
    if args.vessel is not None and args.vessel.lower().endswith(".toml") and args.shape is None:
        return _vessel_table(args)
    try:
        mesh = _build_mesh(args)
        om = np.linspace(args.omega_min, args.omega_max, args.n_omega)
        kw = dict(panels_per_wavelength=args.panels_per_wavelength, n_wavelengths=2.0, beach_wavelengths=1.0,
                  cushion=_cushion(args.cushion), desingularise=args.desingularise)
        if args.cache and (args.shape or args.vessel) not in _SHAPES:
            from ._cache import cached_solve

            ds, where, hit = cached_solve(args.vessel, om, speed=args.speed, depth=args.depth,
                                          half=True if args.half else None, **kw)
            print(f"{'read the cached coefficients' if hit else 'cached the coefficients in'} {where}")
        else:
            from ._solve import solve

            ds = solve(mesh, om, speed=args.speed, depth=args.depth, **kw)
    except ValueError as e:
        print(f"jaxses hydro: error: {e}")
        return 2
    os.makedirs(args.out, exist_ok=True)
    save(ds, os.path.join(args.out, "hydro.nc"))
    _plots(ds, args.out)
    print(f"wrote {args.out}/hydro.nc and plots ({len(om)} frequencies)")
    return 0


def _vessel_table(args) -> int:
    """`jaxses hydro VESSEL.toml`: the vessel's hull coefficients computed (or read) and cached, then
    written to DIR/hydro.nc with the plots (tests/test_vessel_mesh.py::test_cli_precomputes_a_vessel_table)."""
    from .. import vessel_io

    try:
        ds, where, hit = vessel_io.vessel_hull_coefficients(args.vessel)
    except (ValueError, FileNotFoundError) as e:
        print(f"jaxses hydro: error: {e}")
        return 2
    print(f"{'read the cached coefficients' if hit else 'cached the coefficients in'} {where}")
    os.makedirs(args.out, exist_ok=True)
    save(ds, os.path.join(args.out, "hydro.nc"))
    _plots(ds, args.out)
    print(f"wrote {args.out}/hydro.nc and plots ({ds.sizes['omega']} frequencies)")
    return 0


def _plots(ds, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    w = ds.omega.values
    for var, fname, ylab in [("added_mass", "added_mass.png", "A"),
                             ("radiation_damping", "damping.png", "B")]:
        fig, ax = plt.subplots()
        for r in ds.radiating_dof.values:
            for i in ds.influenced_dof.values:
                ax.plot(w, ds[var].sel(radiating_dof=r, influenced_dof=i), "o-", label=f"{r}-{i}")
        ax.set_xlabel("omega [rad/s]"); ax.set_ylabel(f"{ylab} [{ds[var].attrs['units']}]")
        ax.legend(); fig.savefig(os.path.join(out, fname), dpi=100); plt.close(fig)
    fig, ax = plt.subplots()
    for d in ds.wave_direction.values:
        for i in ds.influenced_dof.values:
            ax.plot(w, np.abs(ds.excitation_force.sel(wave_direction=d, influenced_dof=i)), "o-",
                    label=f"{i}, beta={d:.2f}")
    ax.set_xlabel("omega [rad/s]"); ax.set_ylabel("|X| [N/m, N m/m]")
    ax.legend(); fig.savefig(os.path.join(out, "excitation.png"), dpi=100); plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
