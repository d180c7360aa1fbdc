"""Box barge and catamaran at U = 0 vs Capytaine 3 on the same hull mesh (docs/design.md 5.2).

Capytaine uses e^{-i omega t}: its complex forces are conjugated before comparing phases.
"""

import logging

import numpy as np
import pytest

import jaxses.hydro as H

cpt = pytest.importorskip("capytaine")
logging.getLogger("capytaine").setLevel(logging.ERROR)
RHO, G = 1025.0, 9.81
KW = dict(panels_per_wavelength=8, n_wavelengths=2, beach_wavelengths=1.0)


def _capy(mesh, w, depth):
    v = np.asarray(mesh.vertices).reshape(-1, 3)
    f = np.arange(len(v)).reshape(-1, 4)
    body = cpt.FloatingBody(mesh=cpt.Mesh(vertices=v, faces=f),
                            dofs=cpt.rigid_body_dofs(rotation_center=(0, 0, 0)))
    s = cpt.BEMSolver()
    out = {}
    for dof in ("Heave", "Pitch"):
        r = s.solve(cpt.RadiationProblem(body=body, radiating_dof=dof, omega=w, water_depth=depth, rho=RHO, g=G))
        out[dof] = (r.added_masses, r.radiation_dampings)
    from capytaine.bem.airy_waves import froude_krylov_force

    pb = cpt.DiffractionProblem(body=body, wave_direction=np.pi, omega=w, water_depth=depth, rho=RHO, g=G)
    d = s.solve(pb)
    fk = froude_krylov_force(pb)
    X = {k: np.conj(d.forces[k] + fk[k]) for k in ("Heave", "Pitch")}   # to e^{+i omega t}
    return out, X


def _compare(mesh, w, depth, tol, **kw):
    ds = H.solve(mesh, [w], depth=depth, **KW, **kw)
    rad, X = _capy(mesh, w, depth)
    errs = {}
    for dof, d in (("Heave", "heave"), ("Pitch", "pitch")):
        a = float(ds.added_mass.sel(radiating_dof=d, influenced_dof=d)[0])
        b = float(ds.radiation_damping.sel(radiating_dof=d, influenced_dof=d)[0])
        errs[f"A_{d}"] = a / rad[dof][0][dof] - 1
        errs[f"B_{d}"] = b / rad[dof][1][dof] - 1
        x = complex(ds.excitation_force.sel(wave_direction=np.pi, influenced_dof=d)[0])
        errs[f"|X|_{d}"] = abs(x) / abs(X[dof]) - 1
    print({k: f"{100 * v:+.2f}%" for k, v in errs.items()})
    for k, v in errs.items():
        assert abs(v) < tol, (k, v)
    return errs


def _barge():
    return H.barge(2.0, 1.0, 0.5, nx=8, ny=4, nz=3)


# The target is 3% for A, B and |X|. Before the hull sources got their images above
# the waterline (jaxses.hydro._solve.influence) B55 was +11.1% (deep) and +8.5% (h = 2 m),
# and the catamaran's B33 -3.6%.

def test_barge_deep():
    # measured at w=3: A3 +0.85%, B3 -0.92%, |X3| -1.08%, A5 -0.04%, B5 -0.00%, |X5| +0.35%
    _compare(_barge(), 3.0, np.inf, 0.03)


def test_barge_finite_depth():
    # measured (h = 2 m): A3 +1.34%, B3 -0.09%, |X3| -1.36%, A5 -0.03%, B5 -1.57%, |X5| +0.35%
    _compare(_barge(), 3.0, 2.0, 0.03)


@pytest.mark.slow
def test_catamaran_deep():
    # measured at w=3: A3 +1.57%, B3 -1.44%, |X3| -0.66%, A5 -0.23%, B5 -2.33%, |X5| -0.03%
    _compare(H.catamaran(1.2, "barge", length=2.0, beam=0.3, draft=0.25, nx=8, ny=2, nz=3), 3.0, np.inf, 0.03)


@pytest.mark.slow
def test_barge_deep_desingularised():
    # free-surface sources raised 2 sqrt(A) (U = 0 only). Measured: A3 -0.15%, B3 +0.42%,
    # |X3| +0.18%, A5 -0.02%, B5 +1.18%, |X5| +0.20%
    _compare(_barge(), 3.0, np.inf, 0.02, desingularise=2.0)
