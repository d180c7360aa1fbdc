"""The few jaxses entry points calibration uses, looked up in one place (top-level API first, then the
implementing modules), imported lazily so that `calibration` imports without the simulator."""

from __future__ import annotations


def _get(name, module):
    import importlib

    import jaxses

    if hasattr(jaxses, name):
        return getattr(jaxses, name)
    return getattr(importlib.import_module(f"jaxses.{module}"), name)


def load_vessel(name_or_path):
    """jaxses.load_vessel: a shipped vessel name (DUTSES, HYDROSES) or a TOML path -> Vessel."""
    return _get("load_vessel", "vessel_io")(name_or_path)


def response(*args, **kwargs):
    """jaxses.response(vessel, omega, amplitude, settings=None, eq=None) -> Response."""
    return _get("response", "sweep")(*args, **kwargs)


def equilibrium(vessel):
    """jaxses.equilibrium(vessel) -> Equilibrium (calm water)."""
    return _get("equilibrium", "equilibrium")(vessel)


def settings(**kwargs):
    """jaxses.Settings(**kwargs) (simulation settings; all static)."""
    return _get("Settings", "simulate")(**kwargs)
