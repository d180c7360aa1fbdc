"""Tank-data format: loaders, unit conversion, round trips, and errors that name the row and column."""

import json
import math

import numpy as np
import pytest

from calibration.tankdata import TankDataError, load, load_csv, load_netcdf, save_csv, save_netcdf

HEADER = "vessel,experiment,speed,omega,amplitude,quantity,value,phase,uncertainty"
GOOD_ROWS = [
    "DUTSES,captive,3.72,3.0,0.02,heave_force,12.5,0.3,0.2",
    "DUTSES,captive,3.72,4.0,0.02,cushion_pressure,60.0,,1.5",
    "DUTSES,free,3.72,5.0,0.03,added_resistance,-0.4,,0.05",
]
RANGE = (1.0, 10.0)


def write(tmp_path, lines, name="data.csv"):
    p = tmp_path / name
    p.write_text("\n".join(lines) + "\n")
    return p


def test_good_file_loads_in_si(tmp_path):
    p = write(tmp_path, ["# units: omega=rad/s, amplitude=mm, phase=deg, heave=mm",
                         "# description: a test", HEADER.replace(",uncertainty", ",uncertainty,unit"),
                         "DUTSES,free,3.72,3.0,20,heave,12.0,90,0.5,",
                         "DUTSES,free,3.72,3.5,20,pitch,1.5,-45,0.1,deg"])
    d = load_csv(p, vessel_name="dutses", omega_range=RANGE)
    assert len(d) == 2
    np.testing.assert_allclose(d.amplitude, [0.02, 0.02])
    np.testing.assert_allclose(d.value, [0.012, math.radians(1.5)])
    np.testing.assert_allclose(d.uncertainty, [0.0005, math.radians(0.1)])
    np.testing.assert_allclose(d.phase, [math.pi / 2, -math.pi / 4])
    assert d.metadata["description"] == "a test"
    assert list(d.unit) == ["mm", "deg"]


def test_sidecar_and_round_trips(tmp_path):
    p = write(tmp_path, [HEADER] + GOOD_ROWS)
    (tmp_path / "data.json").write_text(json.dumps({"units": {"phase": "rad"},
                                                    "metadata": {"true_parameters": {"a.b": 1.5}}}))
    d = load_csv(p, vessel_name="DUTSES", omega_range=RANGE)
    assert d.true_parameters == {"a.b": 1.5}
    assert np.isnan(d.phase[1]) and d.phase[0] == 0.3
    save_csv(d, tmp_path / "copy.csv")
    save_netcdf(d, tmp_path / "copy.nc")
    for e in (load(tmp_path / "copy.csv"), load(tmp_path / "copy.nc", omega_range=RANGE)):
        for f in ("speed", "omega", "amplitude", "value", "uncertainty"):
            np.testing.assert_allclose(getattr(e, f), getattr(d, f), rtol=1e-9)
        np.testing.assert_array_equal(np.isnan(e.phase), np.isnan(d.phase))
        assert list(e.quantity) == list(d.quantity) and e.true_parameters == {"a.b": 1.5}


def test_steepness_instead_of_amplitude(tmp_path):
    p = write(tmp_path, ["vessel,experiment,speed,omega,steepness,quantity,value,uncertainty",
                         "HYDROSES,free,23.15,0.5,0.05,heave_rao,0.9,0.02"])
    d = load_csv(p)
    assert np.isnan(d.amplitude[0]) and d.steepness[0] == 0.05


def test_rows_at_selects_levels(tmp_path):
    """rows_at: the rows at the named amplitudes (to isclose's tolerance, so 0.02 matches 0.02 + 1e-12), none
    for a level not in the data, and none for rows that give a steepness instead (NaN amplitude)."""
    d = load_csv(write(tmp_path, [HEADER] + GOOD_ROWS), omega_range=RANGE)
    assert d.rows_at("amplitude", [0.02 + 1e-12]).tolist() == [True, True, False]
    assert d.rows_at("amplitude", [0.02, 0.03]).tolist() == [True, True, True]
    assert not d.rows_at("amplitude", [0.025]).any()
    s = load_csv(write(tmp_path, ["vessel,experiment,speed,omega,steepness,quantity,value,uncertainty",
                                  "HYDROSES,free,23.15,0.5,0.05,heave_rao,0.9,0.02"], "steep.csv"))
    assert s.rows_at("steepness", [0.05]).tolist() == [True]
    assert not s.rows_at("amplitude", [0.05]).any()


