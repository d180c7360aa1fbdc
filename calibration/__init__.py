"""calibration: fit SES model parameters (leakage, fans, seals, ...) to towing-tank data by gradients.

The inverse problem on top of the `jaxses` simulator: a tank-data format with validating loaders
(`tankdata`), parameters by dotted name with bound-enforcing transforms (`parameters`), the weighted
least-squares problem whose loss and gradient are one jit-compiled function over the data set (`problem`),
optax Adam / L-BFGS and Levenberg-Marquardt fits with several starts and resumable checkpoints (`fit`),
Gauss-Newton standard errors and identifiability warnings (`uncertainty`), reports and plots (`report`) and
the `jaxses calibrate` command line (`cli`). Conventions and units: docs/design.md 2 (SI units;
a(t) = Re{a exp(+i omega_e t)}, phases referenced to the incident crest at x = 0).
"""

import jaxses as _jaxses  # noqa: F401  first: float64, the compilation cache and EQX_ON_ERROR (jaxses/_compilation_cache.py)
from jaxses import load_vessel as load_vessel

from .fit import FitOptions as FitOptions, FitResult as FitResult, NonFiniteLoss as NonFiniteLoss, fit as fit
from .models import get_model as get_model
from .parameters import ParameterSpec as ParameterSpec, get_parameter as get_parameter, set_parameters as set_parameters
from .problem import (
    Problem as Problem,
    frequency_range as frequency_range,
    loss as loss,
    loss_and_grad as loss_and_grad,
    make_problem as make_problem,
    nonfinite_conditions as nonfinite_conditions,
    predict as predict,
    residuals as residuals,
)
from .tankdata import (
    QUANTITIES as QUANTITIES,
    TankData as TankData,
    TankDataError as TankDataError,
    load as load_data,  # noqa: F401  a public name under another name (ruff counts only `x as x`)
    load_csv as load_csv,
    load_netcdf as load_netcdf,
    save_csv as save_csv,
    save_netcdf as save_netcdf,
)
from .uncertainty import (
    NonIdentifiableWarning as NonIdentifiableWarning,
    Uncertainty as Uncertainty,
    gauss_newton as gauss_newton,
)
