"""A vessel whose side hulls are a mesh file (`[hulls] mesh`; jaxses.vessel_mesh, jaxses.hydro.hull_stations;
docs/design.md 3.5.1): the strip hydrostatics cut from the mesh, the hull coefficients computed once and
cached beside the mesh, the linear RAOs against the parametric Wigley vessel, and the errors."""

import copy
import os
import shutil
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxses.hydro as H
from jaxses.dynamics import make_forcing
from jaxses.equilibrium import equilibrium
from jaxses.linear import linear_diagnostics
from jaxses.vessel_io import (
    PARAMETRIC_HULL_KEYS,
    VesselFileError,
    load_vessel,
    read_vessel_dict,
    save_vessel_dict,
    vessel_from_dict,
)
from jaxses.vessel_mesh import default_wave_range, table_frequencies

L, B, T, Y = 153.0, 4.5, 1.2, 15.25          # the HYDROSES side hulls (jaxses/vessels/hydroses.toml)
# the coarse test table: wave frequencies 0.3..0.7 rad/s (5 of them), 4 free-surface panels per wavelength
COARSE = dict(omega_min=0.3, omega_max=0.7, n_omega=5, panels_per_wavelength=4.0)
OMEGA_RAO = np.array([0.3, 0.5, 0.7])        # [rad/s], nodes of the coarse table


def _mesh_toml(folder, mesh_name, *, hydro="mesh", free_surface="rigid", **hull_keys):
    """A copy of hydroses.toml whose hulls are the mesh `mesh_name` (in `folder`); returns its path."""
    d = read_vessel_dict("HYDROSES")
    d["cushion"].pop("hull_coupling")          # the shipped coupling table is the parametric hulls'
    for k in PARAMETRIC_HULL_KEYS:
        d["hulls"].pop(k, None)
    d["hulls"] = {"mesh": mesh_name, **hull_keys, **d["hulls"]}  # damping_scale stays
    d["vessel"]["hydro"] = hydro
    d["cushion"]["free_surface"] = free_surface
    path = os.path.join(folder, "vessel.toml")
    save_vessel_dict(d, path)
    return path


def _parametric():
    """The shipped HYDROSES vessel without hull table, rigid cushion water (hydrostatics only)."""
    d = read_vessel_dict("HYDROSES")
    d["vessel"]["hydro"] = "none"
    d["cushion"]["free_surface"] = "rigid"
    d["cushion"].pop("hull_coupling")
    return vessel_from_dict(d)


# ---------------------------------------------------------------------- sections and stations

def test_box_sections_are_exact():
    """A box L x B x T: every cut inside (also through the mesh's corners) has b = B, S = B T, int z dA =
    -B T^2/2, depth T, to rounding; outside, nothing."""
    m = H.barge(2.0, 1.0, 0.5, nx=4, ny=2, nz=2)
    s = H.hull_sections(np.asarray(m.vertices), [-0.75, -0.5, 0.0, 0.3, 0.99, 1.5])
    np.testing.assert_allclose(s["waterline_beam"], [1, 1, 1, 1, 1, 0], atol=1e-14)
    np.testing.assert_allclose(s["section_area"], [0.5, 0.5, 0.5, 0.5, 0.5, 0], atol=1e-14)
    np.testing.assert_allclose(s["moment_z"], [-0.125] * 5 + [0], atol=1e-14)
    np.testing.assert_allclose(s["depth"], [0.5] * 5 + [0], atol=1e-14)
    st = H.hull_stations(np.asarray(m.vertices), 8)
    assert st["volume"] == pytest.approx(1.0, rel=1e-13)
    assert st["z_buoyancy"] == pytest.approx(-0.25, rel=1e-13)
    assert st["x"][0] == pytest.approx(-0.875) and st["weights"].sum() == pytest.approx(2.0)


