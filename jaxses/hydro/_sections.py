"""Hydrostatics of a hull mesh by cutting it at stations x = const (docs/design.md 3.5.1, 3.1.1).

The simulator's hulls are strips (`jaxses.vessel.Hulls`): stations x_i with weights w_i, and per station
the waterline beam b(x), the section area S(x) and the deepest point d(x), summed over all hulls; one
vertical centre of buoyancy z_B. `hull_sections` computes b, S, d and the first moment of area of the
cut of a closed hull mesh (z <= 0, open only along the waterline) with the plane x = const, exactly for
its flat panels; `hull_stations` puts the stations on the mesh's length. Checked by
tests/test_vessel_mesh.py (a box exactly, the Wigley hulls against their formulas).
"""

from __future__ import annotations

import numpy as np


def _triangles(vertices: np.ndarray) -> np.ndarray:
    """The panels (n, 4, 3) as the fans of four triangles (c, p_k, p_k+1) about their corner mean c
    (m, 3, 3), degenerate ones dropped: a flat panel exactly, a warped quad as the four facets through the
    centre of its bilinear patch (the same for the panel and its mirror image, so a hull symmetric in x
    gets sections symmetric in x)."""
    v = np.asarray(vertices, dtype=float)
    c = v.mean(axis=1, keepdims=True)
    t = np.concatenate([np.concatenate([c, v[:, [k]], v[:, [(k + 1) % 4]]], axis=1) for k in range(4)], axis=0)
    n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
    scale = max(float(np.ptp(v.reshape(-1, 3), axis=0).max()), 1e-300)
    keep = np.linalg.norm(n, axis=-1) > 1e-14 * scale**2
    return t[keep]


def hull_sections(vertices, x) -> dict:
    """Cross-sections of a hull mesh with the planes x = x_j [m], summed over every hull in the mesh.

    ``vertices``: panels (n, 4, 3) [m] of the whole wetted hull (both sides; z <= 0; normals out of the
    body; `jaxses.hydro.hull_mesh` makes them), closed except along the waterline z = 0. Each panel is
    split into four triangles about its corner mean (`_triangles`); a triangle crossing the plane gives
    one segment (p, q) of the section's boundary, oriented so that its in-plane outward normal (dz, -dy)/ds is the triangle's normal (n_y,
    n_z) projected on the plane (corners with x = x_j count as ahead of it, so a cut through corners or
    along edges is counted once). With the boundary closed by the waterline lid (z = 0, where the
    integrands below vanish or are known), Green's theorem gives, exactly for flat panels (a warped quad
    counts as its four facets),

        S  = sum (y_p + y_q)/2 (z_q - z_p)                      section area [m^2]     (= closed int y dz)
        M  = -sum (z_p^2 + z_p z_q + z_q^2)/6 (y_q - y_p)       first moment int z dA [m^3] (<= 0)
        b  = sum (y_q - y_p)                                    waterline beam [m] (the lid's width)
        d  = -min z over the segments' ends                     the section's depth [m] (0 if empty)

    Returns a dict of (n_x,) float64 arrays: waterline_beam, section_area, moment_z, depth.
    Checked by tests/test_vessel_mesh.py::test_box_sections_are_exact and
    ::test_wigley_mesh_hydrostatics_match_the_parametric_vessel.
    """
    t = _triangles(vertices)
    x = np.atleast_1d(np.asarray(x, dtype=float))
    nrm = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])                 # (m, 3), outward, |n| = 2 area
    s = t[None, :, :, 0] - x[:, None, None]                              # (n_x, m, 3)
    pos = s >= 0.0
    out = {k: np.zeros(x.size) for k in ("waterline_beam", "section_area", "moment_z", "depth")}
    for j in range(x.size):
        pj, sj = pos[j], s[j]
        cut = pj.any(axis=1) & ~pj.all(axis=1)                          # triangles with corners on both sides
        if not np.any(cut):
            continue
        tc, sc, pc, nc = t[cut], sj[cut], pj[cut], nrm[cut]
        pts = []
        for k in range(3):                                               # edges k -> k+1
            a, b = k, (k + 1) % 3
            cross = pc[:, a] != pc[:, b]
            den = np.where(cross, sc[:, a] - sc[:, b], 1.0)
            tt = np.where(cross, sc[:, a] / den, 0.0)
            p = tc[:, a] + tt[:, None] * (tc[:, b] - tc[:, a])
            pts.append((cross, p))
        # exactly two edges of each cut triangle cross the plane: the first and the second crossing point
        cr = np.stack([c for c, _ in pts], axis=1)                       # (m_c, 3)
        P = np.stack([p for _, p in pts], axis=1)                        # (m_c, 3, 3)
        first = np.argmax(cr, axis=1)
        second = 2 - np.argmax(cr[:, ::-1], axis=1)
        idx = np.arange(tc.shape[0])
        p, q = P[idx, first], P[idx, second]
        dy, dz = q[:, 1] - p[:, 1], q[:, 2] - p[:, 2]
        flip = dz * nc[:, 1] - dy * nc[:, 2] < 0.0
        p, q = np.where(flip[:, None], q, p), np.where(flip[:, None], p, q)
        dy, dz = q[:, 1] - p[:, 1], q[:, 2] - p[:, 2]
        out["section_area"][j] = np.sum(0.5 * (p[:, 1] + q[:, 1]) * dz)
        out["moment_z"][j] = -np.sum((p[:, 2] ** 2 + p[:, 2] * q[:, 2] + q[:, 2] ** 2) / 6.0 * dy)
        out["waterline_beam"][j] = np.sum(dy)
        out["depth"][j] = -min(float(p[:, 2].min()), float(q[:, 2].min()), 0.0)
    return out


