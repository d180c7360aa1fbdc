"""The XLA flag jaxses sets before JAX starts its CPU backend (docs/design.md 3.9).

`--xla_cpu_multi_thread_eigen=false`: on jax 0.10.2 (CPU), with XLA's multithreaded Eigen kernels the
compiled forward-mode Jacobian of a nonlinear simulation (`jaxses calibrate --model nonlinear`, the gradient
of benchmarks/bench_simulator.py) deadlocks when it runs: every runtime thread waits for work and the caller
waits for the result, for ever (0 % CPU). With single-threaded Eigen kernels it runs. Importing jaxses
appends the flag to XLA_FLAGS unless XLA_FLAGS already names it (the user's choice is kept). XLA reads its
flags when JAX creates the CPU backend, at the first computation: the flag takes effect if jaxses is
imported before anything has run on JAX. Checked by tests/test_xla_flags.py.
"""

from __future__ import annotations

import os

FLAG = "--xla_cpu_multi_thread_eigen"
"""The XLA flag that switches XLA's multithreaded Eigen CPU kernels on or off."""


def set_default_xla_flags() -> str:
    """Append `FLAG=false` to the XLA_FLAGS environment variable unless it already names FLAG; returns
    XLA_FLAGS as it is afterwards."""
    flags = os.environ.get("XLA_FLAGS", "")
    if FLAG not in flags:
        os.environ["XLA_FLAGS"] = f"{flags} {FLAG}=false".strip()
    return os.environ["XLA_FLAGS"]
