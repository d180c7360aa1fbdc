"""A vessel's side hulls from a hull mesh file: the strip hydrostatics and the hull coefficients
(docs/design.md 3.5.1, "A vessel from a mesh"; the vessel file's ``[hulls] mesh``).

`HullMesh` holds what a vessel file says about its mesh. `mesh_stations` cuts the mesh at stations
(`jaxses.hydro.hull_stations`: waterline beam, section area, draft per station, z_B) for
`jaxses.vessel.Hulls`; `mesh_hull_coefficients` computes the added mass, damping and excitation at the
vessel's speed by the Rankine panel method over the encounter frequencies of the wave range
(`table_frequencies`), once: they are kept in a netCDF file beside the mesh (or in the user cache) keyed
by a hash of the mesh and of every setting (`jaxses.hydro.cached_solve`), and read back on every later
use. Checked by tests/test_vessel_mesh.py.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

# The free-surface grid at forward speed: that of the shipped HYDROSES table
# (jaxses/vessels/generate_hydroses_rankine.py GRID, whose docstring gives its convergence checks) less
# panels_per_wavelength, which the vessel file sets: 1.5 wavelengths and one beach wavelength, at least
# 0.5 L ahead and astern and 0.1 L beside the hulls, spacing growing by 1.3 from the hull's end stations.
FORWARD_SPEED_GRID = dict(n_wavelengths=1.5, beach_wavelengths=1.0, min_extent=0.5, lateral_extent=0.1,
                          growth=1.3)


@dataclasses.dataclass(frozen=True)
class HullMesh:
    """The hull mesh of a vessel file's [hulls] table (`jaxses.vessel_io`; docs/design.md 3.5.1).

    path: the mesh file (any format `jaxses.hydro.read_hull` reads), in the vessel's axes (x forward,
    y to port, z up, origin on the calm water above the CG) at the design reference position;
    half: True / False / None (the file holds the y >= 0 half of the vessel; None: decided from the
    mesh, `jaxses.hydro.hull_mesh`); demihull_y [m]: the file holds one demi-hull about its own centre
    plane, placed at y = +demihull_y and mirrored (None: the file holds the hulls in place);
    stations: number of strip stations; omega_min, omega_max [rad/s]: the wave frequencies (head seas)
    the hull table must cover; n_omega: table frequencies; panels_per_wavelength: free-surface grid;
    free_surface_subdivision: free-surface x intervals per station interval along the hulls (the grid's
    `hull_subdivision`; 1: the stations' own spacing, which panels_per_wavelength does not refine,
    docs/design.md 3.5).
    """

    path: str
    half: bool | None = None
    demihull_y: float | None = None
    stations: int = 41
    omega_min: float = 0.2
    omega_max: float = 1.4
    n_omega: int = 24
    panels_per_wavelength: float = 6.0
    free_surface_subdivision: int = 1

    def read(self):
        """The solver-ready `jaxses.hydro.Mesh` (`read_hull`; ValueError with what is wrong)."""
        from .hydro import read_hull

        return read_hull(self.path, half=self.half, demihull_y=self.demihull_y)


def default_wave_range(length: float, g: float = 9.81) -> tuple[float, float]:
    """The wave frequencies [rad/s] a hull table covers unless the vessel file says: deep-water waves
    from lambda = 10 L down to lambda = L/5, omega = sqrt(2 pi g / lambda) (HYDROSES, L = 153 m: 0.201 to
    1.419 rad/s, the paper's 0.2-1.4 rad/s). Tested in tests/test_vessel_mesh.py::test_table_frequencies."""
    return math.sqrt(2 * math.pi * g / (10.0 * length)), math.sqrt(2 * math.pi * g / (0.2 * length))


def table_frequencies(omega_min: float, omega_max: float, n: int, speed: float, depth: float = math.inf,
                      g: float = 9.81) -> np.ndarray:
    """Encounter frequencies [rad/s] of a hull table: n wave frequencies omega_j spaced evenly on
    [omega_min, omega_max], each met in head seas at speed U [m/s]: omega_e = omega + k(omega) U, k from
    omega^2 = g k tanh(k h) (docs/design.md 2). Every head-sea wave frequency in the range then has its
    encounter frequency inside the table. Tested in tests/test_vessel_mesh.py::test_table_frequencies."""
    from .hydro import wavenumber

    om = np.linspace(float(omega_min), float(omega_max), int(n))
    return np.array([w + wavenumber(float(w), depth, g) * speed for w in om])


def mesh_stations(spec: HullMesh, mesh=None) -> dict:
    """The strip stations of the mesh (`jaxses.hydro.hull_stations` with spec.stations): x, weights,
    waterline_beam, section_area, draft, z_buoyancy, volume, length, mesh_draft (SI units)."""
    from .hydro import hull_stations

    mesh = spec.read() if mesh is None else mesh
    return hull_stations(np.asarray(mesh.vertices), spec.stations)


def mesh_hull_coefficients(spec: HullMesh, speed: float, depth: float = math.inf, rho: float = 1025.0,
                           g: float = 9.81):
    """The hull coefficients of the mesh at ``speed`` [m/s] and ``depth`` [m], as a `jaxses.hydro.solve`
    Dataset (added_mass, radiation_damping, excitation_force, ... at the `table_frequencies` of the
    spec's wave range; head seas, and following seas too at U = 0; no cushion-pressure patch, as the
    shipped HYDROSES table), each frequency on free_surface_grid(speed = U, panels_per_wavelength,
    `FORWARD_SPEED_GRID` at U > 0, the grid builder's defaults at U = 0; hull_subdivision =
    free_surface_subdivision). Computed once and cached
    (`jaxses.hydro.cached_solve`). Returns (Dataset, cache file, whether it was read from the cache)."""
    from .hydro import cached_solve

    om = table_frequencies(spec.omega_min, spec.omega_max, spec.n_omega, speed, depth, g)
    grid = dict(panels_per_wavelength=float(spec.panels_per_wavelength))
    if speed > 0:
        grid.update(FORWARD_SPEED_GRID)
    if spec.free_surface_subdivision > 1:   # (absent at 1: the tables cached before the option keep their key)
        grid["hull_subdivision"] = int(spec.free_surface_subdivision)
    directions = ("head",) if speed > 0 else ("head", "following")
    return cached_solve(spec.path, om, speed=float(speed), depth=float(depth), half=spec.half,
                        demihull_y=spec.demihull_y, rho=float(rho), g=float(g), grid=grid,
                        wave_directions=directions)