@pytest.mark.parametrize(
    "lines, line, column, words",
    [
        # missing column
        (["vessel,experiment,speed,omega,amplitude,quantity,value"] + ["DUTSES,captive,3.72,3,0.02,heave_force,1"],
         1, "uncertainty", "missing column"),
        # text in a number (data row 2 is line 3)
        ([HEADER, GOOD_ROWS[0], "DUTSES,captive,3.72,four,0.02,heave_force,12.5,0.3,0.2"], 3, "omega",
         "as a number"),
        # negative uncertainty
        ([HEADER, GOOD_ROWS[0], GOOD_ROWS[1], "DUTSES,captive,3.72,4.5,0.02,heave_force,12.5,,-0.2"], 4,
         "uncertainty", "> 0"),
        # zero uncertainty
        ([HEADER, "DUTSES,captive,3.72,4.5,0.02,heave_force,12.5,,0"], 2, "uncertainty", "> 0"),
        # unknown quantity
        ([HEADER, GOOD_ROWS[0], "DUTSES,captive,3.72,4.5,0.02,roll,1.0,,0.1"], 3, "quantity", "unknown quantity"),
        # frequency outside the vessel's range
        ([HEADER, GOOD_ROWS[0], GOOD_ROWS[1], "DUTSES,captive,3.72,25.0,0.02,heave_force,1.0,,0.1"], 4, "omega",
         "outside the vessel's range"),
        # negative amplitude of a harmonic quantity
        ([HEADER, "DUTSES,captive,3.72,4.5,0.02,heave_force,-1.0,,0.1"], 2, "value", "amplitude"),
        # a phase on a mean quantity
        ([HEADER, "DUTSES,free,3.72,4.5,0.02,added_resistance,1.0,0.2,0.1"], 2, "phase", "no phase"),
        # unknown experiment
        ([HEADER, "DUTSES,flying,3.72,4.5,0.02,heave,1.0,,0.1"], 2, "experiment", "unknown experiment"),
        # wrong vessel
        ([HEADER, GOOD_ROWS[0], "HYDROSES,captive,3.72,4.5,0.02,heave_force,1.0,,0.1"], 3, "vessel",
         "does not match"),
        # missing value in a required column
        ([HEADER, "DUTSES,captive,,4.5,0.02,heave_force,1.0,,0.1"], 2, "speed", "missing"),
        # too few fields
        ([HEADER, "DUTSES,captive,3.72,4.5"], 2, "amplitude", "fields"),
        # steepness beyond breaking
        (["vessel,experiment,speed,omega,steepness,quantity,value,uncertainty",
          "DUTSES,free,3.72,3.0,0.6,heave_rao,0.9,0.02"], 2, "steepness", "breaking"),
        # bad unit
        ([HEADER + ",unit", "DUTSES,captive,3.72,4.5,0.02,heave_force,1.0,,0.1,kg"], 2, "unit", "not allowed"),
    ],
)
def test_bad_csv_names_line_and_column(tmp_path, lines, line, column, words):
    p = write(tmp_path, ["# a comment line before the header"] + lines)
    with pytest.raises(TankDataError) as e:
        load_csv(p, vessel_name="DUTSES", omega_range=RANGE)
    # lines are counted in the file (the comment is line 1)
    assert e.value.line == line + 1
    assert e.value.column == column
    msg = str(e.value)
    assert f"line {line + 1}" in msg and repr(column) in msg and words in msg
    assert str(p) in msg


def test_bad_netcdf_names_row_and_column(tmp_path):
    d = load_csv(write(tmp_path, [HEADER] + GOOD_ROWS))
    save_netcdf(d, tmp_path / "d.nc")
    import xarray as xr

    ds = xr.load_dataset(tmp_path / "d.nc")
    ds["uncertainty"].values[2] = -1.0
    ds.to_netcdf(tmp_path / "bad_unc.nc")
    with pytest.raises(TankDataError) as e:
        load_netcdf(tmp_path / "bad_unc.nc")
    assert e.value.row == 3 and e.value.column == "uncertainty" and "row 3" in str(e.value)

    ds = xr.load_dataset(tmp_path / "d.nc")
    ds["quantity"].values[1] = "yaw"
    ds.to_netcdf(tmp_path / "bad_q.nc")
    with pytest.raises(TankDataError, match="row 2, column 'quantity'"):
        load_netcdf(tmp_path / "bad_q.nc")

    ds = xr.load_dataset(tmp_path / "d.nc").drop_vars("value")
    ds.to_netcdf(tmp_path / "bad_col.nc")
    with pytest.raises(TankDataError, match="missing column 'value'"):
        load_netcdf(tmp_path / "bad_col.nc")

    ds = xr.load_dataset(tmp_path / "d.nc")
    ds["omega"].values[0] = 50.0
    ds.to_netcdf(tmp_path / "bad_w.nc")
    with pytest.raises(TankDataError, match="row 1, column 'omega'.*outside"):
        load_netcdf(tmp_path / "bad_w.nc", omega_range=RANGE)


