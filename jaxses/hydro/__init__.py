"""Hydromechanics: 3-D Rankine panel method in the frequency domain (docs/design.md 3.5).

Public API: `Mesh` (`Mesh.from_panels`), the parametric shapes, `free_surface_grid`,
`solve`, and netCDF `save` / `load`.
"""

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
from ._solve import hydro_core as hydro_core
from ._solve import solve as solve
