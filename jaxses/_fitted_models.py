"""Fitted models kept on disk: a vessel's hull radiation model and its cushion-water model, fitted once.

Loading a vessel fits two time-domain models to frequency-domain tables: the hull radiation state space
(matrix pencil of the retardation kernel, `jaxses.radiation.radiation_model_from_dataset`) and the cushion
water's pole-residue model (vector fitting, `jaxses.cushion_water.cushion_water_model`). Both are pure
functions of their inputs and take from tens of seconds to minutes on two cores, so a fitted model is
stored as an .npz file of its fields under a key, a hash of

* the kind of model and `FIT_VERSION` (raise it when a fitting procedure changes its result),
* a text that names every input of the fit (for the radiation model a sha1 of the hull table's content,
  `jaxses.radiation.table_digest`, and the kernel options; for the water the patch, its speed, depth and
  band) and
* the default arguments of the fitting function (so changing a default makes a new key),

and is looked up first among the fits shipped for the shipped vessels (`SHIPPED_FITS`, written by
`python -m jaxses.vessels.generate_fitted_models`), then in the user cache (`user_cache_dir()/fitted`);
a new fit is written there atomically (`jaxses._files.atomic_file`). A file whose stored input text differs
from the one asked for, or that cannot be read, is not used. The warnings a fit raised (its self-checks)
are stored with it and raised again when it is read back. Checked by tests/test_fitted_models.py.
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import warnings
import zipfile
from pathlib import Path

import jax.numpy as jnp
import numpy as np

from ._files import atomic_file, user_cache_dir

__all__ = ["FIT_VERSION", "SHIPPED_FITS", "cached_fit", "defaults_text", "fit_key", "read_module", "write_module"]

FIT_VERSION = 1
SHIPPED_FITS = Path(__file__).resolve().parent / "vessels" / "fitted"
_INPUTS, _WARNINGS = "__inputs__", "__warnings__"


def defaults_text(function) -> str:
    """The default arguments of `function` as text (`name=repr(value)`, in signature order)."""
    return ",".join(f"{p.name}={p.default!r}" for p in inspect.signature(function).parameters.values()
                    if p.default is not inspect.Parameter.empty)


def fit_key(kind: str, inputs: str) -> str:
    """The file name stem of a fit: `kind`-<20 hex digits of sha256(kind, FIT_VERSION, inputs)>."""
    digest = hashlib.sha256(f"{kind}|{FIT_VERSION}|{inputs}".encode()).hexdigest()[:20]
    return f"{kind}-{digest}"


def write_module(module, path, inputs: str, warning_texts=()) -> None:
    """Write the fields of the equinox module `module` to `path` (.npz, atomically), with the input text and
    the warnings its fit raised. Every field must be an array or a Python number."""
    arrays = {f.name: np.asarray(getattr(module, f.name)) for f in dataclasses.fields(module)}
    arrays[_INPUTS] = np.asarray(inputs)
    arrays[_WARNINGS] = np.asarray(list(warning_texts), dtype=str)
    with atomic_file(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, **arrays)


def read_module(path, cls, inputs: str):
    """(module, warning texts) read from `path` as written by `write_module`, or None where the file is
    missing, unreadable, lacks a field of `cls` or was written for other inputs. Static fields come back as
    Python numbers, the others as JAX arrays of the stored dtype."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if str(z[_INPUTS]) != inputs:
                return None
            values = {}
            for f in dataclasses.fields(cls):
                a = z[f.name]
                values[f.name] = a.item() if f.metadata.get("static", False) else jnp.asarray(a)
            texts = [str(t) for t in z[_WARNINGS]]
    except (OSError, KeyError, ValueError, EOFError, zipfile.BadZipFile):
        return None
    return cls(**values), texts


def cached_fit(kind: str, inputs: str, cls, compute, memory: dict):
    """The model `compute()` of class `cls` for `inputs`, fitted once per machine: from `memory` (a dict
    the caller keeps for this process), else from the shipped fits, else from the user cache, else computed
    and written to the user cache (a read-only cache folder: computed each time). The fit's warnings are
    raised whether it is computed or read."""
    if inputs in memory:
        return memory[inputs]
    name = f"{fit_key(kind, inputs)}.npz"
    user_path = user_cache_dir() / "fitted" / name
    found = None
    for path in (SHIPPED_FITS / name, user_path):
        if found is None and path.is_file():
            found = read_module(path, cls, inputs)
    if found is not None:
        model, texts = found
        for text in texts:
            warnings.warn(text, UserWarning, stacklevel=3)
    else:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            model = compute()
        for w in caught:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        try:
            write_module(model, user_path, inputs, [str(w.message) for w in caught])
        except OSError:
            pass
    memory[inputs] = model
    return model
