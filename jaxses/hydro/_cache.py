"""Hull coefficients of a mesh file, computed once and cached next to it (docs/design.md 3.5.1).

`cached_solve` reads a hull mesh file (`read_hull`), and returns its `solve` Dataset from a
netCDF cache file beside the mesh, named ``<mesh stem>.hydro-<key>.nc``, where the key is a
SHA-256 hash of the solver-ready panels and of every setting (frequencies, speed, depth,
rho, g, the free-surface grid and solve keywords, the cache format); any change of mesh or
settings gives a new key, hence a fresh solve. Where the mesh's folder cannot be written the
file goes to the user cache (`user_cache_dir`/hydro). A vessel file naming a hull mesh
(`jaxses.vessel_io`) and `jaxses hydro FILE --cache` use it.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os

import numpy as np

from .._files import user_cache_dir  # the one user cache folder of jaxses

log = logging.getLogger("jaxses.hydro")

CACHE_FORMAT = 2          # bump when the Dataset written by solve changes meaning


def coefficients_key(vertices, settings: dict) -> str:
    """Hex SHA-256 of the panels (float64 bytes, C order) and of ``settings`` (JSON, sorted
    keys; non-finite floats as strings), with `CACHE_FORMAT`. Checked by
    tests/test_hydro_cache.py."""
    h = hashlib.sha256()
    h.update(f"jaxses-hydro-cache-{CACHE_FORMAT}".encode())
    h.update(np.ascontiguousarray(np.asarray(vertices, dtype=np.float64)).tobytes())

    def plain(x):
        if isinstance(x, np.ndarray):
            x = x.tolist()
        if isinstance(x, (list, tuple)):
            return [plain(y) for y in x]
        if isinstance(x, (np.floating, np.integer)):
            x = x.item()
        if isinstance(x, float) and not math.isfinite(x):
            return repr(x)
        return x

    h.update(json.dumps({k: plain(v) for k, v in settings.items()}, sort_keys=True).encode())
    return h.hexdigest()


def cache_path(mesh_path: str, key: str) -> str:
    """The cache file beside the mesh: <dir>/<stem>.hydro-<first 16 hex digits of key>.nc
    (tests/test_hydro_cache.py)."""
    d, base = os.path.split(os.path.abspath(mesh_path))
    stem = os.path.splitext(base)[0]
    return os.path.join(d, f"{stem}.hydro-{key[:16]}.nc")


def cache_paths(mesh_path: str, key: str) -> tuple[str, str]:
    """Where the coefficients of ``mesh_path`` under ``key`` are looked for, in order: beside the
    mesh (`cache_path`), then `user_cache_dir`/hydro/ under the same name
    (tests/test_vessel_mesh.py::test_read_only_mesh_folder_uses_the_user_cache)."""
    beside = cache_path(mesh_path, key)
    return beside, str(user_cache_dir() / "hydro" / os.path.basename(beside))


def _solve_per_frequency(mesh, om, speed, depth, rho, g, grid, solve_kw):
    """`solve` one frequency at a time, each on `free_surface_grid(mesh, omega, speed=speed, **grid)`
    (the forward-speed grid is sized per frequency), concatenated along omega."""
    import xarray as xr

    from ._freesurface import free_surface_grid
    from ._solve import solve

    parts, n_fs = [], []
    for j, w in enumerate(om):
        fs = free_surface_grid(mesh, w, speed=speed, depth=depth, g=g, **grid)
        log.info(f"hull coefficients: omega = {w:.4g} rad/s ({j + 1} of {len(om)}), {int(mesh.n_panels)} hull"
                 f" and {int(fs.n_panels)} free-surface panels")
        parts.append(solve(mesh, [w], speed=speed, depth=depth, rho=rho, g=g, free_surface=fs, **solve_kw))
        n_fs.append(int(fs.n_panels))
    drop = [n for n in ("cushion_force", "cushion_elevation", "cushion_volume", "cushion_volume_diffraction")
            if n in parts[0]]
    ds = xr.concat([p.drop_vars(drop) for p in parts], dim="omega")
    ds.attrs.update(parts[0].attrs)
    ds.attrs["free_surface_panels"] = np.asarray(n_fs, np.int64)
    return ds


def cached_solve(mesh_path: str, omega, *, speed: float = 0.0, depth: float = math.inf, half=None,
                 demihull_y=None, rho: float = 1025.0, g: float = 9.81, grid: dict | None = None,
                 **solve_kw):
    """`solve` of the hull in ``mesh_path`` at ``omega`` [rad/s], ``speed`` [m/s], ``depth``
    [m] (``half``, ``demihull_y``: `read_hull`; other keywords to `solve`, JSON-serialisable
    values), read from a cache file (`cache_paths`: beside the mesh, else the user cache) when
    one exists with the same key, else computed and written (atomically, `save`) beside the mesh,
    or in the user cache where the mesh's folder is not writable; the attribute ``cache_key``
    holds the key. ``grid``: None solves all frequencies at once on `solve`'s own grids; a dict
    of `free_surface_grid` keywords solves one frequency at a time on
    free_surface_grid(mesh, omega, speed=speed, **grid) (the forward-speed sizing), without the
    cushion-pressure variables. Returns (Dataset, path, hit). Tested in tests/test_hydro_cache.py
    (second call read back, a changed setting solved anew) and tests/test_vessel_mesh.py.
    """
    from ._io import load, save
    from ._meshfile import read_hull
    from ._solve import solve

    mesh = read_hull(mesh_path, half=half, demihull_y=demihull_y)
    om = [float(w) for w in np.atleast_1d(np.asarray(omega, dtype=float))]
    settings = dict(omega=om, speed=float(speed), depth=float(depth), rho=float(rho), g=float(g), **solve_kw)
    if grid is not None:
        settings["grid"] = dict(grid)
    key = coefficients_key(np.asarray(mesh.vertices), settings)
    paths = cache_paths(mesh_path, key)
    for path in paths:
        if os.path.exists(path):
            ds = load(path)
            if ds.attrs.get("cache_key") == key:
                return ds, path, True
    log.info(f"hull coefficients of {os.path.basename(mesh_path)} not cached yet: solving {len(om)} frequencies")
    if grid is None:
        ds = solve(mesh, om, speed=speed, depth=depth, rho=rho, g=g, **solve_kw)
    else:
        ds = _solve_per_frequency(mesh, om, speed, depth, rho, g, grid, solve_kw)
    ds.attrs["cache_key"] = key
    ds.attrs["mesh_file"] = os.path.basename(mesh_path)
    ds.attrs["panel_count"] = int(mesh.n_panels)
    beside = paths[0]
    path = beside if os.access(os.path.dirname(beside), os.W_OK) else paths[1]
    try:
        save(ds, path)
    except OSError:
        if path == paths[1]:
            raise
        path = paths[1]
        save(ds, path)
    return ds, path, False
