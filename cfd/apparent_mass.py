"""The apparent (added) mass of a vortex-ring lattice: the loads that an acceleration of its vertices makes
through the unsteady pressure term alone.

The UVLM's pressure jump has the unsteady term rho dGamma/dt on every panel (Katz & Plotkin, Low-Speed
Aerodynamics, 2nd ed., eq. 13.148), its force rho (dGamma_i/dt) A_i along the panel's area vector A_i, lumped a
quarter to each corner (cfd.panel_loads). The ring strengths solve AIC Gamma = rhs with rhs_i = n_i . (V_i - V_inf)
at the collocation points (V_i: the surface's velocity there, the vertices' velocities interpolated as the points
are, cfd.uvlm.collocation). With the geometry and the wake held, an acceleration a of the vertices therefore makes

    F = rho L AIC^-1 N a = -M_a a,      N_i = n_i^T (collocation weights),  L: A_i / 4 to each corner,

the lattice's apparent mass M_a (3 p x 3 p for the p vertices of one surface) [kg]. The rings are those of every
surface, without a wake: closed rings, the potential flow of a body accelerated from rest (no circulation shed in
the instant), whose apparent mass is the classical one; for a flat plate of chord c in heave, rho pi c^2 / 4 per
unit span in two dimensions (Lamb, Hydrodynamics, sec. 71; Theodorsen's non-circulatory lift), less towards
finite tips (tests/cfd/test_apparent_mass.py).

What it is for: a partitioned fluid-structure coupling is unstable when the fluid's added mass is comparable to
the structure's (Causin, Gerbeau & Nobile 2005); moving M_a into the structure's step, with the matching load
M_a a of the iterate on the other side, leaves the coupled solution as it was and takes that instability out of
the fixed point (the added-mass idea of Banks, Henshaw & Schwendeman, J. Comput. Phys. 269, 2014; coupling.beam).
"""

from __future__ import annotations

import numpy as np

from .biot_savart import lattice_ring_influence
from .geometry import panel_area_vectors
from .linalg import solve_columns
from .uvlm import collocation, ring_lattice


def _collocation_weights(nc: int, ns: int) -> np.ndarray:
    """(nc ns, (nc + 1)(ns + 1)): the collocation points as combinations of the vertices (cfd.uvlm.collocation:
    the three-quarter-chord point of each panel's chordwise edges, averaged over its two sides)."""
    w = np.zeros((nc, ns, nc + 1, ns + 1))
    for i in range(nc):
        for j in range(ns):
            for jj in (j, j + 1):
                w[i, j, i, jj] += 0.5 * 0.25
                w[i, j, i + 1, jj] += 0.5 * 0.75
    return w.reshape(nc * ns, (nc + 1) * (ns + 1))


def apparent_mass(vertices: list[np.ndarray], density: float, symmetry: bool, surface: int = 0) -> np.ndarray:
    """M_a (3 p, 3 p) [kg] of surface ``surface``'s p vertices (module docstring), with the rings of every surface in
    ``vertices`` (a list of (nc + 1, ns + 1, 3) lattices [m], one frame for all) taking part, their images in y = 0
    with ``symmetry``; F = -M_a a for the vertex accelerations a (p, 3) flattened, in the same frame."""
    vertices = [np.ascontiguousarray(v, dtype=float) for v in vertices]
    points, normals, columns = [], [], []
    for v in vertices:
        area = panel_area_vectors(v)
        points.append(collocation(v).reshape(-1, 3))
        normals.append((area / np.linalg.norm(area, axis=-1, keepdims=True)).reshape(-1, 3))
    pts, nrm = np.concatenate(points), np.concatenate(normals)
    for v in vertices:
        r = ring_lattice(v)
        flat = r.reshape(-1, 3)
        x, y, z = (np.ascontiguousarray(flat[:, k]) for k in range(3))
        columns.append(lattice_ring_influence(pts, nrm, x, y, z, r.shape[1], r.shape[0], 0.0, 0.0, False, symmetry))
    aic = np.concatenate(columns, axis=1)
    offsets = np.cumsum([0] + [(v.shape[0] - 1) * (v.shape[1] - 1) for v in vertices])
    own = slice(offsets[surface], offsets[surface + 1])
    v = vertices[surface]
    nc, ns = v.shape[0] - 1, v.shape[1] - 1
    p = (nc + 1) * (ns + 1)
    weights = _collocation_weights(nc, ns)
    # N: the normal velocity at the surface's collocation points per vertex velocity component; rows of the others 0
    N = np.zeros((pts.shape[0], p, 3))
    N[own] = weights[:, :, None] * nrm[own][:, None, :]
    dgamma = solve_columns(aic, N.reshape(pts.shape[0], 3 * p))[own]  # (nc ns, 3 p): dGamma/dt per unit acceleration
    area = panel_area_vectors(v).reshape(nc * ns, 3)
    corners = np.zeros((nc, ns, nc + 1, ns + 1))
    for i in range(nc):
        for j in range(ns):
            corners[i, j, i:i + 2, j:j + 2] = 0.25
    corners = corners.reshape(nc * ns, p)
    L = corners.T[:, None, :] * area.T[None, :, :]  # (p, 3, nc ns): a panel's force A_i / 4 on each corner
    return -density * (L.reshape(3 * p, nc * ns) @ dgamma)