def test_wigley_mesh_hydrostatics_match_the_parametric_vessel(tmp_path):
    """The HYDROSES Wigley hulls as an OBJ file (60 cosine-spaced stations, 12 panels over the draft),
    read as a vessel (hydro = "none"): its strip hydrostatics against the Wigley formulas of the
    parametric vessel (b = b0 (1 - xi^2), S = 2 b T / 3, z_B = -3T/8) integrated exactly, and against the
    parametric vessel's own 41 trapezoid stations. Measured against the exact: section area within 0.22 %
    of its maximum at every station (the mesh's chords under the parabolic sections), waterline beam
    within 0.055 %; volume -0.19 %, waterplane area sum w b -0.016 %, its moment of inertia sum w b x^2
    +0.10 %, z_B -0.06 % (the parametric stations: -0.06 %, -0.06 %, -0.31 %, 0). Tolerances 0.3 % (vs
    exact) and 0.5 % (vs the parametric stations). The same vessel given as one demi-hull
    (hulls.demihull_y = 15.25 m) has the same stations to rounding."""
    H.catamaran(2 * Y, "wigley", length=L, beam=B, draft=T, nx=60, nz=12).write(str(tmp_path / "hulls.obj"))
    mv = load_vessel(_mesh_toml(str(tmp_path), "hulls.obj", hydro="none"))
    pv = _parametric()
    h, p = mv.hulls, pv.hulls
    xi = 2 * np.asarray(h.x) / L
    b = 2 * B * (1 - xi**2)
    assert np.max(np.abs(np.asarray(h.waterline_beam) - b)) / (2 * B) < 3e-3
    assert np.max(np.abs(np.asarray(h.section_area) - 2 * b * T / 3)) / (4 * B * T / 3) < 3e-3
    sums = (lambda q: q.volume, lambda q: jnp.sum(q.weights * q.waterline_beam),
            lambda q: jnp.sum(q.weights * q.waterline_beam * q.x**2), lambda q: q.z_buoyancy)
    exact = (2 * (4 / 9) * B * T * L, 2 * (2 / 3) * B * L, 2 * B * (4 / 15) * (L / 2) ** 3, -3 * T / 8)
    for f, e in zip(sums, exact):
        assert float(f(h)) == pytest.approx(e, rel=3e-3)
        assert float(f(h)) == pytest.approx(float(f(p)), rel=5e-3)
    assert float(h.x_buoyancy) == pytest.approx(0.0, abs=1e-9 * L)
    np.testing.assert_allclose(np.asarray(h.draft), T, rtol=1e-12)
    # one demi-hull about its own centre plane, placed by demihull_y
    H.wigley(L, B, T, nx=60, nz=12).write(str(tmp_path / "demihull.obj"))
    dv = load_vessel(_mesh_toml(str(tmp_path), "demihull.obj", hydro="none",
                                demihull_y={"value": Y, "unit": "m", "source": "test"}))
    for k in ("x", "weights", "waterline_beam", "section_area", "z_buoyancy"):
        np.testing.assert_allclose(np.asarray(getattr(dv.hulls, k)), np.asarray(getattr(h, k)), rtol=1e-12,
                                   atol=1e-12)


def test_table_frequencies():
    """Head-sea encounter frequencies omega + k U of evenly spaced wave frequencies; the default wave range
    lambda = 10 L .. L/5 (HYDROSES: 0.201..1.419 rad/s)."""
    lo, hi = default_wave_range(L)
    assert (lo, hi) == pytest.approx((0.20071, 1.41927), abs=1e-5)
    w = table_frequencies(0.3, 0.7, 5, 23.15)
    np.testing.assert_allclose(w, [0.3 + 0.09 * 23.15 / 9.81, 0.4 + 0.16 * 23.15 / 9.81, 0.5 + 0.25 * 23.15 / 9.81,
                                   0.6 + 0.36 * 23.15 / 9.81, 0.7 + 0.49 * 23.15 / 9.81], rtol=1e-14)
    np.testing.assert_allclose(table_frequencies(0.3, 0.7, 3, 0.0), [0.3, 0.5, 0.7])


