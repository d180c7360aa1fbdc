"""The shipped HYDROSES forward-speed hull table (jaxses/vessels/hydroses_hulls_rankine.nc, made by
jaxses/vessels/generate_hydroses_rankine.py with the jaxses Rankine panel method): consistency relations
that a wrong table would break."""

import json
from pathlib import Path

import numpy as np
import pytest

import jaxses
import jaxses.hydro as H
from jaxses import hydro_data
from jaxses.vessel_io import read_vessel_dict
from jaxses.vessels import generate_hydroses_rankine as gen

VESSELS = Path(jaxses.__file__).parent / "vessels"


@pytest.fixture(scope="module")
def table(hydroses_rankine_table):
    return hydroses_rankine_table


def test_table_is_the_vessels_and_covers_its_waves(table):
    d = read_vessel_dict("HYDROSES")
    assert d["vessel"]["hydro"] == "hydroses_hulls_rankine.nc"
    assert table.attrs["forward_speed"] == pytest.approx(d["vessel"]["speed"]["value"])
    # the CLI's HYDROSES range, omega = 0.2..1.4 rad/s in head seas, in encounter frequency
    U, g = table.attrs["forward_speed"], table.attrs["g"]
    we = np.array([0.2, 1.4]) + np.array([0.2, 1.4]) ** 2 * U / g
    assert table.omega.values[0] <= we[0] and table.omega.values[-1] >= we[1]
    np.testing.assert_allclose(table.omega.values, gen.OMEGA)


def test_timman_newman_relations(table):
    """Fore-aft symmetric hulls: A35(U) = -A53(U), B35(U) = -B53(U) (Timman & Newman 1962), which the
    Tuck-form forces satisfy to the discretisation error. Measured: 0.31 % (A), 0.75 % (B) of the largest
    cross-coupling."""
    A, B = table.added_mass.values, table.radiation_damping.values
    eA = np.max(np.abs(A[:, 0, 1] + A[:, 1, 0])) / np.max(np.abs(A[:, 0, 1]))
    eB = np.max(np.abs(B[:, 0, 1] + B[:, 1, 0])) / np.max(np.abs(B[:, 0, 1]))
    print(f"Timman-Newman: max|A35 + A53| / max|A35| = {eA:.3g}, B: {eB:.3g}")
    assert eA < 0.01 and eB < 0.02


def test_grid_checks_stored_in_the_file(table):
    checks = json.loads(table.attrs["grid_check"])
    assert len(checks) == len(gen.CHECKS)
    worst = max(max(c["relative_change"].values()) for c in checks)
    print("grid checks:", checks)
    assert worst < 0.03


def _panels_per_trailing_wave(omega_e, sub, gap):
    return gen.trailing_wavelength(omega_e) * sub / gap


def test_free_surface_split_along_the_hulls(table):
    """Each frequency's free surface splits the hull station intervals into the stored
    free_surface_subdivision (gen.hull_subdivision): the fewest parts with >= gen.PANELS_PER_TRAILING_WAVE
    panels per trailing wavelength where the stations are farthest apart, within gen.MAX_PANELS free-surface
    panels; the stored panels per trailing wave are that spacing's. Where a frequency gets fewer (the
    panel cap: omega_e >= 3.6 rad/s), the slow test below checks the cap is why."""
    mesh = gen.hydroses_hulls()
    gap = gen.largest_station_gap(mesh)
    subs, ppw = table.attrs["free_surface_subdivision"], table.attrs["panels_per_trailing_wave"]
    n_fs = table.attrs["free_surface_panels"]
    assert len(subs) == len(ppw) == len(n_fs) == table.sizes["omega"]
    capped = []
    for w, s, p, n in zip(table.omega.values, subs, ppw, n_fs):
        assert p == pytest.approx(_panels_per_trailing_wave(w, s, gap), abs=0.01)
        assert 1 <= s and n <= gen.MAX_PANELS
        assert s == 1 or _panels_per_trailing_wave(w, s - 1, gap) < gen.PANELS_PER_TRAILING_WAVE  # the fewest
        if p < gen.PANELS_PER_TRAILING_WAVE:
            capped.append(float(w))
    print("capped by the panel budget at omega_e =", capped)
    assert min(capped) > 3.4          # the paper's HYDROSES range (omega_e <= 3.0 rad/s) gets the full split


