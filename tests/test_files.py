"""jaxses._files: the atomic writer every result file goes through, and the one complex-netCDF convention."""

import os
import re
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from jaxses import _files, hydro, hydro_data
from jaxses._files import atomic_file, merge_complex, split_complex, write_text

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(not os.path.isdir("/proc/self/fd"), reason="needs /proc to name the fsynced file")
def test_atomic_file_replaces_fsyncs_and_sets_permissions(tmp_path, monkeypatch):
    path = tmp_path / "sub" / "out.txt"
    synced = []
    real_fsync = os.fsync

    def fsync(fd):
        synced.append(os.readlink(f"/proc/self/fd/{fd}"))
        real_fsync(fd)

    monkeypatch.setattr(_files.os, "fsync", fsync)
    write_text(path, "one")
    assert path.read_text() == "one"
    with atomic_file(path) as tmp:
        assert tmp.parent == path.parent and tmp.name.endswith(".tmp")
        tmp.write_text("two")
        assert path.read_text() == "one"  # the target is untouched until the block ends
    assert path.read_text() == "two"
    assert sorted(p.name for p in path.parent.iterdir()) == ["out.txt"]
    # the temporary file was fsynced before it replaced the target
    assert any(s.endswith(".tmp") for s in synced)
    umask = os.umask(0)
    os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o666 & ~umask


def test_atomic_file_leaves_nothing_behind_on_error(tmp_path):
    path = tmp_path / "out.bin"
    path.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="half way"):
        with atomic_file(path) as tmp:
            tmp.write_bytes(b"half")
            raise RuntimeError("half way")
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["out.bin"]


def test_no_other_atomic_writer_in_the_packages():
    """Every file of jaxses and calibration that replaces a file does it through jaxses._files: no other
    os.replace / os.rename / mkstemp / "+ '.tmp'" in the source (a second writer would diverge again)."""
    pattern = re.compile(r"os\.replace\(|os\.rename\(|mkstemp\(|\+ ?[\"']\.tmp[\"']")
    offenders = []
    for pkg in ("jaxses", "calibration"):
        for f in sorted((ROOT / pkg).rglob("*.py")):
            if f.name == "_files.py":
                continue
            for no, line in enumerate(f.read_text().splitlines(), start=1):
                if pattern.search(line):
                    offenders.append(f"{f.relative_to(ROOT)}:{no}: {line.strip()}")
    assert not offenders, "\n".join(offenders)


def _complex_dataset():
    w = np.linspace(0.5, 2.0, 4)
    return xr.Dataset({"force": (("omega", "dof"), (1.0 + 2.0j) * np.arange(8.0).reshape(4, 2), {"units": "N"}),
                       "mass": (("omega",), w * 3.0)}, coords={"omega": w, "dof": ["heave", "pitch"]},
                      attrs={"source": "test"})


def test_split_and_merge_complex_round_trip():
    ds = _complex_dataset()
    split = split_complex(ds)
    assert list(split.data_vars) == ["force_real", "force_imag", "mass"]
    assert split["force_real"].attrs == {"units": "N", "complex_part": "real"}
    assert split["force_imag"].attrs == {"units": "N", "complex_part": "imag"}
    xr.testing.assert_identical(merge_complex(split), ds)
    # a variable whose name ends in _real without its partner stays real
    lone = xr.Dataset({"p_real": ("x", [1.0, 2.0])})
    xr.testing.assert_identical(merge_complex(lone), lone)


def test_hydro_and_hydro_data_write_the_same_complex_names(tmp_path):
    """jaxses.hydro.save and jaxses.hydro_data.save_hydro_dataset store a complex variable under the same
    two names, and jaxses.hydro.load reads files written under the older NAME__re / NAME__im names."""
    ds = _complex_dataset()
    hydro.save(ds, str(tmp_path / "a.nc"))
    with xr.open_dataset(tmp_path / "a.nc") as raw:
        names_hydro = set(raw.data_vars)
    w = np.linspace(0.2, 2.0, 3)
    hd = hydro_data.make_hydro_dataset(w, np.tile(np.eye(2), (3, 1, 1)), np.tile(np.eye(2), (3, 1, 1)),
                                       (1 + 1j) * np.ones((3, 1, 2)), wave_direction=["head"])
    hydro_data.save_hydro_dataset(hd, tmp_path / "b.nc")
    with xr.open_dataset(tmp_path / "b.nc") as raw:
        names_table = set(raw.data_vars)
    assert {"force_real", "force_imag"} <= names_hydro and "force" not in names_hydro
    assert {"excitation_force_real", "excitation_force_imag"} <= names_table
    xr.testing.assert_identical(hydro.load(str(tmp_path / "a.nc")), ds)
    # the older naming
    old = ds.drop_vars("force").assign(force__re=ds["force"].real, force__im=ds["force"].imag)
    old.to_netcdf(tmp_path / "old.nc")
    back = hydro.load(str(tmp_path / "old.nc"))
    np.testing.assert_array_equal(back["force"].values, ds["force"].values)
    assert set(back.data_vars) == {"force", "mass"}


def test_user_cache_at_points_the_cache_and_restores_it(tmp_path, monkeypatch):
    import os

    from jaxses._files import user_cache_at, user_cache_dir

    monkeypatch.setenv("JAXSES_CACHE_DIR", str(tmp_path / "before"))
    with user_cache_at(tmp_path / "inside") as folder:
        assert user_cache_dir() == folder == tmp_path / "inside"
    assert user_cache_dir() == tmp_path / "before"
    monkeypatch.delenv("JAXSES_CACHE_DIR")
    try:
        with user_cache_at(tmp_path / "inside"):
            raise RuntimeError("inside the block")
    except RuntimeError:
        pass
    assert "JAXSES_CACHE_DIR" not in os.environ
