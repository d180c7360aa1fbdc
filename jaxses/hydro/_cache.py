"""Hull coefficients of a mesh file, computed once and cached next to it (docs/design.md 3.5.1).

`cached_solve` reads a hull mesh file (`read_hull`), and returns its `solve` Dataset from a
netCDF cache file beside the mesh, named ``<mesh stem>.hydro-<key>.nc``, where the key is a
SHA-256 hash of the solver-ready panels and of every setting (frequencies, speed, depth,
rho, g, the solve keywords, the cache format); any change of mesh or settings gives a new
key, hence a fresh solve. `jaxses hydro FILE --cache` uses it (precomputing the table).
"""

from __future__ import annotations

import hashlib
import json
import math
import os

import numpy as np

CACHE_FORMAT = 1          # bump when the Dataset written by solve changes meaning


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


def cached_solve(mesh_path: str, omega, *, speed: float = 0.0, depth: float = math.inf, half=None,
                 rho: float = 1025.0, g: float = 9.81, **solve_kw):
    """`solve` of the hull in ``mesh_path`` at ``omega`` [rad/s], ``speed`` [m/s], ``depth``
    [m] (``half``: `read_hull`; other keywords to `solve`, JSON-serialisable values), read
    from the cache file (`cache_path`) when it exists with the same key, else computed and
    written there (attribute ``cache_key`` holds the key). Returns (Dataset, path, hit).
    Tested in tests/test_hydro_cache.py (second call read back, a changed setting solved anew).
    """
    from ._io import load, save
    from ._meshfile import read_hull
    from ._solve import solve

    mesh = read_hull(mesh_path, half=half)
    om = [float(w) for w in np.atleast_1d(np.asarray(omega, dtype=float))]
    settings = dict(omega=om, speed=float(speed), depth=float(depth), rho=float(rho), g=float(g), **solve_kw)
    key = coefficients_key(np.asarray(mesh.vertices), settings)
    path = cache_path(mesh_path, key)
    if os.path.exists(path):
        ds = load(path)
        if ds.attrs.get("cache_key") == key:
            return ds, path, True
    ds = solve(mesh, om, speed=speed, depth=depth, rho=rho, g=g, **solve_kw)
    ds.attrs["cache_key"] = key
    ds.attrs["mesh_file"] = os.path.basename(mesh_path)
    save(ds, path)
    return ds, path, False
