"""Hydromechanics: 3-D Rankine panel method in the frequency domain (docs/design.md 3.5).

Public API: `Mesh` (`Mesh.from_panels`), the parametric shapes, a user's mesh (`hull_mesh`,
`read_hull`, `read_panels`), its waterline (`clip_at_waterline`, `waterline_loops`,
`waterplane_from_waterline`), its strip hydrostatics (`hull_sections`, `hull_stations`),
`free_surface_grid`, `solve`, `cached_solve` (a mesh file's coefficients cached beside it), and
netCDF `save` / `load`.
"""

from ._cache import cached_solve as cached_solve
from ._freesurface import (
    FreeSurface as FreeSurface,
    free_surface_grid as free_surface_grid,
    wavenumber_np as wavenumber,  # noqa: F401  a public name under another name (ruff counts only `x as x`)
)
from ._io import load as load, save as save
from ._mesh import Mesh as Mesh, barge as barge, catamaran as catamaran, hemisphere as hemisphere, wigley as wigley
from ._meshfile import hull_mesh as hull_mesh, read_gdf as read_gdf, read_hull as read_hull, read_panels as read_panels
from ._sections import hull_sections as hull_sections, hull_stations as hull_stations
from ._solve import hydro_core as hydro_core, solve as solve
from ._waterline import (
    Waterline as Waterline,
    clip_at_waterline as clip_at_waterline,
    waterline_loops as waterline_loops,
    waterplane_from_waterline as waterplane_from_waterline,
)
