"""The command line: help, a small DUTSES run writing netCDF/CSV/PNG, clear errors, and option defaults
read from Settings()."""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

from jaxses.cli import main


def test_help_lists_every_command(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--help"])
    assert e.value.code == 0
    out = capsys.readouterr().out
    for cmd in ("raos", "linear", "equilibrium", "hydro", "calibrate"):
        assert cmd in out


def test_raos_help_explains_options(capsys):
    with pytest.raises(SystemExit):
        main(["raos", "--help"])
    out = capsys.readouterr().out
    for opt in ("--omega-min", "--steepness", "--amplitude", "--experiment", "--periods", "--out"):
        assert opt in out


def test_small_run_writes_table_and_plots(tmp_path):
    rc = main(["raos", "DUTSES", "--omega", "3.0", "5.0", "--amplitude", "0.01", "--periods", "2",
               "--transient-periods", "1", "--out", str(tmp_path), "--quiet"])
    assert rc == 0
    ds = xr.open_dataset(tmp_path / "dutses_raos.nc")
    assert ds["cushion_pressure_rao"].shape == (1, 2)
    assert ds["heave_force_rao"].attrs["units"] == "N/m"
    assert (ds["status"].values == "ok").all()
    assert (tmp_path / "dutses_raos.csv").read_text().startswith("amplitude")
    assert (tmp_path / "dutses_cushion_pressure_rao.png").stat().st_size > 1000
    assert not list(tmp_path.glob(".*.tmp"))


def test_bad_input_is_a_clear_error(capsys):
    rc = main(["raos", "DUTSES", "--omega", "-1", "--amplitude", "0.01", "--quiet"])
    assert rc == 2
    assert "omega" in capsys.readouterr().err
    rc = main(["equilibrium", "NO_SUCH_SHIP"])
    assert rc == 2
    assert "unknown vessel" in capsys.readouterr().err


def test_console_script_installed():
    """The installed `jaxses` entry point runs (its help, in a process of its own)."""
    script = shutil.which("jaxses") or str(Path(sys.executable).parent / "jaxses")
    out = subprocess.run([script, "--help"], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert "equilibrium" in out.stdout


def test_equilibrium_prints_the_steady_cushion_wave_it_holds(capsys):
    """`jaxses equilibrium DUTSES` (dynamic water): the balance, and the steady cushion wave that the
    equilibrium holds at the 2.3 m tank depth (docs/design.md 3.2.2): DUTSES's stern seal in its trough,
    a positive wave resistance, equal to p_c B_c (zeta_bow - zeta_stern) of the printed values."""
    assert main(["equilibrium", "DUTSES"]) == 0
    out = capsys.readouterr().out
    assert "steady cushion wave (dynamic water, 2.3 m deep water), in the equilibrium above" in out
    lines = {ln.split("=")[0].strip(): float(ln.split("=")[1].split()[0]) for ln in out.splitlines() if "=" in ln}
    assert lines["residual"] < 1e-10 and lines["converged"] == 1
    assert lines["wave_resistance"] > 0.0 and lines["zeta_stern_seal"] < 0.0
    from jaxses import load_vessel

    beam = float(load_vessel("DUTSES").cushion.beam)
    r = lines["p_c"] * beam * (lines["zeta_bow_seal"] - lines["zeta_stern_seal"])
    assert lines["wave_resistance"] == pytest.approx(r, rel=1e-4)


def test_defaults_come_from_settings():
    """Every `jaxses raos` option behind a Settings field defaults to Settings()'s value, except the
    overrides named in jaxses.cli.RAO_SETTINGS_OVERRIDES, which must differ from it (else the override is
    stale) and whose help must name the library's value. Parses argv only; runs nothing."""
    import dataclasses

    from jaxses import Settings
    from jaxses.cli import RAO_SETTINGS_OVERRIDES, SETTINGS_OPTIONS, build_parser

    args = build_parser().parse_args(["raos", "DUTSES"])
    library = Settings()
    fields = {f.name for f in dataclasses.fields(Settings)}
    assert set(SETTINGS_OPTIONS.values()) <= fields
    assert set(RAO_SETTINGS_OVERRIDES) <= set(SETTINGS_OPTIONS.values())
    for dest, field in SETTINGS_OPTIONS.items():
        want = RAO_SETTINGS_OVERRIDES.get(field, getattr(library, field))
        assert getattr(args, dest) == want, (dest, getattr(args, dest), want)
    for field, value in RAO_SETTINGS_OVERRIDES.items():
        assert value != getattr(library, field), f"{field}: the override equals Settings()'s value"
    # an option spelled like a Settings field but missing from SETTINGS_OPTIONS would bypass the check
    assert not (set(vars(args)) & fields) - set(SETTINGS_OPTIONS)
    sub = next(a for a in build_parser()._actions if a.dest == "command").choices["raos"]
    help_ = {a.dest: a.help for a in sub._actions}
    dest_of = {field: dest for dest, field in SETTINGS_OPTIONS.items()}
    for field in RAO_SETTINGS_OVERRIDES:
        assert f"Settings.{field} is {getattr(library, field)}" in help_[dest_of[field]]
