"""Generate jaxses/vessels/fitted/<kind>-<key>.npz: the fitted time-domain models of the shipped vessels.

Loading a vessel fits its hull radiation state space and its cushion-water model to frequency-domain
tables (`jaxses._fitted_models`): about two minutes for HYDROSES on two cores, paid once per machine and
kept in the user cache. The fits of the shipped vessels ship with the package so that a fresh machine
loads them in a fraction of a second. Rerun this script after changing what a fit depends on: a shipped
hull table, a shipped vessel's cushion patch (length, beam, speed, depth, water density, g,
cushion.water_omega_max), the kernel options, a fitting function's defaults or procedure (then raise
`jaxses._fitted_models.FIT_VERSION`). The key is a hash of those inputs, so a stale file is never used,
only not found (delete the stale one by hand; tests/test_fitted_models.py fails while a shipped vessel's
fit is missing).

The vessel files are read by jaxses.vessel_io as usual, with the user cache pointed at a temporary folder
and the shipped fits hidden; the fits made there are moved into the package.

Run:  python -m jaxses.vessels.generate_fitted_models [VESSEL ...]   (default: every shipped vessel)
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from jaxses import _fitted_models
from jaxses._files import user_cache_at
from jaxses.vessel_io import read_vessel_dict, shipped_vessels, vessel_from_dict


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("vessels", nargs="*", default=None)
    args = ap.parse_args(argv)
    shipped = _fitted_models.SHIPPED_FITS
    shipped.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, user_cache_at(tmp):
        _fitted_models.SHIPPED_FITS = Path(tmp) / "none"        # fit afresh, whatever ships
        try:
            for name in args.vessels or shipped_vessels():
                t0 = time.perf_counter()
                vessel_from_dict(read_vessel_dict(name), where=name)
                for f in sorted((Path(tmp) / "fitted").glob("*.npz")):
                    target = shipped / f.name
                    state = "replaced" if target.is_file() else "new"
                    shutil.move(str(f), target)
                    print(f"{name}: {f.name} ({state}) fitted in {time.perf_counter() - t0:.1f} s")
        finally:
            _fitted_models.SHIPPED_FITS = shipped
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
