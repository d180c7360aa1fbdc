"""File helpers shared by jaxses and calibration: the atomic writer and the complex-netCDF convention.

`atomic_file(path)` is the one way a result file is written: into a temporary file in the target folder,
flushed to disk (fsync), then moved over the target with os.replace, so a reader sees the old file or the
new one and never a half-written one; on any error the temporary file is removed and the target is left
untouched. `write_text(path, text)` is its text shortcut.

netCDF has no complex type. A complex variable NAME is stored as two real variables NAME_real and
NAME_imag with the same dimensions and attributes plus the attribute complex_part = "real" / "imag"
(`split_complex`); `merge_complex` restores it, and also reads the pair NAME__re / NAME__im of files
written by earlier versions of jaxses.hydro.save. `user_cache_dir()` is the one folder where jaxses
keeps what it computes once per machine (cushion-water spectra, hull coefficients of a user's mesh, JAX's
compiled programs). Checked by tests/test_files.py.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["atomic_file", "write_text", "split_complex", "merge_complex", "user_cache_dir", "user_cache_at"]

# the suffixes of the two halves of a complex netCDF variable (and the older pair, read only)
COMPLEX_PARTS = ("_real", "_imag")
_LEGACY_PARTS = ("__re", "__im")


def user_cache_dir() -> Path:
    """The user's cache folder for jaxses: $JAXSES_CACHE_DIR, else $XDG_CACHE_HOME/jaxses, else
    ~/.cache/jaxses (not created here)."""
    env = os.environ.get("JAXSES_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "jaxses"


@contextlib.contextmanager
def user_cache_at(folder):
    """Point the user cache folder ($JAXSES_CACHE_DIR) at `folder` for the block and restore it after (the
    generators of the shipped caches compute into a temporary folder). Checked by tests/test_files.py."""
    saved = os.environ.get("JAXSES_CACHE_DIR")
    os.environ["JAXSES_CACHE_DIR"] = str(folder)
    try:
        yield Path(folder)
    finally:
        if saved is None:
            os.environ.pop("JAXSES_CACHE_DIR", None)
        else:
            os.environ["JAXSES_CACHE_DIR"] = saved


def _fsync_path(path, directory=False):
    fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_file(path):
    """Context manager yielding a temporary path (a Path in the target's folder) to write the file at `path`.

    On normal exit of the block the temporary file is fsynced, given the usual permissions (0o666 masked
    by the umask) and moved over `path` with os.replace (then the folder is fsynced where the platform
    allows it). If the block raises, the temporary file is removed and `path` is unchanged. The target's
    folder is created if missing. Writers that pick a format from the file name must be told the format
    (the temporary name ends in .tmp). Checked by tests/test_files.py.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        _fsync_path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp creates the file 0o600
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    try:
        _fsync_path(path.parent, directory=True)
    except OSError:  # folders cannot be opened or fsynced on every platform
        pass


def write_text(path, text: str) -> Path:
    """Write `text` to `path` atomically (`atomic_file`); returns the path. Checked by tests/test_files.py."""
    path = Path(path)
    with atomic_file(path) as tmp:
        tmp.write_text(text)
    return path


def split_complex(ds):
    """A copy of the xarray Dataset `ds` with every complex variable NAME replaced by the real variables
    NAME_real and NAME_imag (same dimensions and attributes, plus complex_part = "real" / "imag"), in place
    of NAME in the variable order. Checked by tests/test_files.py."""
    import xarray as xr

    out = xr.Dataset(coords=ds.coords, attrs=dict(ds.attrs))
    for name in ds.data_vars:
        da = ds[name]
        if np.iscomplexobj(da.values):
            for suffix, part in zip(COMPLEX_PARTS, (np.real(da.values), np.imag(da.values))):
                out[f"{name}{suffix}"] = xr.DataArray(part, dims=da.dims,
                                                      attrs={**da.attrs, "complex_part": suffix[1:]})
        else:
            out[name] = da
    return out


def merge_complex(ds):
    """The inverse of `split_complex`: each pair NAME_real, NAME_imag (or the older NAME__re, NAME__im)
    of `ds` becomes the complex variable NAME with the real part's attributes (complex_part dropped); a
    variable without its partner is kept as it is. Checked by tests/test_files.py."""
    import xarray as xr

    out = xr.Dataset(coords=ds.coords, attrs=dict(ds.attrs))
    names = list(ds.data_vars)
    for name in names:
        for re_suffix, im_suffix in (COMPLEX_PARTS, _LEGACY_PARTS):
            base = name[: -len(re_suffix)] if name.endswith(re_suffix) else None
            if base and base + im_suffix in ds.data_vars:
                re = ds[name]
                im = ds[base + im_suffix]
                attrs = {k: v for k, v in re.attrs.items() if k != "complex_part"}
                out[base] = xr.DataArray(re.values + 1j * im.transpose(*re.dims).values, dims=re.dims,
                                         coords=re.coords, attrs=attrs)
                break
            base = name[: -len(im_suffix)] if name.endswith(im_suffix) else None
            if base and base + re_suffix in ds.data_vars:
                break  # the imaginary half, merged with its real half
        else:
            out[name] = ds[name]
    return out
