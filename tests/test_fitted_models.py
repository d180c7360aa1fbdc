"""Fitted models kept on disk (jaxses._fitted_models): the file round trip, the cache's order (memory,
shipped, user cache, fit), the warnings a fit raised, the shipped vessels' fits shipping, and (slow) the
shipped fits equal to fresh ones."""

import math
import warnings

import jax.numpy as jnp
import numpy as np
import pytest

from jaxses import _fitted_models as fm, cushion_water, load_vessel, radiation
from jaxses.radiation import RadiationModel


def _model(seed=0):
    rng = np.random.default_rng(seed)
    n = 5
    return RadiationModel(
        A_inf=jnp.asarray(rng.normal(size=(2, 2))), B_inf=jnp.zeros((2, 2)), C_inf=jnp.zeros((2, 2)),
        kernel=jnp.asarray(rng.normal(size=(7, 2, 2))), ss_A=jnp.asarray(rng.normal(size=(n, n))),
        ss_B=jnp.asarray(rng.normal(size=(n, 2))), ss_C=jnp.asarray(rng.normal(size=(2, n))),
        omega_table=jnp.linspace(0.1, 2.0, 4),
        excitation_table=jnp.asarray(rng.normal(size=(4, 2)) + 1j * rng.normal(size=(4, 2))),
        added_mass_table=jnp.asarray(rng.normal(size=(4, 2, 2))),
        damping_table=jnp.asarray(rng.normal(size=(4, 2, 2))), kernel_dt=0.05, wave_direction=math.pi,
        forward_speed=1.5)


def test_module_round_trip_is_exact(tmp_path):
    """Every field comes back bit for bit (complex included), static fields as Python floats; a file for
    other inputs, a truncated file and a missing file are not used; no temporary file is left."""
    m = _model()
    path = tmp_path / "m.npz"
    fm.write_module(m, path, "inputs A", ["a warning"])
    got, texts = fm.read_module(path, RadiationModel, "inputs A")
    assert texts == ["a warning"]
    for name in ("A_inf", "kernel", "ss_A", "ss_B", "ss_C", "excitation_table", "damping_table"):
        a, b = np.asarray(getattr(m, name)), np.asarray(getattr(got, name))
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    assert type(got.kernel_dt) is float and got.kernel_dt == 0.05 and got.forward_speed == 1.5
    assert fm.read_module(path, RadiationModel, "inputs B") is None
    assert fm.read_module(tmp_path / "missing.npz", RadiationModel, "inputs A") is None
    broken = tmp_path / "broken.npz"
    broken.write_bytes(path.read_bytes()[:200])
    assert fm.read_module(broken, RadiationModel, "inputs A") is None
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.npz", "m.npz"]


