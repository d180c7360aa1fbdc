"""netCDF save/load of hydrodynamic Datasets (complex split into real/imag variables)."""

from __future__ import annotations

import numpy as np
import xarray as xr


def save(ds: xr.Dataset, path: str) -> None:
    """Write ``ds`` to netCDF; complex variables become NAME__re and NAME__im."""
    out = ds.copy()
    for name in list(out.data_vars):
        v = out[name]
        if np.iscomplexobj(v.values):
            out[name + "__re"] = (v.dims, v.values.real, dict(v.attrs))
            out[name + "__im"] = (v.dims, v.values.imag, dict(v.attrs))
            out = out.drop_vars(name)
    out.to_netcdf(path)


def load(path: str) -> xr.Dataset:
    """Read a Dataset written by `save`, restoring the complex variables."""
    with xr.open_dataset(path) as f:
        ds = f.load()
    for name in list(ds.data_vars):
        if name.endswith("__re"):
            base = name[:-4]
            re, im = ds[name], ds[base + "__im"]
            ds[base] = (re.dims, re.values + 1j * im.values, dict(re.attrs))
            ds = ds.drop_vars([name, base + "__im"])
    return ds
