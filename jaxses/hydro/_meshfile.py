"""A user's hull mesh into the panel method: reading, cutting, mirroring, orienting, checking
(docs/design.md 3.5.1).

`hull_mesh` turns any (n, 4, 3) panel array [m] into a hull `Mesh` the solver takes: cut at
z = 0 (`clip_at_waterline`), one half of a symmetric hull mirrored about y = 0, normals
pointing into the body flipped (with a note on the "jaxses.hydro" logger, level INFO),
and checked (`validate_hull`, `waterline_loops`): an open, degenerate or non-manifold mesh is
refused with an error saying where. `read_hull` reads a mesh file first: every format
meshio reads (STL, OBJ, VTK/VTU, PLY, OFF, Gmsh MSH, ...; triangles and quads) and the
WAMIT/Nemoh GDF panel format.
"""

from __future__ import annotations

import logging
import os

import numpy as np

from ._mesh import Mesh, validate_hull
from ._waterline import boundary_edges, clip_at_waterline, mesh_tolerance, waterline_loops

log = logging.getLogger("jaxses.hydro")


def _fmt(p) -> str:
    """Coordinates for an error message, rounded to 1e-9 m (tests/test_hydro_meshfile.py, the error tests)."""
    return "(" + ", ".join(f"{round(float(c), 9) + 0.0:.6g}" for c in p) + ")"


def mirrored_panels(v: np.ndarray, axis: int = 1) -> np.ndarray:
    """Panels (n, 4, 3) [m] reflected in the plane coordinate ``axis`` = 0 (1: y = 0,
    0: x = 0), corner order reversed so that the normals still point out of the body
    (tests/test_hydro_meshfile.py: half hulls, GDF)."""
    s = np.ones(3)
    s[axis] = -1.0
    return (v * s)[:, ::-1, :]


def hull_mesh(vertices, *, half: bool | None = None, tol: float | None = None) -> Mesh:
    """A hull `Mesh` for `jaxses.hydro.solve` from panels (n, 4, 3) [m] (corners
    counter-clockwise seen from the water, a triangle repeating its last corner).

    Steps: (1) NaN/infinite corners and zero-area panels are refused (panel index and
    centroid named); (2) the mesh is cut at z = 0 (`clip_at_waterline`: parts above water
    dropped, panels crossing z = 0 clipped; a note says how many); (3) ``half`` = True mirrors the mesh about
    y = 0 (one half of a symmetric hull, e.g. one demi-hull of a catamaran); None mirrors
    when the mesh lies in y >= 0 and is open along y = 0 only (the usual half-hull file); panels
    lying in the plane y = 0 are dropped before mirroring; (4) a mesh whose normals all point
    into the body (negative enclosed volume sum z n_z dS) is flipped, with a note (logger
    "jaxses.hydro", INFO); inconsistent orientation between neighbours is refused
    (`validate_hull`); (5) the waterline is found and checked (`waterline_loops`: an open
    mesh, non-manifold edges, a waterline that branches, crosses itself or another).
    Tolerance ``tol`` [m] default `mesh_tolerance`. Raises ValueError with what and where.
    Tested in tests/test_hydro_meshfile.py.
    """
    v = np.array(vertices, dtype=float)
    if v.ndim != 3 or v.shape[1:] != (4, 3):
        raise ValueError(f"vertices must have shape (n, 4, 3) (panels x corners x xyz); got {v.shape}")
    if v.shape[0] == 0:
        raise ValueError("the mesh has no panels")
    bad = np.nonzero(~np.all(np.isfinite(v), axis=(1, 2)))[0]
    if bad.size:
        raise ValueError(f"panel {bad[0]}: NaN or infinite corner coordinates ({bad.size} panel(s))")
    if tol is None:
        tol = mesh_tolerance(v)
    area = 0.5 * np.linalg.norm(np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1]), axis=-1)
    bad = np.nonzero(area <= tol**2)[0]
    if bad.size:
        raise ValueError(f"panel {bad[0]} (centroid {_fmt(v[bad[0]].mean(axis=0))} m): zero area, its corners"
                         f" are degenerate (coincident or collinear); {bad.size} such panel(s)")
    n_in = v.shape[0]
    v, origin = clip_at_waterline(v, tol)
    kept = np.unique(origin)
    cut = int(np.count_nonzero(np.bincount(origin, minlength=n_in) > 1)) if origin.size else 0
    if kept.size < n_in or v.shape[0] != kept.size:
        log.info(f"cut at z = 0: {n_in - kept.size} panel(s) at or above the waterline dropped, panels crossing"
                 f" it clipped ({v.shape[0]} panels below, {cut} of them split in two)")
    if v.shape[0] == 0:
        raise ValueError("no part of the mesh lies below the free surface z = 0 (is z up, with the origin on"
                         " the calm-water plane?)")
    if half is None:
        half = _is_open_half(v, tol)
        if half:
            log.info("the mesh lies in y >= 0 and is open along y = 0: taken as one half of a symmetric hull"
                     " and mirrored about y = 0")
    if half:
        if np.any(v[:, :, 1] < -tol):
            k = int(np.nonzero(np.any(v[:, :, 1] < -tol, axis=1))[0][0])
            raise ValueError(f"half=True (one half of a symmetric hull) but panel {k} reaches y ="
                             f" {v[k, :, 1].min():.6g} m < 0; give the half in y >= 0")
        v[:, :, 1][np.abs(v[:, :, 1]) <= tol] = 0.0
        flat = np.all(v[:, :, 1] == 0.0, axis=1)
        if np.any(flat):
            log.info(f"dropped {int(flat.sum())} panel(s) lying in the plane y = 0 before mirroring")
            v = v[~flat]
        v = np.concatenate([v, mirrored_panels(v, 1)], axis=0)
    nrm = np.cross(v[:, 2] - v[:, 0], v[:, 3] - v[:, 1])
    vol = float(np.sum(v.mean(axis=1)[:, 2] * nrm[:, 2] * 0.5))
    try:
        validate_hull(v)
    except ValueError as e:
        if vol < 0 and "negative volume" in str(e):
            log.info(f"the mesh's normals point into the body (enclosed volume {vol:.6g} m^3 < 0):"
                     " flipped all panels")
            v = v[:, ::-1, :].copy()
            validate_hull(v)
        else:
            raise
    waterline_loops(v, tol)
    return Mesh.from_panels(v)


