"""Output files: RAO tables (netCDF and CSV, with units) and PNG plots; atomic writes only.

Every file is written through jaxses._files.atomic_file (a temporary file in the target folder, fsync,
os.replace), so an interrupted run leaves no half-written result.
"""

from __future__ import annotations

from pathlib import Path

import xarray as xr

from ._files import atomic_file


def save_netcdf(ds: xr.Dataset, path) -> Path:
    """Write a Dataset to netCDF (string variables kept as text) atomically; returns the Path."""
    path = Path(path)
    with atomic_file(path) as tmp:
        ds.to_netcdf(tmp)
    return path


def save_csv(ds: xr.Dataset, path) -> Path:
    """Write the (level, omega) variables as a long CSV table; the units go into the header row."""
    flat = [v for v in ds.data_vars if ds[v].ndim == 2 or (ds[v].ndim == 1 and "omega" in ds[v].dims)]
    df = ds[flat].to_dataframe().reset_index()
    units = {c: ds[c].attrs.get("units", "") if c in ds.variables else "" for c in df.columns}
    df.columns = [f"{c} [{units[c]}]" if units[c] else c for c in df.columns]
    path = Path(path)
    with atomic_file(path) as tmp:
        df.to_csv(tmp, index=False)
    return path


PLOTS = {
    "heave_rao": "Heave RAO |eta3|/A [-]",
    "pitch_rao": "Pitch RAO |eta5|/(kA) [-]",
    "cushion_pressure_rao": "Cushion pressure RAO |p_c|/(rho g A) [-]",
    "added_resistance_operator": "Added resistance R_add/A^2 [N/m^2]",
    "heave_force_rao": "Heave force |F3|/A [N/m]",
}


def save_plots(ds: xr.Dataset, folder, prefix: str, variables=None) -> list[Path]:
    """One PNG per variable: curves against wave frequency, one per steepness/amplitude level
    (like the paper's figures 2-5 and 6-8)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    level = [d for d in ds.dims if d not in ("omega", "harmonic")]
    variables = variables or [v for v in PLOTS if v in ds]
    out = []
    for var in variables:
        fig, ax = plt.subplots(figsize=(6, 4))
        if level:
            lv = level[0]
            for val in ds[lv].values:
                sel = ds[var].sel({lv: val})
                label = f"kA = {val:g}" if lv == "steepness" else f"A = {val:g} m"
                ax.plot(ds["omega"].values, sel.values, marker=".", label=label)
            ax.legend()
        else:
            ax.plot(ds["omega"].values, ds[var].values, marker=".")
        ax.set_xlabel("wave frequency [rad/s]")
        ax.set_ylabel(PLOTS.get(var, var))
        ax.set_title(f"{ds.attrs.get('vessel', '')}: {PLOTS.get(var, var).split(' [')[0]}")
        ax.grid(True, alpha=0.3)
        fig.tight_layout()
        path = Path(folder) / f"{prefix}_{var}.png"
        with atomic_file(path) as tmp:
            fig.savefig(tmp, format="png", dpi=110)
        plt.close(fig)
        out.append(path)
    return out


def describe(ds: xr.Dataset) -> str:
    """A short text table of the RAOs for the terminal."""
    level = [d for d in ds.dims if d not in ("omega", "harmonic")]
    lines = []
    cols = [c for c in ("heave_rao", "pitch_rao", "cushion_pressure_rao", "heave_force_rao", "added_resistance") if c in ds]
    head = f"{'level':>10} {'omega':>7} " + " ".join(f"{c:>22}" for c in cols)
    lines.append(head)
    levels = ds[level[0]].values if level else [None]
    for lv in levels:
        sub = ds.sel({level[0]: lv}) if level else ds
        for j, w in enumerate(ds["omega"].values):
            vals = " ".join(f"{float(sub[c].values[j]):22.5g}" for c in cols)
            lines.append(f"{(lv if lv is not None else 0):10.4g} {w:7.3f} {vals}")
    return "\n".join(lines)
