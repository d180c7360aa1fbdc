"""JAX's persistent compilation cache for jaxses, opt-in (docs/design.md 3.9).

Compiling a simulation, a sweep or a calibration residual takes minutes; with the cache a second
process loads the compiled programs from disk instead. It is OFF by default: on jax 0.10.2 (CPU),
loading the cached forward-mode Jacobian of the DUTSES linear-model calibration (dynamic water, the
seals on it) from the cache crashes the process with a segmentation fault in libjax_common (a stack
overflow while deserialising), while compiling it afresh works; a crash is worse than a recompile.
`enable_default_compilation_cache` (called when jaxses is imported):

* JAXSES_COMPILATION_CACHE=1 points JAX at `user_cache_dir()/jax`, capped at `MAX_BYTES`;
* JAX_COMPILATION_CACHE_DIR (or jax.config's jax_compilation_cache_dir set before importing jaxses)
  names a folder of the user's own, and jaxses leaves it alone (JAX then uses it);
* JAX_ENABLE_COMPILATION_CACHE=false switches the cache off whatever else is set.

The cache is capped at `MAX_BYTES` (least recently used entries evicted first); the cap makes JAX lock
the folder (filelock), so processes running at once (pytest-xdist workers, two shells) share it safely.

JAX stores only programs without host callbacks. The simulation's interval, first step and output times
are Python numbers (jaxses.simulate integrates in encounter periods), so diffrax's checks of them resolve
while tracing; its remaining run-time check (the output times increase and lie in the interval, on arrays
built inside the trace) would be a callback under equinox's default EQX_ON_ERROR=raise. Importing jaxses
therefore sets EQX_ON_ERROR=nan unless the user has set it (the equinox maintainers' advice for caching
a diffrax solve): a failed equinox check then returns NaN instead of raising, and every jaxses run checks
its own results and names a failure in words (jaxses.simulate.describe_failures). It takes effect only
if jaxses is imported before equinox (import jaxses first, or set EQX_ON_ERROR yourself).
Checked by tests/test_compilation_cache.py.
"""

from __future__ import annotations

import os

os.environ.setdefault("EQX_ON_ERROR", "nan")  # before equinox is imported (see the module docstring)

import jax  # noqa: E402

from ._files import user_cache_dir  # noqa: E402

MAX_BYTES = 4 * 1024**3
"""Upper bound of the default cache folder's size [bytes]."""


def enable_default_compilation_cache() -> str | None:
    """Set jax_compilation_cache_dir to `user_cache_dir()/jax` (and the size cap) if JAXSES_COMPILATION_CACHE
    is 1 (or true, yes, on), the user has set no folder and has not switched the cache off; returns the
    folder in use, or None when the cache is off."""
    if not jax.config.jax_enable_compilation_cache:
        return None
    if jax.config.jax_compilation_cache_dir:
        return jax.config.jax_compilation_cache_dir
    if os.environ.get("JAXSES_COMPILATION_CACHE", "").strip().lower() not in ("1", "true", "yes", "on"):
        return None
    folder = user_cache_dir() / "jax"
    jax.config.update("jax_compilation_cache_dir", str(folder))
    if jax.config.jax_compilation_cache_max_size == -1:
        jax.config.update("jax_compilation_cache_max_size", MAX_BYTES)
    return str(folder)
