"""Wake points kept off the wing (numba).

A free-wake vertex is a point of the vortex sheet; the sheet cannot pass through the
lifting surface it came from, yet an explicit convection step (cfd/uvlm.py, K&P eq. 13.121)
can carry a vertex across the wing, and the flapping wing can sweep through a vertex of its
own young wake, or leave one on its surface, where the wing's bound vortices then induce
velocities limited only by the core (in slow flight and at high incidence, where the wake
stays near the wing, a run blows up this way: issue 11). At each step, against the wing's
new position, every wake vertex that changed sides of a panel during the step (its distance
to the panel's plane, signed by the panel normal, had the other sign at the last step,
measured to the panel where it was then) or lies closer to the panel's plane than
``clearance`` inside the panel, is put back on the side it was on, at ``clearance`` from the
plane along the panel's normal: the point moves, its rings keep their circulation. The test
is repeated until the point stays put (at most MAX_PASSES sweeps), since a point moved off one
panel of a folded or cambered wing may land across its neighbour. Panels are flat
quadrilaterals split into two triangles for the containment test; a bounding box of the wing,
old and new, grown by the clearance skips the points far from it. With the solver's mirror
symmetry only the given half is tested, and a vertex on the symmetry plane y = 0 (the root line
of a wake or a leading-edge sheet, which continues into its image there) is moved within that
plane, by the panel normal's x and z parts scaled to give the same distance from the panel's
plane: along the normal of a flapped root panel (n_y up to sin 30 deg on the bird wing) it left
y = 0, the root's vortex lines no longer met their images, and the stray pairs moved the
cycle-mean lift by 2 % (found in a review).
"""

import numpy as np
from numba import njit


@njit(cache=True)
def _inside(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz, nx, ny, nz):
    """Whether the projection of p on the plane of triangle abc (normal n) lies in the triangle."""
    e0 = ((bx - ax) * (py - ay) - (by - ay) * (px - ax)) * nz + ((by - ay) * (pz - az) - (bz - az) * (py - ay)) * nx \
        + ((bz - az) * (px - ax) - (bx - ax) * (pz - az)) * ny
    e1 = ((cx - bx) * (py - by) - (cy - by) * (px - bx)) * nz + ((cy - by) * (pz - bz) - (cz - bz) * (py - by)) * nx \
        + ((cz - bz) * (px - bx) - (cx - bx) * (pz - bz)) * ny
    e2 = ((ax - cx) * (py - cy) - (ay - cy) * (px - cx)) * nz + ((ay - cy) * (pz - cz) - (az - cz) * (py - cy)) * nx \
        + ((az - cz) * (px - cx) - (ax - cx) * (pz - cz)) * ny
    return (e0 >= 0.0 and e1 >= 0.0 and e2 >= 0.0) or (e0 <= 0.0 and e1 <= 0.0 and e2 <= 0.0)


MAX_PASSES = 4
"""Sweeps over the panels at most for one point (module docstring)."""


@njit(cache=True)
def _normal_and_centre(v, i, j):
    """(unit normal from the diagonals, exact for a flat panel; centre; the diagonals' cross-product norm, 0 for a
    degenerate panel) of panel (i, j) of the vertex lattice v."""
    a, b, c, d = v[i, j], v[i + 1, j], v[i + 1, j + 1], v[i, j + 1]
    nx = (c[1] - a[1]) * (d[2] - b[2]) - (c[2] - a[2]) * (d[1] - b[1])
    ny = (c[2] - a[2]) * (d[0] - b[0]) - (c[0] - a[0]) * (d[2] - b[2])
    nz = (c[0] - a[0]) * (d[1] - b[1]) - (c[1] - a[1]) * (d[0] - b[0])
    norm = np.sqrt(nx * nx + ny * ny + nz * nz)
    if norm > 0.0:
        nx, ny, nz = nx / norm, ny / norm, nz / norm
    return (nx, ny, nz, 0.25 * (a[0] + b[0] + c[0] + d[0]), 0.25 * (a[1] + b[1] + c[1] + d[1]),
            0.25 * (a[2] + b[2] + c[2] + d[2]), norm)


@njit(cache=True)
def _one_pass(p, q, surface, surface_before, clearance, mirror):
    """One sweep over the panels for the point p (moved in place; q: the point at the last step); the moves made.
    ``mirror``: a point on y = 0 moves within that plane (module docstring)."""
    moved = 0
    on_plane = mirror and p[1] == 0.0
    for i in range(surface.shape[0] - 1):
        for j in range(surface.shape[1] - 1):
            nx, ny, nz, ox, oy, oz, norm = _normal_and_centre(surface, i, j)
            mx, my, mz, qx, qy, qz, norm0 = _normal_and_centre(surface_before, i, j)
            if norm == 0.0 or norm0 == 0.0:
                continue
            hp = (p[0] - ox) * nx + (p[1] - oy) * ny + (p[2] - oz) * nz
            hq = (q[0] - qx) * mx + (q[1] - qy) * my + (q[2] - qz) * mz
            crossed = hp * hq < 0.0
            if not crossed and abs(hp) >= clearance:
                continue
            a, b, c, d = surface[i, j], surface[i + 1, j], surface[i + 1, j + 1], surface[i, j + 1]
            if not (_inside(p[0], p[1], p[2], a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2], nx, ny, nz)
                    or _inside(p[0], p[1], p[2], a[0], a[1], a[2], c[0], c[1], c[2], d[0], d[1], d[2], nx, ny, nz)):
                continue
            side = 1.0 if hq > 0.0 else -1.0 if hq < 0.0 else (1.0 if hp >= 0.0 else -1.0)
            shift = side * clearance - hp
            if abs(shift) <= 1e-9 * clearance:  # already at the clearance (to round-off): not a move
                continue
            if on_plane:  # within y = 0: (nx, 0, nz) / (nx^2 + nz^2) changes the distance by shift too
                in_plane = nx * nx + nz * nz
                if in_plane < 1e-6:  # a panel normal to the plane: no move within it gets off the panel
                    continue
                p[0] += shift * nx / in_plane
                p[2] += shift * nz / in_plane
            else:
                p[0] += shift * nx
                p[1] += shift * ny
                p[2] += shift * nz
            moved += 1
    return moved


@njit(cache=True)
def keep_off_surface(points, previous, surface, surface_before, clearance, first_row, mirror=False):
    """Move the wake vertices ``points`` (rows, cols, 3) [m], in place, that changed sides of a panel of the wing
    ``surface`` (nc + 1, ns + 1, 3) [m] since the last step or touch it (module docstring); ``previous``: their
    positions at the last step (same shape), ``surface_before``: the wing then (same shape as ``surface``); vertex rows
    before ``first_row`` (the one tied to the trailing edge) are left alone; ``mirror``: the solver's y = 0 symmetry
    (points on the plane stay on it). Returns the number of moves made."""
    nr, nk = points.shape[0], points.shape[1]
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = min(surface[:, :, k].min(), surface_before[:, :, k].min()) - clearance
        hi[k] = max(surface[:, :, k].max(), surface_before[:, :, k].max()) + clearance
    moved = 0
    for r in range(first_row, nr):
        for c in range(nk):
            p = points[r, c]
            q = previous[r, c]
            outside = False
            for k in range(3):
                if (p[k] < lo[k] and q[k] < lo[k]) or (p[k] > hi[k] and q[k] > hi[k]):
                    outside = True
            if outside:
                continue
            for _ in range(MAX_PASSES):
                shifted = _one_pass(p, q, surface, surface_before, clearance, mirror)
                moved += shifted
                if shifted == 0:
                    break
    return moved
