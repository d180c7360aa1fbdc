"""jaxses._xla_flags: importing jaxses switches XLA's multithreaded Eigen CPU kernels off (the deadlock of a
nonlinear forward-mode Jacobian, docs/design.md 3.9) unless the user's XLA_FLAGS name the flag."""

import os
import subprocess
import sys

_PROBE = ("import os, jaxses, jax; jax.numpy.zeros(1).block_until_ready(); "
          "print(os.environ.get('XLA_FLAGS', ''))")


def _xla_flags_after_import(env_flags):
    env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
    if env_flags is not None:
        env["XLA_FLAGS"] = env_flags
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


def test_import_switches_multithreaded_eigen_off():
    assert _xla_flags_after_import(None) == "--xla_cpu_multi_thread_eigen=false"
    # other flags of the user's stay, the jaxses flag is appended
    assert _xla_flags_after_import("--xla_force_host_platform_device_count=2").split() == [
        "--xla_force_host_platform_device_count=2", "--xla_cpu_multi_thread_eigen=false"]


def test_the_users_choice_is_kept():
    assert _xla_flags_after_import("--xla_cpu_multi_thread_eigen=true") == "--xla_cpu_multi_thread_eigen=true"
