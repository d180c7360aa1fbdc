"""Test configuration: float64 everywhere (DESIGN section 1)."""

import jax

jax.config.update("jax_enable_x64", True)
