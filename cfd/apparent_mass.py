"""The apparent (added) mass of a vortex-ring lattice: the loads that an acceleration of its vertices makes
through the unsteady pressure term alone.

The UVLM's pressure jump has the unsteady term rho dPhi/dt on every panel (Katz & Plotkin, Low-Speed
Aerodynamics, 2nd ed., eq. 13.148), its force rho (dPhi_i/dt) A_i along the panel's area vector A_i, lumped a
quarter to each corner, dPhi_i/dt the rate of the panel's own potential jump, W dGamma/dt of the rings over it
(cfd.panel_loads.panel_jump_rate). The ring strengths solve AIC Gamma = rhs with rhs_i = n_i . (V_i - V_inf)
at the collocation points (V_i: the surface's velocity there, the vertices' velocities interpolated as the points
are, cfd.uvlm.collocation). With the geometry and the wake held, an acceleration a of the vertices therefore makes

    F = rho L W AIC^-1 N a = -M_a a,      N_i = n_i^T (collocation weights),  L: A_i / 4 to each corner,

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
import scipy.linalg as la
import scipy.sparse as sp

from .biot_savart import lattice_ring_influence
from .geometry import collocation_normals, panel_area_vectors, panel_centroids
from .panel_loads import panel_jump_rate
from .uvlm import collocation, ring_lattice


def _vertex_weights(point_map, nc: int, ns: int) -> sp.csr_matrix:
    """(nc ns, (nc + 1)(ns + 1)) sparse: the panel points of ``point_map`` (a linear map of the vertices, e.g.
    cfd.uvlm.collocation) as combinations of the vertices, read off its images of the unit vectors."""
    p = (nc + 1) * (ns + 1)
    return sp.csr_matrix(point_map(np.eye(p).reshape(nc + 1, ns + 1, p)).reshape(nc * ns, p))


def apparent_mass(vertices: list[np.ndarray], density: float, symmetry: bool, surface: int = 0) -> np.ndarray:
    """M_a (3 p, 3 p) [kg] of surface ``surface``'s p vertices (module docstring), with the rings of every surface in
    ``vertices`` (a list of (nc + 1, ns + 1, 3) lattices [m], one frame for all) taking part, their images in y = 0
    with ``symmetry``; F = -M_a a for the vertex accelerations a (p, 3) flattened, in the same frame."""
    vertices = [np.ascontiguousarray(v, dtype=float) for v in vertices]
    points, normals, columns = [], [], []
    for v in vertices:  # the solver's boundary condition: its collocation points and normals (cfd.uvlm)
        points.append(collocation(v).reshape(-1, 3))
        normals.append(collocation_normals(v).reshape(-1, 3))
    pts, nrm = np.concatenate(points), np.concatenate(normals)
    for v in vertices:
        r = ring_lattice(v)
        flat = r.reshape(-1, 3)
        x, y, z = (np.ascontiguousarray(flat[:, k]) for k in range(3))
        columns.append(lattice_ring_influence(pts, nrm, x, y, z, r.shape[1], r.shape[0], 0.0, 0.0, False, symmetry))
    aic = np.concatenate(columns, axis=1)
    offsets = np.cumsum([0] + [(v.shape[0] - 1) * (v.shape[1] - 1) for v in vertices])
    own = np.arange(offsets[surface], offsets[surface + 1])
    v = vertices[surface]
    nc, ns = v.shape[0] - 1, v.shape[1] - 1
    # the rings' strengths per unit normal velocity at the surface's own collocation points (the others' held)
    unit = np.zeros((aic.shape[0], own.size))
    unit[own, np.arange(own.size)] = 1.0
    response = la.lu_solve(la.lu_factor(aic), unit)[own]  # (n, n): dGamma/dt per unit normal acceleration
    # each panel's own potential jump, as the UVLM's loads take it (no sheet: attached flow's jump ahead of row 0)
    response = panel_jump_rate(response.reshape(nc, ns, -1)).reshape(nc * ns, -1)
    # N (n, 3 p): the normal acceleration at the collocation points per vertex acceleration; L (3 p, n): a panel's
    # force on the vertices, a quarter to each corner as cfd.panel_loads lumps it (the centroid's weights transposed)
    n_own = nrm[own]
    at = _vertex_weights(collocation, nc, ns)
    N = sp.hstack([at.multiply(n_own[:, k:k + 1]) for k in range(3)]).tocsc()  # columns component-major
    area = panel_area_vectors(v).reshape(nc * ns, 3)
    corners = _vertex_weights(panel_centroids, nc, ns)
    L = sp.vstack([corners.T.multiply(area[:, k][None, :]) for k in range(3)]).tocsr()  # rows component-major
    mass = -density * (L @ (N.T @ response.T).T)  # (3 p, 3 p), component-major
    p = (nc + 1) * (ns + 1)
    return mass.reshape(3, p, 3, p).transpose(1, 0, 3, 2).reshape(3 * p, 3 * p)  # vertex-major, as the lattice
