"""jaxses: a differentiable simulator of Surface Effect Ships (SES) in waves.

Conventions (DESIGN.md section 2): x forward, y to port, z up; origin on the calm-water plane, on the
centre plane, vertically through the centre of gravity; the frame moves with the mean speed U.
Heave eta3 is up-positive, pitch eta5 bow-down-positive; a hull point at x moves vertically by
eta3 - x*eta5. Complex amplitudes follow a(t) = Re{a_hat exp(+i omega_e t)}. SI units throughout.
"""

import jax as _jax

_jax.config.update("jax_enable_x64", True)
