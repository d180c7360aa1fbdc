"""Test configuration: float64 everywhere (docs/design.md 1), jaxses imported first as in a user's process."""

import jax

jax.config.update("jax_enable_x64", True)

import jaxses  # noqa: E402, F401  before any test imports equinox: as a user's process (jaxses/_compilation_cache.py)

# isort: split
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

RANKINE_TABLE = Path(__file__).resolve().parents[1] / "jaxses" / "vessels" / "hydroses_hulls_rankine.nc"


@pytest.fixture(scope="session")
def hydroses_rankine_table():
    """The shipped HYDROSES forward-speed hull table (jaxses/vessels/hydroses_hulls_rankine.nc)."""
    from jaxses import hydro_data

    return hydro_data.load_hydro_dataset(RANKINE_TABLE)


@pytest.fixture(scope="session")
def hydroses_rankine_model(hydroses_rankine_table):
    """Its radiation model (dt 0.05 s, t_max 400 s, 40 exponentials per entry), built with the model's
    self-checks (A, B, state-space fit) turned into errors."""
    from jaxses import radiation

    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        return radiation.radiation_model_from_dataset(hydroses_rankine_table, dt=0.05, t_max=400.0, order=40)
