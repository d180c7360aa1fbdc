"""netCDF save/load of hydrodynamic Datasets, complex variables as NAME_real / NAME_imag
(the convention of jaxses._files.split_complex; files with the older NAME__re / NAME__im pairs are read too)."""

from __future__ import annotations

import xarray as xr

from .._files import atomic_file, merge_complex, split_complex


def save(ds: xr.Dataset, path: str) -> None:
    """Write ``ds`` to netCDF atomically (jaxses._files.atomic_file); a complex variable NAME becomes
    NAME_real and NAME_imag (jaxses._files.split_complex). Checked by tests/test_files.py."""
    out = split_complex(ds)
    with atomic_file(path) as tmp:
        out.to_netcdf(tmp)


def load(path: str) -> xr.Dataset:
    """Read a Dataset written by `save`, restoring the complex variables (jaxses._files.merge_complex)."""
    with xr.open_dataset(path) as f:
        ds = f.load()
    return merge_complex(ds)