# ---------------------------------------------------------------------- coefficients, cache, RAOs

# A short retardation kernel for the tests' vessels (the default, 790 s at 0.05 s with 40 exponentials,
# takes about 40 s to fit): the exact linear model uses the table's A, B, X at omega_e (A_inf, B_inf and
# C_inf cancel at damping_scale = 1), so its RAOs do not depend on the kernel.
KERNEL = dict(dt=0.2, t_max=200.0, order=10)


def _coarse_mesh(folder):
    """The HYDROSES Wigley hulls as a coarse OBJ mesh: 20 stations x 2 panels over the draft per side,
    160 panels (against the parametric formulas: waterplane area -0.3 %, volume -7 %: the chords under the
    parabolic sections)."""
    H.catamaran(2 * Y, "wigley", length=L, beam=B, draft=T, nx=20, nz=2).write(str(folder / "hulls.obj"))


def _fake_solve(table, calls=None):
    """A stand-in for jaxses.hydro's solve: `table`'s nearest frequency relabelled as the one asked
    for (no panel solve); appends each call's frequencies to `calls`."""
    def solve(mesh, omega, **kw):
        if calls is not None:
            calls.append(list(omega))
        j = [int(np.argmin(np.abs(table.omega.values - w))) for w in omega]
        return table.isel(omega=j).assign_coords(omega=np.asarray(omega, float))
    return solve


def _no_solve(*a, **k):
    raise AssertionError("a panel solve was started")


@pytest.fixture
def fake_vessel(tmp_path, monkeypatch, hydroses_rankine_table):
    """A folder with the coarse mesh and a vessel file naming it (`COARSE` table), with the panel solve
    replaced by rows of the shipped HYDROSES table (`_fake_solve`); returns (folder, vessel file, calls)."""
    _coarse_mesh(tmp_path)
    path = _mesh_toml(str(tmp_path), "hulls.obj", **COARSE)
    calls = []
    monkeypatch.setattr(H._solve, "solve", _fake_solve(hydroses_rankine_table, calls))
    monkeypatch.setenv("JAXSES_CACHE_DIR", str(tmp_path / "user_cache"))
    return tmp_path, path, calls


def test_cache_is_written_once_and_reused(fake_vessel, monkeypatch):
    """The first load solves the 5 table frequencies one at a time and writes hulls.hydro-<key>.nc beside
    the mesh (the radiation model fitted to it goes to the user cache's fitted/); a second load reads it (no
    solve, the same table); the same mesh elsewhere with the cache
    file beside it reads it too; a changed mesh (moved 1 cm forward) has another key, so a solve starts."""
    folder, path, calls = fake_vessel
    first = load_vessel(path, hydro_options=KERNEL)
    np.testing.assert_allclose([c[0] for c in calls], table_frequencies(0.3, 0.7, 5, 23.15), rtol=1e-12)
    cache = list(folder.glob("hulls.hydro-*.nc"))
    assert len(cache) == 1 and not (folder / "user_cache" / "hydro").exists()
    # the radiation model fitted to the table is kept in the user cache (jaxses._fitted_models)
    assert len(list((folder / "user_cache" / "fitted").glob("radiation-*.npz"))) == 1
    assert not list(folder.glob(".*.tmp"))                  # nothing half-written left behind
    monkeypatch.setattr(H._solve, "solve", _no_solve)
    again = load_vessel(path, hydro_options=KERNEL)
    np.testing.assert_array_equal(np.asarray(again.hulls.radiation.damping_table),
                                  np.asarray(first.hulls.radiation.damping_table))
    assert len(list(folder.glob("hulls.hydro-*.nc"))) == 1
    moved = folder / "moved"
    moved.mkdir()
    for f in folder.glob("hulls*"):
        shutil.copy(f, moved / f.name)
    shutil.copy(path, moved / "vessel.toml")
    load_vessel(moved / "vessel.toml", hydro_options=KERNEL)     # the copied cache file is found
    m = H.read_hull(str(folder / "hulls.obj"))
    H.Mesh(m.vertices + jnp.array([0.01, 0.0, 0.0])).write(str(moved / "hulls.obj"))
    with pytest.raises(AssertionError, match="a panel solve was started"):
        load_vessel(moved / "vessel.toml", hydro_options=KERNEL)
    d = read_vessel_dict(path)                                  # a changed setting: another key too
    d["hulls"]["n_omega"] = 6
    save_vessel_dict(d, path)
    with pytest.raises(AssertionError, match="a panel solve was started"):
        load_vessel(path, hydro_options=KERNEL)