def hull_stations(vertices, n: int = 41) -> dict:
    """Strip stations of a hull mesh for `jaxses.vessel.Hulls` (docs/design.md 3.1.1).

    The stations are the midpoints x_i = x_min + (i + 1/2) dx, dx = (x_max - x_min)/n, of n equal
    intervals over the mesh's length [x_min, x_max] [m], with weights w_i = dx [m] (the midpoint rule;
    no station on a bow or transom end, where the cut would be degenerate). At each, `hull_sections`;
    the draft of a station is its section's depth, or the mesh's deepest point where the section is
    empty (its beam is then 0, so the draft enters nothing). The vertical centre of buoyancy is
    z_B = sum w M / sum w S [m] (one value for the vessel, as in `Hulls`).

    Returns a dict: x, weights, waterline_beam [m], section_area [m^2], draft [m] ((n,) arrays),
    z_buoyancy [m], volume [m^3] = sum w S, length [m] = x_max - x_min and mesh_draft [m] (floats).
    Checked by tests/test_vessel_mesh.py (against the parametric Wigley stations of
    `jaxses.vessel_io`).
    """
    v = np.asarray(vertices, dtype=float)
    if not (isinstance(n, int) and n >= 2):
        raise ValueError(f"the number of stations must be an integer >= 2; got {n!r}")
    x0, x1 = float(v[:, :, 0].min()), float(v[:, :, 0].max())
    dx = (x1 - x0) / n
    x = x0 + (np.arange(n) + 0.5) * dx
    sec = hull_sections(v, x)
    mesh_draft = float(-v[:, :, 2].min())
    draft = np.where(sec["depth"] > 0.0, sec["depth"], mesh_draft)
    w = np.full(n, dx)
    volume = float(np.sum(w * sec["section_area"]))
    if not volume > 0.0:
        raise ValueError(f"the hull mesh's sections enclose no volume (sum w S = {volume:.6g} m^3); are its"
                         " normals pointing out of the body and z up?")
    zb = float(np.sum(w * sec["moment_z"]) / volume)
    return dict(x=x, weights=w, waterline_beam=sec["waterline_beam"], section_area=sec["section_area"],
                draft=draft, z_buoyancy=zb, volume=volume, length=x1 - x0, mesh_draft=mesh_draft)
