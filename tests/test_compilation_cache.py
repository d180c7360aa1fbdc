"""JAX's persistent compilation cache as jaxses sets it up (jaxses/_compilation_cache.py, docs/design.md 3.9).

The folder choice is checked in fresh processes (it is decided when jaxses is imported); the simulation's
compiled graph is checked to contain no host callback (which would keep it out of the cache); the slow
test runs `jaxses raos` twice and checks that the second process loads the sweep from the cache.
"""

import os
import subprocess
import sys

import jax
import jax.numpy as jnp
import pytest

PRINT_CACHE = ("import jaxses, jax, equinox._errors as e; "
               "print(jax.config.jax_compilation_cache_dir, jax.config.jax_compilation_cache_max_size, e.EQX_ON_ERROR)")


def _run_python(code, **env):
    full = {k: v for k, v in os.environ.items()
            if k not in ("JAX_COMPILATION_CACHE_DIR", "JAX_ENABLE_COMPILATION_CACHE", "EQX_ON_ERROR",
                         "JAXSES_COMPILATION_CACHE")}
    full.update(env)
    out = subprocess.run([sys.executable, "-c", code], env=full, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    return out.stdout.split()


def test_cache_is_opt_in(tmp_path):
    """Off unless asked for (jaxses/_compilation_cache.py says why); EQX_ON_ERROR is set either way."""
    folder, size, on_error = _run_python(PRINT_CACHE, JAXSES_CACHE_DIR=str(tmp_path))
    assert folder == "None" and on_error == "nan"


def test_default_folder_is_the_user_cache(tmp_path):
    folder, size, on_error = _run_python(PRINT_CACHE, JAXSES_CACHE_DIR=str(tmp_path), JAXSES_COMPILATION_CACHE="1")
    assert folder == str(tmp_path / "jax")
    assert int(size) == 4 * 1024**3
    assert on_error == "nan"


def test_user_choices_are_kept(tmp_path):
    other = tmp_path / "mine"
    folder, size, on_error = _run_python(PRINT_CACHE, JAXSES_CACHE_DIR=str(tmp_path), JAXSES_COMPILATION_CACHE="1",
                                         JAX_COMPILATION_CACHE_DIR=str(other), EQX_ON_ERROR="raise")
    assert folder == str(other)
    assert int(size) == -1  # jaxses leaves a folder the user chose as JAX configures it
    assert on_error == "raise"
    folder, *_ = _run_python(PRINT_CACHE, JAXSES_CACHE_DIR=str(tmp_path), JAX_ENABLE_COMPILATION_CACHE="false")
    assert folder == "None"


@pytest.mark.slow
def test_simulation_graph_has_no_host_callback():
    """The lowered simulation (DUTSES captive, one condition) calls nothing on the host: JAX's persistent
    cache refuses programs with host callbacks. Slow: tracing the simulation takes 1-2 minutes on 2 cores."""
    from jaxses import Settings, equilibrium, load_vessel, simulate
    from jaxses.linear import equilibrium_forcing

    vessel = load_vessel("DUTSES")
    eq = equilibrium(vessel)
    settings = Settings(n_transient=1, n_periods=1, samples_per_period=8)

    def run(omega):
        forcing = equilibrium_forcing(vessel, eq, omega, 0.01)
        return simulate(vessel, forcing, eq, settings).d.p

    text = jax.jit(run).lower(jnp.asarray(3.0)).as_text()
    assert "callback" not in text


@pytest.mark.slow
def test_second_process_loads_the_sweep_from_the_cache(tmp_path):
    """Two `jaxses raos` processes with the same (fresh) cache folder: the second finds the compiled sweep
    (JAX's log says 'Persistent compilation cache hit for jit__response_grid') and gives the same table."""
    env = {k: v for k, v in os.environ.items() if k not in ("JAX_COMPILATION_CACHE_DIR", "EQX_ON_ERROR")}
    env.update(JAXSES_CACHE_DIR=str(tmp_path / "cache"), JAXSES_COMPILATION_CACHE="1", JAX_LOG_COMPILES="1")
    tables = []
    for i in range(2):
        out = tmp_path / f"run{i}"
        res = subprocess.run([sys.executable, "-m", "jaxses.cli", "raos", "DUTSES", "--omega", "3", "--amplitude",
                              "0.01", "--periods", "2", "--transient-periods", "1", "--quiet", "--out", str(out)],
                             env=env, capture_output=True, text=True, timeout=1800)
        assert res.returncode == 0, res.stderr[-3000:]
        hit = "Persistent compilation cache hit for 'jit__response_grid'" in res.stderr
        assert hit == (i == 1), res.stderr[-3000:]
        tables.append((out / "dutses_raos.csv").read_text())
    assert tables[0] == tables[1]