def test_free_surface_subdivision_reaches_the_table_grids(fake_vessel, monkeypatch, hydroses_rankine_table):
    """hulls.free_surface_subdivision = 2 (docs/design.md 3.5): each table frequency's free-surface grid
    splits the station intervals along the hulls in two (21 stations: 41 x nodes there instead of 21), and
    the table gets another cache key (a second file); without the key the grids are the stations' own."""
    folder, path, calls = fake_vessel
    grids = []
    fake = _fake_solve(hydroses_rankine_table, calls)

    def solve(mesh, omega, **kw):
        grids.append(kw["free_surface"])
        return fake(mesh, omega, **kw)

    monkeypatch.setattr(H._solve, "solve", solve)
    load_vessel(path, hydro_options=KERNEL)
    d = read_vessel_dict(path)
    d["hulls"]["free_surface_subdivision"] = 2
    save_vessel_dict(d, path)
    load_vessel(path, hydro_options=KERNEL)
    assert len(grids) == 10 and len(list(folder.glob("hulls.hydro-*.nc"))) == 2

    def along_hull(fs):
        x = np.unique(np.round(np.asarray(fs.vertices)[:, :, 0], 9))
        return int(np.sum(np.abs(x) <= L / 2 + 1e-6))

    assert [along_hull(g) for g in grids] == [21] * 5 + [41] * 5


def test_read_only_mesh_folder_uses_the_user_cache(fake_vessel, monkeypatch):
    """Where the mesh's folder cannot be written the table goes to $JAXSES_CACHE_DIR/hydro/ (os.access
    patched: the tests run as root, for whom a read-only folder is writable), and is found there next time."""
    folder, path, calls = fake_vessel
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda p, *a, **k: (False if os.path.abspath(p) == str(folder)
                                                           else real_access(p, *a, **k)))
    load_vessel(path, hydro_options=KERNEL)
    assert len(calls) == 5 and not list(folder.glob("*.nc"))
    assert len(list((folder / "user_cache" / "hydro").glob("hulls.hydro-*.nc"))) == 1
    monkeypatch.setattr(H._solve, "solve", _no_solve)
    load_vessel(path, hydro_options=KERNEL)


def test_cli_precomputes_a_vessel_table(fake_vessel, tmp_path, capsys, monkeypatch):
    """`jaxses hydro VESSEL.toml` computes the vessel's table and caches it beside the mesh, a second run
    reads it; both write DIR/hydro.nc. A parametric vessel file is refused with a sentence."""
    from jaxses.hydro.cli import main

    folder, path, calls = fake_vessel
    assert main([str(path), "--out", str(tmp_path / "o")]) == 0
    assert "cached the coefficients in" in capsys.readouterr().out and len(calls) == 5
    monkeypatch.setattr(H._solve, "solve", _no_solve)
    assert main([str(path), "--out", str(tmp_path / "o")]) == 0
    out = capsys.readouterr().out
    assert "read the cached coefficients" in out and "hulls.hydro-" in out
    assert H.load(str(tmp_path / "o" / "hydro.nc")).sizes["omega"] == 5
    load_vessel(path, hydro_options=KERNEL)                     # the vessel reads what the CLI wrote
    param = tmp_path / "p.toml"
    save_vessel_dict(read_vessel_dict("HYDROSES"), param)
    assert main([str(param)]) == 2
    assert "only a vessel naming a hull mesh" in capsys.readouterr().out