def test_bad_units_header(tmp_path):
    p = write(tmp_path, ["# units: omega=furlongs", HEADER] + GOOD_ROWS)
    with pytest.raises(TankDataError, match="'omega'.*furlongs"):
        load_csv(p)
    p = write(tmp_path, [HEADER.replace("phase", "phse")] + GOOD_ROWS)
    with pytest.raises(TankDataError, match="unknown column 'phse'"):
        load_csv(p)


def test_wavenumber_breaking_limit_and_experiments_are_jaxses_own(tmp_path):
    """The tank-data checks use jaxses.waves.wavenumber (exact at finite depth), jaxses.waves.breaking_steepness
    and jaxses.vessel.EXPERIMENTS: at h = 2.3 m an amplitude/steepness pair consistent with the finite-depth k
    loads while the deep-water k would reject it, a steepness above Miche's finite-depth limit (but below the
    deep-water one) is refused naming the column, and the experiment list is the vessel's."""
    import jax.numpy as jnp

    from calibration import tankdata
    from jaxses.vessel import EXPERIMENTS
    from jaxses.waves import breaking_steepness, wavenumber

    assert tankdata.EXPERIMENTS is EXPERIMENTS
    assert tankdata.MAX_STEEPNESS == float(breaking_steepness(math.inf))
    depth, omega, amp = 2.3, 1.2, 0.05
    k = float(wavenumber(jnp.asarray(omega), depth, 9.81))
    assert abs(k - omega**2 / 9.81) > 0.1 * k  # finite depth matters here
    head = "vessel,experiment,speed,omega,amplitude,steepness,quantity,value,uncertainty"
    ok = write(tmp_path, [head, f"DUTSES,free,1.0,{omega},{amp},{k * amp!r},heave,0.01,0.001"], "ok.csv")
    d = load_csv(ok, depth=depth)
    assert d.steepness[0] == k * amp
    with pytest.raises(TankDataError, match="disagree"):
        load_csv(ok)  # deep water: k = omega^2/g does not match the stated steepness
    # omega = 0.6 rad/s at h = 2.3 m: the limit 0.142 pi tanh(kh) is about half the deep-water one
    k2 = float(wavenumber(jnp.asarray(0.6), depth, 9.81))
    limit = float(breaking_steepness(k2, depth))
    steep = 0.5 * (limit + tankdata.MAX_STEEPNESS)
    bad = write(tmp_path, [head, f"DUTSES,free,1.0,0.6,,{steep},heave,0.01,0.001"], "bad.csv")
    load_csv(bad)  # below the deep-water limit
    with pytest.raises(TankDataError, match=f"breaking limit.*{limit:.3g}") as e:
        load_csv(bad, depth=depth)
    assert e.value.column == "steepness" and e.value.row == 1


def test_unit_factor_and_writers_leave_no_temporary_file(tmp_path):
    """tankdata.unit_factor is the one unit table lookup (the report's display units use it); a write that
    fails half way leaves the previous file and no temporary file (jaxses._files.atomic_file)."""
    import dataclasses

    from calibration.tankdata import unit_factor

    assert unit_factor("heave", "mm") == 1e-3 and unit_factor("pitch", "deg") == math.pi / 180.0
    with pytest.raises(ValueError, match="not allowed for heave"):
        unit_factor("heave", "furlong")
    d = load_csv(write(tmp_path, [HEADER] + GOOD_ROWS))
    target = tmp_path / "out.csv"
    save_csv(d, target)
    before = target.read_bytes()
    broken = dataclasses.replace(d, unit=np.array(["N", "parsec", "N"]))  # the second row fails mid-write
    for save, name in ((save_csv, "out.csv"), (save_netcdf, "out.nc")):
        with pytest.raises(ValueError, match="parsec"):
            save(broken, tmp_path / name)
    assert target.read_bytes() == before
    assert not [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
