"""jaxses: a differentiable simulator of Surface Effect Ships (SES) in waves.

Conventions (docs/design.md 2): x forward, y to port, z up; origin on the calm-water plane, on the
centre plane, vertically through the centre of gravity; the frame moves with the mean speed U.
Heave eta3 is up-positive, pitch eta5 bow-down-positive; a hull point at x moves vertically by
eta3 - x*eta5. Complex amplitudes follow a(t) = Re{a_hat exp(+i omega_e t)}. SI units throughout.
"""

from ._compilation_cache import enable_default_compilation_cache as _enable_cache  # first: sets EQX_ON_ERROR

# isort: split
import jax as _jax  # noqa: E402

_jax.config.update("jax_enable_x64", True)
_enable_cache()

from .air import Fan as Fan, Leakage as Leakage  # noqa: E402
from .dynamics import make_forcing as make_forcing  # noqa: E402
from .equilibrium import Equilibrium as Equilibrium, equilibrium as equilibrium  # noqa: E402
from .linear import linear_response as linear_response  # noqa: E402
from .simulate import (  # noqa: E402
    PhysicsError as PhysicsError,
    Run as Run,
    Settings as Settings,
    check_run as check_run,
    simulate as simulate,
    simulate_direct as simulate_direct,
)
from .sweep import Response as Response, linear_raos as linear_raos, raos as raos, response as response  # noqa: E402
from .vessel import Vessel as Vessel, get_parameter as get_parameter, set_parameters as set_parameters  # noqa: E402
from .vessel_io import VesselFileError as VesselFileError, load_vessel as load_vessel  # noqa: E402
from .waves import RegularWave as RegularWave, wavenumber as wavenumber  # noqa: E402

__version__ = "0.1.0"
