"""Hydromechanics: 3-D Rankine panel method in the frequency domain (docs/design.md 3.5).

Public API: `Mesh` (`Mesh.from_panels`), the parametric shapes, a user's mesh (`hull_mesh`,
`read_hull`, `read_panels`), its waterline (`clip_at_waterline`, `waterline_loops`,
`waterplane_from_waterline`), its strip hydrostatics (`hull_sections`, `hull_stations`),
`free_surface_grid`, `solve`, `cached_solve` (a mesh file's coefficients cached beside it), and
netCDF `save` / `load`.
"""

from ._cache import cached_solve as cached_solve
from ._freesurface import FreeSurface as FreeSurface
from ._freesurface import free_surface_grid as free_surface_grid
from ._freesurface import wavenumber_np as wavenumber
from ._io import load as load
from ._io import save as save
from ._mesh import Mesh as Mesh
from ._mesh import barge as barge
from ._mesh import catamaran as catamaran
from ._mesh import hemisphere as hemisphere
from ._mesh import wigley as wigley
from ._meshfile import hull_mesh as hull_mesh
from ._meshfile import read_gdf as read_gdf
from ._meshfile import read_hull as read_hull
from ._meshfile import read_panels as read_panels
from ._sections import hull_sections as hull_sections
from ._sections import hull_stations as hull_stations
from ._solve import hydro_core as hydro_core
from ._solve import solve as solve
from ._waterline import Waterline as Waterline
from ._waterline import clip_at_waterline as clip_at_waterline
from ._waterline import waterline_loops as waterline_loops
from ._waterline import waterplane_from_waterline as waterplane_from_waterline
