"""Vessel files: shipped definitions load; every bad input names its field (issue 2, Bad input)."""

import copy
import dataclasses
import math

import pytest

from jaxses.vessel import calibratable_parameters, get_parameter, set_parameters
from jaxses.vessel_io import (
    SCHEMA,
    FieldSpec,
    VesselFileError,
    load_vessel,
    read_vessel_dict,
    save_vessel_dict,
    shipped_vessels,
    updated_vessel_dict,
    vessel_from_dict,
)


@pytest.fixture(scope="module")
def dutses():
    return read_vessel_dict("DUTSES")


def test_shipped_vessels_load_with_sources():
    assert {"HYDROSES", "DUTSES"} <= set(shipped_vessels())
    for name in ("DUTSES", "HYDROSES"):
        data = read_vessel_dict(name)
        for sec, table in data.items():
            for key, entry in table.items():
                if isinstance(entry, dict):
                    assert entry.get("source"), f"{name}: {sec}.{key} has no source"
    v = load_vessel("DUTSES")
    assert float(v.cushion_length) == pytest.approx(3.0)
    assert float(v.cushion.beam) == pytest.approx(0.525)
    assert v.experiment == "captive"


def _bad(data, match):
    with pytest.raises(VesselFileError, match=match):
        vessel_from_dict(data)


def test_missing_and_unknown_keys(dutses):
    d = copy.deepcopy(dutses)
    del d["body"]["mass"]
    _bad(d, r"missing required field body\.mass")
    d = copy.deepcopy(dutses)
    d["body"]["masss"] = 1.0
    _bad(d, r"body\.masss")
    d = copy.deepcopy(dutses)
    d["engine"] = {}
    _bad(d, "unknown section")


def test_schema_entries_are_field_specs():
    """Every SCHEMA entry is a FieldSpec (a frozen record read by name: not a tuple, so a positional read
    fails) with a unit string, a float range lower <= upper, boolean flags, no default when required, and a
    default inside its own range (the rule of FieldSpec's docstring, as jaxses.vessel_io._value applies it)."""
    assert SCHEMA
    for (sec, key), spec in SCHEMA.items():
        name = f"{sec}.{key}"
        assert type(spec) is FieldSpec, name
        assert not isinstance(spec, tuple), name
        assert isinstance(spec.unit, str) and spec.unit, name
        assert all(type(x) is float for x in (spec.lower, spec.upper)), name
        assert spec.lower <= spec.upper, name
        assert type(spec.lower_inclusive) is bool and type(spec.required) is bool, name
        d = spec.default
        if spec.required:
            assert d is None, name
        elif d is not None:
            assert type(d) is float, name
            above = d >= spec.lower if spec.lower_inclusive else d > spec.lower
            assert above and d <= spec.upper and (math.isfinite(d) or spec.upper == math.inf), name
    spec = SCHEMA[("body", "mass")]
    with pytest.raises(TypeError):
        spec[0]
    with pytest.raises(dataclasses.FrozenInstanceError):
        spec.unit = "g"


@pytest.mark.parametrize("field,value,match", [
    (("body", "mass"), -1.0, r"body\.mass = -1.0 is outside the allowed range"),
    (("body", "mass"), 0.0, r"body\.mass"),
    (("hulls", "length"), 0.0, r"hulls\.length"),
    (("cushion", "beam"), float("nan"), r"cushion\.beam"),
    (("fan_cushion", "slope"), 0.001, r"fan_cushion\.slope"),
    (("leakage", "bow_coefficient"), -0.5, r"leakage\.bow_coefficient"),
    (("bow_seal", "angle"), 2.0, r"bow_seal\.angle"),
    (("vessel", "speed"), "fast", r"vessel\.speed must be a number"),
])
def test_bad_values_name_the_field(dutses, field, value, match):
    d = copy.deepcopy(dutses)
    sec, key = field
    entry = d[sec][key]
    if isinstance(entry, dict):
        entry["value"] = value
    else:
        d[sec][key] = value
    _bad(d, match)


def test_wrong_unit(dutses):
    d = copy.deepcopy(dutses)
    d["vessel"]["speed"]["unit"] = "kn"
    _bad(d, r"vessel\.speed must be given in 'm/s'")


def test_seal_geometry_that_cannot_close(dutses):
    d = copy.deepcopy(dutses)
    d["stern_seal"]["length_front"]["value"] = 0.01
    d["stern_seal"]["length_aft"]["value"] = 0.01
    _bad(d, r"length_front \+ length_aft")
    d = copy.deepcopy(dutses)
    d["stern_seal"]["x_front"]["value"] = 2.0
    _bad(d, r"stern_seal\.x_front")