@jax.jit
def _linear_raos(vessel, omega):
    """|eta3|/A, |eta5|/(kA), |p_c|/(rho g A) of the exact linear model at the wave frequencies omega [rad/s]
    (one compile serves vessels of the same shapes)."""
    eq = equilibrium(vessel)

    def one(w):
        fo = make_forcing(vessel, w, 1.0, bag_guess=eq.bag_solution)
        d = linear_diagnostics(vessel, fo, eq, radiation="exact")[1]
        rho_g = vessel.environment.rho_water * vessel.environment.g
        return jnp.stack([jnp.abs(d.eta[0]), jnp.abs(d.eta[1]) / fo.wave.k, jnp.abs(d.p[0]) / rho_g])

    return jax.vmap(one)(omega)


@pytest.mark.slow
def test_mesh_vessel_raos_match_the_parametric_vessel(tmp_path):
    """The coarse mesh vessel (`_coarse_mesh`, the `COARSE` table solved by the panel method) against the
    parametric Wigley vessel given the same hull table (its vessel.hydro naming the mesh's cache file):
    linear RAOs (heave, pitch, cushion pressure; rigid cushion water) at 0.3, 0.5, 0.7 rad/s; the
    difference is the strip hydrostatics cut from the coarse mesh. Tolerance 2 %. Measured: heave within
    0.32 %, pitch 0.11 %, cushion pressure 1.17 % (at 0.3 rad/s, where it is smallest; 12 stations per
    hull gave 3.5 % there, their waterplane area 1 % short). Slow: 140 s on 2 shared cores (the first
    load with the 5 panel solves 74 s, the linear model's compile 51 s)."""
    _coarse_mesh(tmp_path)
    path = _mesh_toml(str(tmp_path), "hulls.obj", **COARSE)
    t0 = time.time()
    mv = load_vessel(path, hydro_options=KERNEL)
    t1 = time.time()
    cache = list(tmp_path.glob("hulls.hydro-*.nc"))
    assert len(cache) == 1
    shipped = read_vessel_dict("HYDROSES")
    cushion = {k: x for k, x in shipped["cushion"].items() if k != "hull_coupling"}
    pv = vessel_from_dict({**shipped, "vessel": {**shipped["vessel"], "hydro": str(cache[0])},
                           "cushion": {**cushion, "free_surface": "rigid"}}, hydro_options=KERNEL)
    a = np.asarray(_linear_raos(pv, jnp.asarray(OMEGA_RAO)))
    b = np.asarray(_linear_raos(mv, jnp.asarray(OMEGA_RAO)))
    rel = b / a - 1
    print(f"load with the panel solve {t1 - t0:.0f} s, RAOs {time.time() - t1:.0f} s; parametric (rows: omega;"
          f" heave, pitch, p_c):\n{a}\nmesh / parametric - 1:\n{rel}")
    assert np.max(np.abs(rel)) < 0.02


# ---------------------------------------------------------------------- errors

@pytest.fixture(scope="module")
def box_folder(tmp_path_factory):
    """A folder with a small catamaran mesh (two boxes), a submerged box and a non-mesh file."""
    f = tmp_path_factory.mktemp("bad")
    H.catamaran(30.5, "barge", length=L, beam=B, draft=T, nx=4, ny=2, nz=1).write(str(f / "cat.obj"))
    v = np.asarray(H.barge(10.0, 4.0, 1.0, nx=1, ny=2, nz=1).vertices)
    lid = np.array([[[-5, y0, 0], [5, y0, 0], [5, y1, 0], [-5, y1, 0]] for y0, y1 in ((-2, 0), (0, 2))], float)
    v = np.concatenate([v, lid]) - np.array([0.0, 0.0, 2.0])       # a closed box 1 m under the surface
    H.Mesh(v).write(str(f / "submerged.obj"))
    (f / "garbage.obj").write_text("this is no mesh\n")
    return f


