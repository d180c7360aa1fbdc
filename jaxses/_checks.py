"""Validation helpers shared by the model's parameter classes (the seals' ``__check_init__``).

`is_concrete(value)` is False for a JAX tracer (a value inside jit, grad or vmap, which cannot be
compared); `check_value(name, value, ok, allowed)` raises a ValueError naming the parameter when a
concrete value is not finite or fails the predicate `ok`, and does nothing for a traced one.
Checked by test_bad_geometry_raises_naming_field in tests/test_seals_bow_finger.py and
tests/test_seals_stern_bag.py.
"""

from __future__ import annotations

import jax
import numpy as np

__all__ = ["is_concrete", "check_value"]


def is_concrete(value) -> bool:
    """True unless `value` is a JAX tracer (then its value is unknown at trace time)."""
    return not isinstance(value, jax.core.Tracer)


def check_value(name: str, value, ok, allowed: str) -> None:
    """Raise ValueError naming ``name`` when a concrete ``value`` fails ``ok`` (or is not finite)."""
    if not is_concrete(value):
        return
    v = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(v)) or not np.all(ok(v)):
        raise ValueError(f"{name}={value!r} is invalid: {name} must be {allowed} (and finite).")
