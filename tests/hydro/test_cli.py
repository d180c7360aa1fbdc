"""`jaxses hydro` command (jaxses.hydro.cli.main)."""

import numpy as np

import jaxses.hydro as H
from jaxses.hydro.cli import main


def test_cli_writes_dataset_and_plots(tmp_path):
    out = tmp_path / "o"
    rc = main(["--shape", "hemisphere", "--omega-min", "3", "--omega-max", "3", "--n-omega", "1",
               "--panels-per-wavelength", "5", "--out", str(out)])
    assert rc == 0
    for f in ("hydro.nc", "added_mass.png", "damping.png", "excitation.png"):
        assert (out / f).exists()
    ds = H.load(str(out / "hydro.nc"))
    assert np.iscomplexobj(ds.excitation_force.values)
    assert float(ds.added_mass.sel(radiating_dof="heave", influenced_dof="heave")[0]) > 0


def test_cli_bad_input(tmp_path, capsys):
    assert main(["no_such_mesh.stl", "--out", str(tmp_path)]) == 2
    assert main(["--shape", "barge", "--omega-min", "-1", "--omega-max", "1", "--n-omega", "2",
                 "--out", str(tmp_path)]) == 2
    assert "omega" in capsys.readouterr().out
