"""Generate jaxses/vessels/cushion_water/<key>.npz: the pressure-patch spectra of the shipped vessels.

A vessel with cushion.free_surface = "dynamic" needs the spectrum of its cushion patch (L_c x B_c at its
speed and depth; jaxses.cushion_water, docs/design.md 3.2.1). Computing one takes minutes on two cores,
so the spectra of the shipped vessels ship with the package and are found before the user's cache
(`jaxses.cushion_water.cached_cushion_water`). Rerun this script after changing a shipped vessel's cushion
length (bow_seal.x_attach - stern_seal.x_front), beam, speed, depth, water density, g or
cushion.water_omega_max: the key is a hash of those inputs, so a stale file is never used, only not found
(delete the stale one by hand).

The vessel files are read by jaxses.vessel_io as usual (dynamic water asked for), with the user cache
pointed at a temporary folder; the spectra computed there are moved into the package.

Run:  python -m jaxses.vessels.generate_cushion_water [VESSEL ...]   (default: every shipped vessel)
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

from jaxses._files import user_cache_at
from jaxses.cushion_water import SHIPPED_SPECTRA
from jaxses.vessel_io import read_vessel_dict, shipped_vessels, vessel_from_dict


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("vessels", nargs="*", default=None)
    args = ap.parse_args(argv)
    SHIPPED_SPECTRA.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp, user_cache_at(tmp):
        _generate(args.vessels or shipped_vessels(), Path(tmp))
    return 0


def _generate(names, cache: Path) -> None:
    """Build each vessel with dynamic water (the user cache at `cache`) and move the new spectra into
    the package."""
    for name in names:
        d = read_vessel_dict(name)
        d.setdefault("cushion", {})["free_surface"] = "dynamic"
        t0 = time.perf_counter()
        vessel_from_dict(d, where=name)
        new = sorted((cache / "cushion_water").glob("*.npz"))
        for f in new:
            shutil.move(str(f), SHIPPED_SPECTRA / f.name)
            print(f"{name}: spectrum {f.name} computed in {time.perf_counter() - t0:.1f} s")
        if not new:
            print(f"{name}: its spectrum is already shipped")


if __name__ == "__main__":
    raise SystemExit(main())