def test_depth_must_exceed_draft(dutses):
    d = copy.deepcopy(dutses)
    d["environment"]["depth"]["value"] = 0.01
    _bad(d, r"environment\.depth")


def test_experiment_and_hull_type(dutses):
    d = copy.deepcopy(dutses)
    d["vessel"]["experiment"] = "flying"
    _bad(d, "experiment")
    d = copy.deepcopy(dutses)
    d["hulls"]["type"] = "trimaran"
    _bad(d, "hulls.type")
    d = copy.deepcopy(dutses)
    d["cushion"]["free_surface"] = "wavy"
    _bad(d, "cushion.free_surface = 'wavy'; allowed: 'rigid', 'static', 'dynamic'")


def test_unknown_vessel_name():
    with pytest.raises(VesselFileError, match="unknown vessel"):
        load_vessel("QUEEN_MARY")


def test_user_file_round_trip(tmp_path, dutses):
    d = updated_vessel_dict(dutses, {"leakage.bow_coefficient": 0.5}, "test fit")
    path = tmp_path / "mine.toml"
    save_vessel_dict(d, path)
    v = load_vessel(path)
    assert float(get_parameter(v, "leakage.bow_coefficient")) == 0.5
    assert not list(tmp_path.glob(".*.tmp"))


def test_parameters_by_name():
    v = load_vessel("DUTSES")
    names = calibratable_parameters(v)
    assert "leakage.bow_coefficient" in names and "stern_seal.length_aft" in names
    assert not any(n.startswith("environment.") for n in names)
    v2 = set_parameters(v, {"fan_cushion.slope": -1e-4})
    assert float(get_parameter(v2, "fan_cushion.slope")) == -1e-4
    with pytest.raises(KeyError, match="unknown vessel parameter"):
        set_parameters(v, {"leakage.nonsense": 1.0})


def _table(path, speed, omega=(1.0, 2.0, 4.0, 8.0, 16.0)):
    """A small smooth hull-coefficient table (DUTSES-sized numbers) written as a hydro netCDF."""
    import numpy as np

    from jaxses.hydro_data import make_hydro_dataset, save_hydro_dataset

    w = np.asarray(omega)
    eye = np.eye(2) * np.array([1.0, 0.1])
    A = (2.0 + 1.0 / (1 + w))[:, None, None] * eye
    B = (5.0 * w * np.exp(-w / 4))[:, None, None] * eye
    X = (100.0 * np.exp(-w / 8))[:, None, None] * np.array([[1.0, 0.1j]])
    save_hydro_dataset(make_hydro_dataset(w, A, B, X, wave_direction=["head"], forward_speed=speed), path)


@pytest.mark.filterwarnings("ignore:radiation")  # the 5-point toy table is no fit test for the kernel
def test_hull_table_must_match_the_vessel_speed_and_the_waves(tmp_path, dutses):
    """A forward-speed table is computed at one speed: another vessel speed is refused; the sweep refuses
    waves whose encounter frequency lies outside the excitation table (it is interpolated, never
    extrapolated) and a heading the table was not loaded for."""
    import numpy as np

    from jaxses.sweep import check_hull_table

    d = copy.deepcopy(dutses)
    d["vessel"]["hydro"] = str(tmp_path / "u.nc")
    opts = dict(dt=0.05, t_max=20.0, order=4)
    _table(tmp_path / "u.nc", speed=3.0)
    with pytest.raises(VesselFileError, match=r"forward_speed = 3 m/s but vessel.speed = 3.72"):
        vessel_from_dict(d, hydro_options=opts)
    d["vessel"]["speed"]["value"] = 3.0
    v = vessel_from_dict(d, hydro_options=opts)
    g = float(v.environment.g)
    w = np.array([1.5, 2.0])
    check_hull_table(v, w, w**2 / g, "head")             # omega_e = 2.2, 3.2 rad/s: inside
    w = np.array([1.5, 4.0])                              # omega_e(4) = 8.9 rad/s: inside [1, 16]
    check_hull_table(v, w, w**2 / g, "head")
    w = np.array([0.5])                                   # omega_e = 0.58 rad/s < 1
    with pytest.raises(ValueError, match="encounter frequencies .* outside the hull excitation table"):
        check_hull_table(v, w, w**2 / g, "head")
    w = np.array([2.0])
    with pytest.raises(ValueError, match="heading = 'following'"):
        check_hull_table(v, w, w**2 / g, "following")
    # a zero-speed table is accepted at any vessel speed and looked up at the wave frequency
    _table(tmp_path / "u.nc", speed=0.0)
    v0 = vessel_from_dict(d, hydro_options=opts)
    w = np.array([0.5])
    with pytest.raises(ValueError, match="wave frequencies .* outside the hull excitation table"):
        check_hull_table(v0, w, w**2 / g, "head")
