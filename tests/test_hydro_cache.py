"""A mesh file's hull coefficients cached beside it (jaxses.hydro._cache; docs/design.md 3.5.1)."""

import math

import numpy as np

import jaxses.hydro as H
from jaxses.hydro._cache import cache_path, coefficients_key
from jaxses.hydro.cli import main


def test_key_changes_with_mesh_and_settings():
    v = np.asarray(H.barge(2.0, 1.0, 0.5, nx=4, ny=2, nz=1).vertices)
    s = dict(omega=[3.0], speed=0.0, depth=math.inf, panels_per_wavelength=8.0, cushion=None)
    k = coefficients_key(v, s)
    assert k == coefficients_key(v.copy(), dict(s))
    assert k != coefficients_key(v, dict(s, speed=0.5))
    assert k != coefficients_key(v, dict(s, depth=10.0))
    w = v.copy()
    w[0, 0, 0] += 1e-9
    assert k != coefficients_key(w, s)
    assert cache_path("/a/b/hull.stl", k).endswith(f"/a/b/hull.hydro-{k[:16]}.nc")


def test_cli_cache_written_then_reused(tmp_path, capsys):
    """`jaxses hydro FILE --cache`: the first run solves and writes <stem>.hydro-<key>.nc beside
    the file, the second reads it back (the same numbers)."""
    p = tmp_path / "barge.vtk"
    H.barge(2.0, 1.0, 0.5, nx=4, ny=2, nz=1).write(str(p))
    argv = [str(p), "--cache", "--omega-min", "5", "--omega-max", "5", "--n-omega", "1",
            "--panels-per-wavelength", "3"]
    assert main(argv + ["--out", str(tmp_path / "o1")]) == 0
    assert "cached the coefficients in" in capsys.readouterr().out
    files = list(tmp_path.glob("barge.hydro-*.nc"))
    assert len(files) == 1
    assert main(argv + ["--out", str(tmp_path / "o2")]) == 0
    assert "read the cached coefficients" in capsys.readouterr().out
    a, b = H.load(str(tmp_path / "o1" / "hydro.nc")), H.load(str(tmp_path / "o2" / "hydro.nc"))
    np.testing.assert_array_equal(a.added_mass.values, b.added_mass.values)
    assert a.attrs["cache_key"] == b.attrs["cache_key"]