def _is_open_half(v, tol) -> bool:
    """Whether a mesh in y >= 0 has boundary edges below the waterline, all on y = 0
    (tests/test_hydro_meshfile.py::test_half_hull_open_along_centreplane_is_mirrored)."""
    if np.any(v[:, :, 1] < -tol):
        return False
    edges, _, pts, _, _ = boundary_edges(v, tol)
    p, q = pts[edges[:, 0]], pts[edges[:, 1]]
    below = ~((np.abs(p[:, 2]) <= tol) & (np.abs(q[:, 2]) <= tol))
    if not np.any(below):
        return False
    return bool(np.all((np.abs(p[below, 1]) <= tol) & (np.abs(q[below, 1]) <= tol)))


def read_gdf(path: str) -> tuple[np.ndarray, int, int]:
    """Panels (n, 4, 3) [m] of a WAMIT/Nemoh GDF file and its symmetry flags (ISX, ISY).

    Format (WAMIT User Manual, section 6.1): a title line; ULEN GRAV; ISX ISY (1: the file
    holds the half x >= 0, resp. y >= 0, of a body symmetric about x = 0, resp. y = 0); NPAN;
    then 12 numbers per panel, the four corners' x y z, counter-clockwise seen from the
    water (triangles repeat a corner). Tested in tests/test_hydro_meshfile.py (against
    Capytaine's reader).
    """
    with open(path) as f:
        lines = f.read().splitlines()
    try:
        isx, isy = (int(float(t)) for t in lines[2].split()[:2])
        npan = int(float(lines[3].split()[0]))
        nums = np.array(" ".join(lines[4:]).split(), dtype=float)
    except (IndexError, ValueError) as e:
        raise ValueError(f"{path}: not a GDF file (title, ULEN GRAV, ISX ISY, NPAN, then 12 numbers per"
                         f" panel): {e}") from None
    if nums.size < 12 * npan:
        raise ValueError(f"{path}: NPAN = {npan} panels need {12 * npan} coordinates, the file has {nums.size}")
    return nums[:12 * npan].reshape(npan, 4, 3), isx, isy


