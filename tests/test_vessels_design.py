"""The shipped vessels' design (jaxses.vessels.design, docs/design.md 3.8): the files meet their design
targets in the solved calm-water equilibrium, with the seals above the steady cushion wave, and a variant
with rigid water is designed for the same targets."""

import jax
import pytest

from jaxses.equilibrium import equilibrium
from jaxses.vessel_io import load_vessel
from jaxses.vessels.design import DESIGNS, designed_variant


@pytest.mark.parametrize("name", list(DESIGNS))
def test_shipped_files_meet_their_design_targets(name):
    """The equilibrium of each shipped file gives its design targets (pressures, and the calm gaps measured
    from the steady cushion wave on which the seals ride) within 1e-6 relative: the files are the design
    script's output for the model as it is (a model change that moves them needs `python -m
    jaxses.vessels.design --write`)."""
    eq = jax.jit(equilibrium)(load_vessel(name))
    assert bool(eq.converged)
    for key, target in DESIGNS[name]["targets"].items():
        assert abs(float(getattr(eq, key)) / target - 1.0) < 1e-6, (name, key, float(getattr(eq, key)), target)


@pytest.mark.slow  # the design's Newton solve compiles its Jacobian (about 2-3 minutes on 2 cores)
def test_rigid_water_variant_is_designed_for_the_same_gaps():
    """DUTSES with rigid water: designed_variant meets the same targets, with the bag 0.1 m shorter and the
    fingers longer than the shipped design above the dynamic water's steady wave (its trough at the stern
    seal line is 40 mm, its crest at the bow 3 mm). The shipped lengths with rigid water put the bag in the
    water (no stern gap)."""
    from jaxses.vessel import get_parameter
    from jaxses.vessel_io import read_vessel_dict, vessel_from_dict

    rigid = designed_variant("DUTSES", "rigid")
    eq = jax.jit(equilibrium)(rigid)
    assert bool(eq.converged) and rigid.cushion.free_surface == "rigid"
    for key, target in DESIGNS["DUTSES"]["targets"].items():
        assert abs(float(getattr(eq, key)) / target - 1.0) < 1e-6, (key, float(getattr(eq, key)), target)
    shipped = load_vessel("DUTSES")
    d_bag = float(get_parameter(shipped, "stern_seal.length_aft")) - float(get_parameter(rigid, "stern_seal.length_aft"))
    d_bow = float(get_parameter(rigid, "bow_seal.length")) - float(get_parameter(shipped, "bow_seal.length"))
    assert 0.05 < d_bag < 0.2 and 0.0 < d_bow < 0.01, (d_bag, d_bow)
    d = read_vessel_dict("DUTSES")
    d["cushion"]["free_surface"] = "rigid"
    off_design = jax.jit(equilibrium)(vessel_from_dict(d))
    assert float(off_design.gap_stern) < 1e-2 * DESIGNS["DUTSES"]["targets"]["gap_stern"]