def test_cached_fit_fits_once_per_machine_and_keeps_its_warnings(tmp_path, monkeypatch):
    """The first call fits (and warns), a new process (an empty memory) reads the user cache (and warns the
    same words), other inputs fit again, and a fit whose cache folder cannot be written is still returned."""
    monkeypatch.setenv("JAXSES_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.setattr(fm, "SHIPPED_FITS", tmp_path / "shipped")
    calls = []

    def fit():
        calls.append(1)
        warnings.warn("the fit is poor", UserWarning, stacklevel=2)
        return _model(len(calls))

    with pytest.warns(UserWarning, match="the fit is poor"):
        a = fm.cached_fit("radiation", "x", RadiationModel, fit, {})
    assert len(calls) == 1
    files = list((tmp_path / "cache" / "fitted").iterdir())
    assert [f.name for f in files] == [f"{fm.fit_key('radiation', 'x')}.npz"]
    memory = {}
    with pytest.warns(UserWarning, match="the fit is poor"):
        b = fm.cached_fit("radiation", "x", RadiationModel, fit, memory)
    assert len(calls) == 1 and np.array_equal(np.asarray(a.ss_A), np.asarray(b.ss_A))
    assert fm.cached_fit("radiation", "x", RadiationModel, fit, memory) is b       # the memory
    with pytest.warns(UserWarning):
        fm.cached_fit("radiation", "y", RadiationModel, fit, {})
    assert len(calls) == 2
    # a shipped fit is found before the user cache
    fm.write_module(_model(99), tmp_path / "shipped" / f"{fm.fit_key('radiation', 'x')}.npz", "x")
    c = fm.cached_fit("radiation", "x", RadiationModel, fit, {})
    assert np.array_equal(np.asarray(c.ss_A), np.asarray(_model(99).ss_A)) and len(calls) == 2
    # a cache folder that cannot be written: the fit is returned all the same
    (tmp_path / "blocked").write_text("a file where the folder should be")
    monkeypatch.setenv("JAXSES_CACHE_DIR", str(tmp_path / "blocked"))
    with pytest.warns(UserWarning):
        fm.cached_fit("radiation", "z", RadiationModel, fit, {})
    assert len(calls) == 3


def test_the_key_follows_the_inputs_and_the_defaults():
    def f(a, b=1.0, *, c="x"):
        return a

    def g(a, b=2.0, *, c="x"):
        return a

    assert fm.defaults_text(f) == "b=1.0,c='x'"
    assert fm.fit_key("radiation", fm.defaults_text(f)) != fm.fit_key("radiation", fm.defaults_text(g))
    assert fm.fit_key("radiation", "x") != fm.fit_key("cushion_water", "x")


@pytest.mark.parametrize("name", ["HYDROSES", "DUTSES"])
def test_shipped_vessels_load_without_fitting(name, tmp_path, monkeypatch):
    """The fits of the shipped vessels ship (jaxses/vessels/fitted, `python -m
    jaxses.vessels.generate_fitted_models`): with an empty user cache and memory, loading a shipped vessel
    fits nothing. Fails when a shipped table, cushion or fitting default changes without regenerating."""
    monkeypatch.setenv("JAXSES_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(radiation, "_RADIATION_MODELS", {})
    monkeypatch.setattr(cushion_water, "_MEMORY_CACHE", {})

    def refuse(*args, **kwargs):
        raise AssertionError("a shipped vessel's fit is not shipped: run python -m jaxses.vessels.generate_fitted_models")

    real = fm.cached_fit
    monkeypatch.setattr(fm, "cached_fit", lambda kind, inputs, cls, compute, memory:
                        real(kind, inputs, cls, refuse, memory))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        v = load_vessel(name)
    assert v.cushion.water is not None
    assert not list(tmp_path.rglob("*.npz"))


def _transfer(A, B, C, D, omega):
    A, B, C = (np.asarray(x) for x in (A, B, C))
    n = A.shape[0]
    return np.stack([C @ np.linalg.solve(1j * w * np.eye(n) - A, B) + D for w in omega])


@pytest.mark.slow
@pytest.mark.parametrize("name", ["HYDROSES", "DUTSES"])
def test_shipped_fits_equal_fresh_fits(name, tmp_path, monkeypatch):
    """A fresh fit (empty caches, the shipped fits hidden) reproduces the shipped one: the hull radiation
    state space's transfer function C (i w - A)^-1 B and the water's compliance and seal-line elevation
    transfer functions within 1e-8 of their largest value over the fitted band (the same numbers on the
    machine that made them; another BLAS may round differently). Slow: about 2 minutes for HYDROSES."""
    monkeypatch.setenv("JAXSES_CACHE_DIR", str(tmp_path))
    shipped = load_vessel(name)
    monkeypatch.setattr(fm, "SHIPPED_FITS", tmp_path / "none")
    monkeypatch.setattr(radiation, "_RADIATION_MODELS", {})
    monkeypatch.setattr(cushion_water, "_MEMORY_CACHE", {})
    fresh = load_vessel(name)
    assert list((tmp_path / "fitted").glob("*.npz"))
    pairs = []
    if shipped.hulls.radiation is not None:
        r0, r1 = shipped.hulls.radiation, fresh.hulls.radiation
        w = np.asarray(r0.omega_table)
        pairs.append(("radiation", _transfer(r0.ss_A, r0.ss_B, r0.ss_C, 0.0, w),
                      _transfer(r1.ss_A, r1.ss_B, r1.ss_C, 0.0, w)))
        assert np.array_equal(np.asarray(r0.kernel), np.asarray(r1.kernel))
    w0, w1 = shipped.cushion.water, fresh.cushion.water
    w = np.asarray(w0.omega_table)
    pairs.append(("compliance", _transfer(w0.ss_A, w0.ss_B, w0.ss_C, w0.instantaneous, w),
                  _transfer(w1.ss_A, w1.ss_B, w1.ss_C, w1.instantaneous, w)))
    pairs.append(("edges", _transfer(w0.ss_A, w0.ss_B, w0.edge_C, w0.edge_instantaneous, w),
                  _transfer(w1.ss_A, w1.ss_B, w1.edge_C, w1.edge_instantaneous, w)))
    for what, a, b in pairs:
        err = np.max(np.abs(a - b)) / np.max(np.abs(a))
        print(name, what, "relative difference", err)
        assert err < 1e-8, (what, err)