@pytest.mark.slow
def test_free_surface_split_is_capped_by_the_panel_budget(table):
    """Where a frequency has fewer than gen.PANELS_PER_TRAILING_WAVE panels per trailing wave, one more part
    would exceed gen.MAX_PANELS free-surface panels (building the grids: about 30 s)."""
    mesh = gen.hydroses_hulls()
    for w, s, p in zip(table.omega.values, table.attrs["free_surface_subdivision"],
                       table.attrs["panels_per_trailing_wave"]):
        if p < gen.PANELS_PER_TRAILING_WAVE:
            fs = H.free_surface_grid(mesh, float(w), speed=gen.SPEED, hull_subdivision=int(s) + 1, **gen.GRID)
            assert fs.n_panels > gen.MAX_PANELS, (w, s, fs.n_panels)


@pytest.fixture(scope="module")
def model(hydroses_rankine_model):
    return hydroses_rankine_model      # built with the self-checks (A, B, state-space fit) as errors


def test_radiation_model_reproduces_the_table(table, model):
    """K(t) from B(w) with B_inf = B(w_max), A_inf and the forward-speed restoring C_inf fitted: A and B are
    reproduced within the model's 5 % self-checks (no warning; A as w^2 A against the largest radiation
    impedance), and C55_inf is the destabilising Munk-type
    moment of slender-body theory, of the order of -U^2 A33(w -> 0) (Salvesen, Tuck & Faltinsen 1970).
    Measured C55 / (-U^2 A33(w_min)) = 1.36. The bound is a factor of 2 because the reference is an
    order-of-magnitude estimate (strip theory's C55 also holds the pitch-heave cross terms and the table's
    lowest frequency is not w -> 0), not a value the panel method should reproduce."""
    C = np.asarray(model.C_inf)
    U = table.attrs["forward_speed"]
    munk = -U**2 * float(table.added_mass.values[0, 0, 0])
    print("C_inf =", C, " -U^2 A33(w_min) =", munk)   # measured: C55 = -3.28e9 N m/rad, -U^2 A33 = -2.42e9
    assert C[1, 1] < 0 and 0.5 < C[1, 1] / munk < 2.0
    assert abs(C[0, 1] + C[1, 0]) < 0.05 * abs(C[0, 1])      # antisymmetric, as A35 and A53


@pytest.mark.slow
def test_zero_speed_limit_joins_capytaine():
    """The same hulls at U = 0, omega = 1 rad/s (kL = 15.6): the jaxses panel method on the table's hull mesh
    agrees with the shipped zero-speed Capytaine stand-in (hydroses_hulls.nc, 720 panels per hull side):
    A within 3 %, B within 3 % of its largest value over the table. omega = 1 rad/s is a near-cancellation
    minimum of B33 (1 % of its peak), where the relative difference is larger. Measured: A33 +1.5 %,
    A55 +0.4 %, B33 +5.4 % (0.02 % of max B33), B55 -3.0 % (0.09 % of max B55)."""
    full = hydro_data.load_hydro_dataset(VESSELS / "hydroses_hulls.nc")
    cap = full.sel(omega=1.0)
    mesh = gen.hydroses_hulls()
    fs = H.free_surface_grid(mesh, 1.0, panels_per_wavelength=6, n_wavelengths=1.5, beach_wavelengths=1.0,
                             min_extent=0.5)
    ds = H.solve(mesh, [1.0], free_surface=fs, wave_directions=("head",))
    for i in range(2):
        a, b = float(ds.added_mass.values[0, i, i]), float(cap.added_mass.values[i, i])
        print("A", i, a, b, a / b - 1)
        assert abs(a / b - 1) < 0.03
        a, b = float(ds.radiation_damping.values[0, i, i]), float(cap.radiation_damping.values[i, i])
        bmax = float(np.max(np.abs(full.radiation_damping.values[:, i, i])))
        print("B", i, a, b, a / b - 1, (a - b) / bmax)
        assert abs(a - b) < 0.03 * bmax