def panels_from_meshio(m) -> np.ndarray:
    """Panels (n, 4, 3) [m] of a meshio.Mesh's triangle and quad cells (a triangle repeats
    its last corner); points and line cells are ignored, other surface cells refused
    (tests/test_hydro_meshfile.py: file round trips)."""
    pts = np.asarray(m.points, dtype=float)
    if pts.ndim != 2 or pts.shape[0] == 0:
        raise ValueError("the mesh file contains no points (is it a mesh file?)")
    if pts.shape[1] == 2:
        pts = np.column_stack([pts, np.zeros(len(pts))])
    panels = []
    for block in m.cells:
        if block.type == "quad":
            panels.append(pts[block.data])
        elif block.type == "triangle":
            t = pts[block.data]
            panels.append(np.concatenate([t, t[:, 2:3]], axis=1))
        elif block.type not in ("vertex", "line", "line3"):
            raise ValueError(f"mesh cells of type {block.type!r} are not supported; use flat triangles or quads")
    if not panels:
        raise ValueError("the mesh file contains no triangle or quad cells")
    return np.concatenate(panels, axis=0)


def read_panels(path: str) -> tuple[np.ndarray, bool | None]:
    """The panels (n, 4, 3) [m] of a mesh file as they stand in it, and whether the file says it holds
    one half of a symmetric hull (GDF ISY = 1: True; else None, undecided). GDF by its extension (.gdf;
    ISX = 1 mirrored about x = 0 here), any other format through meshio (from the extension). Raises
    ValueError naming the file when it is missing or unreadable. Tested in tests/test_hydro_meshfile.py
    and tests/test_vessel_mesh.py (the error names the file)."""
    if not os.path.exists(path):
        raise ValueError(f"mesh file {path!r} not found")
    if path.lower().endswith(".gdf"):
        v, isx, isy = read_gdf(path)
        if isx == 1:
            v = np.concatenate([v, mirrored_panels(v, 0)], axis=0)
        return v, (True if isy == 1 else None)
    import meshio

    try:
        with np.errstate(over="ignore"):           # meshio's STL binary/ASCII sniffing overflows harmlessly
            m = meshio.read(path)
    except Exception as e:                          # meshio raises its own types
        raise ValueError(f"{path}: meshio cannot read it ({type(e).__name__}: {e})") from None
    try:
        return panels_from_meshio(m), None
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None


def read_hull(path: str, *, half: bool | None = None, demihull_y: float | None = None) -> Mesh:
    """Read a hull mesh file into a solver-ready `Mesh` (`read_panels`, then `hull_mesh`). ``half`` as
    in `hull_mesh` (a GDF file's ISY = 1 sets it). ``demihull_y`` [m] > 0: the file holds one demi-hull
    drawn about its own centre plane y = 0; it is moved to y = +demihull_y and mirrored to -demihull_y
    (a catamaran of two mirror-image hulls; the file's +y side becomes the outboard side), which needs
    the moved hull to lie in y >= 0. Tested in tests/test_hydro_meshfile.py (OBJ, VTK, STL, GDF) and
    tests/test_vessel_mesh.py (demihull_y)."""
    v, file_half = read_panels(path)
    if demihull_y is not None:
        if not (np.isfinite(demihull_y) and demihull_y > 0):
            raise ValueError(f"demihull_y must be a finite distance > 0 m; got {demihull_y!r}")
        if half is not None or file_half:
            raise ValueError("demihull_y (one demi-hull, moved and mirrored) cannot be combined with a half"
                             " hull (half given, or a GDF file with ISY = 1)")
        v = v.copy()
        v[:, :, 1] += float(demihull_y)
        lowest = float(v[:, :, 1].min())
        if lowest < -mesh_tolerance(v):
            raise ValueError(f"the demi-hull moved to y = +{demihull_y:g} m reaches y = {lowest:.6g} m < 0: "
                             f"demihull_y must exceed the hull's extent to -y ({demihull_y - lowest:.6g} m)")
        half = True
    elif file_half:
        half = True
    return hull_mesh(v, half=half)