@pytest.mark.parametrize("hull_keys, match", [
    (dict(mesh="nowhere.obj"), r"hulls\.mesh = 'nowhere\.obj' \(.*nowhere\.obj\).*not found"),
    (dict(mesh="garbage.obj"), r"hulls\.mesh = 'garbage\.obj'.*garbage\.obj"),
    (dict(mesh="submerged.obj"), r"hulls\.mesh = 'submerged\.obj'.*no waterline"),
    (dict(mesh="cat.obj", half=True), r"hulls\.half = true.*reaches y = .* < 0"),
    (dict(mesh="cat.obj", half="yes"), r"hulls\.half must be true or false"),
    (dict(mesh="cat.obj", demihull_y=1.0), r"hulls\.demihull_y = 1 m.*must exceed"),
    (dict(mesh="cat.obj", demihull_y=20.0, half=False), r"hulls\.half and hulls\.demihull_y cannot both"),
    (dict(mesh="cat.obj", n_omega=3), r"hulls\.n_omega must be an integer in \[5, 1000\]"),
    (dict(mesh="cat.obj", free_surface_subdivision=0),
     r"hulls\.free_surface_subdivision must be an integer in \[1, 16\]"),
    (dict(mesh="cat.obj", free_surface_subdivision=2.5), r"hulls\.free_surface_subdivision must be an integer"),
    (dict(mesh="cat.obj", omega_min=1.0, omega_max=0.5), r"hulls\.omega_min \(1 rad/s\) must be below"),
    (dict(mesh="cat.obj", omega_max=-1.0), r"hulls\.omega_max = -1\.0 is outside the allowed range"),
    (dict(mesh="cat.obj", panels_per_wavelength=1.0), r"hulls\.panels_per_wavelength = 1\.0 is outside"),
    (dict(mesh="cat.obj", stations=1), r"hulls\.stations must be an integer in \[3, 10000\]"),
    (dict(mesh=3), r"hulls\.mesh must be a file name"),
])
def test_bad_mesh_inputs_name_the_field(box_folder, hull_keys, match):
    keys = dict(hull_keys)
    with pytest.raises(VesselFileError, match=match):
        load_vessel(_mesh_toml(str(box_folder), keys.pop("mesh"), hydro="none", **keys))


def test_parametric_and_mesh_keys_do_not_mix(box_folder):
    d = read_vessel_dict("HYDROSES")
    d["hulls"]["mesh"] = "cat.obj"
    with pytest.raises(VesselFileError, match=r"hulls\.type cannot be given with hulls\.mesh"):
        vessel_from_dict(d, base_dir=box_folder)
    d = read_vessel_dict("HYDROSES")
    d["hulls"]["omega_min"] = 0.3
    with pytest.raises(VesselFileError, match=r"hulls\.omega_min is a setting of a hull mesh"):
        vessel_from_dict(d)
    d = read_vessel_dict("HYDROSES")
    d["vessel"]["hydro"] = "mesh"
    with pytest.raises(VesselFileError, match=r"vessel\.hydro = 'mesh' needs a hull mesh"):
        vessel_from_dict(d)
    d = copy.deepcopy(read_vessel_dict("HYDROSES"))
    d["environment"]["depth"] = {"value": 1.0, "unit": "m", "source": "test"}
    for k in PARAMETRIC_HULL_KEYS:
        d["hulls"].pop(k, None)
    d["hulls"]["mesh"] = "cat.obj"
    d["vessel"]["hydro"] = "none"
    with pytest.raises(VesselFileError, match=r"environment\.depth = 1\.0 m must exceed hulls\.draft = 1\.2 m"):
        vessel_from_dict(d, base_dir=box_folder)
