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
