"""Regularised Biot-Savart kernels for straight vortex segments (numba).

A straight segment from A to B with circulation Gamma induces at P (Katz & Plotkin,
Low-Speed Aerodynamics, 2nd ed., eq. 10.115, rewritten in the form of
van Garrel 2003, ECN-C--03-079, eq. 30):

    v = Gamma / (4 pi) * (|r1| + |r2|) (r1 x r2)
        / ( |r1| |r2| (|r1| |r2| + r1 . r2) + eps ),   r1 = P - A, r2 = P - B,

with the regularisation eps = rc^2 |B - A|^2 / 2 (van Garrel's cut-off). At a distance h from
the middle of a long segment this gives v = Gamma/(2 pi) h / (h^2 + rc^2): the Scully (Kaufmann)
vortex of core radius rc [m]. Elsewhere along the segment the same eps is a narrower core: seen
from an end point the denominator is |B - A|^2 (h^2 + rc^2 / 2), Scully's vortex of radius
rc / sqrt(2), so on a chain of segments (a wake's vortex line, whose vertices are where the free
wake is convected) the swirl at h = rc is 1.00-1.14 times Scully's between vertices and 1.34-1.44
times at a vertex, for segments 100 to 5 core radii long (measured in a review, 2026-12-24). Tried
the same day: Scully's factor on each segment, the exact kernel times |r1 x r2|^2 / (|r1 x r2|^2 +
rc^2 |B - A|^2), which gives Scully's vortex at every point of any straight chain. Its inner loop
took 15 % longer; its far field keeps a relative change of rc^2 / h^2 for a short segment seen
from afar (this form's falls as rc^2 |B - A|^2 / h^4); the prescribed-wake time-step study of
tests/cfd/test_invariance.py lost its monotone convergence in the lift (0.0792, 0.0795, 0.0792,
0.0790 N at 20, 40, 80, 160 steps per cycle, against 0.0794, 0.0801, 0.0805, 0.0808 N: the
core's broad tail reaches the last collocation points from the Kutta ring's chordwise
segments), and the bird wing's slow flight with `lesp` (2 m/s, 25 degrees, 10 mm core) blew up
at step 176 instead of 350. Not adopted: the core radius is a regularisation the user sizes
(about a step's travel), and this form's is Scully's where the vortex line is resolved.

With rc = 0 (the wing's own segments at collocation points and bound-segment midpoints, which
never come near another bound segment) the kernel is the exact Biot-Savart law; points on a
segment's own line get zero velocity. The form has no branch: at an end point or on the segment
the numerator vanishes and the denominator stays positive (rc > 0), so the inner loops vectorise
(SIMD) without tests.

Two layouts: :func:`induced_velocity` takes any set of segments as structure-of-arrays
(ax, ay, az, bx, by, bz and a strength per segment: the tests' independent reference); the solver's kernels
take the vortex lattices of the wing and its wake as grids of vertex rows, where each
vertex's distance to the target point is computed once for the four segments that meet
there (section "lattices" below).

Symmetry: with ``mirror`` the segments also act through their image in the plane
y = 0 carrying the opposite circulation (the mirrored wing of a symmetric pair has the
same lift, so its bound vortices run in the mirrored direction reversed). The image
segment's velocity at P per unit circulation is -S v(A, B, S P) with S = diag(1, -1, 1)
(Biot-Savart is a pseudo-vector), so with the reversed circulation the pair gives
v(A, B, P) + S v(A, B, S P): one more evaluation with the same segment data.
"""

import numpy as np
from numba import njit, prange

FOUR_PI = 4.0 * np.pi
# The fast-math flags of every kernel: reassociation (vectorised sums), fused multiply-add,
# reciprocals and approximate functions, but not LLVM's no-NaN, no-infinity and
# no-signed-zero assumptions. With those three (fastmath=True) the treecode rounded
# differently, by one unit in the last place, when compiled fresh and when loaded from
# numba's cache, and a free wake grows that to 1e-6 in a few cycles
# (tests/cfd/test_compiled_reproducible.py); without them it is as fast (measured).
FASTMATH = {"reassoc", "contract", "arcp", "afn"}
# Guards 0/0 only for a degenerate (zero-length) segment evaluated on itself.
# error_model="numpy" on the kernels: the default Python error model tests every
# division for zero, which stops LLVM from vectorising the loops.
TINY = 1e-300
ON_LINE2 = 1e-20  # (h / |B - A|)^2 below which a point counts as on the segment's line


@njit(cache=True, fastmath=FASTMATH, inline="always", error_model="numpy")
def _segment(px, py, pz, ax, ay, az, bx, by, bz, core2):
    """Velocity per unit circulation of segment A->B at P (the formula above), [1/m]."""
    r1x = px - ax
    r1y = py - ay
    r1z = pz - az
    r2x = px - bx
    r2y = py - by
    r2z = pz - bz
    n1 = np.sqrt(r1x * r1x + r1y * r1y + r1z * r1z)
    n2 = np.sqrt(r2x * r2x + r2y * r2y + r2z * r2z)
    cx = r1y * r2z - r1z * r2y
    cy = r1z * r2x - r1x * r2z
    cz = r1x * r2y - r1y * r2x
    lx = bx - ax
    ly = by - ay
    lz = bz - az
    n12 = n1 * n2
    l2 = lx * lx + ly * ly + lz * lz
    den = n12 * (n12 + r1x * r2x + r1y * r2y + r1z * r2z) + 0.5 * core2 * l2 + TINY
    # On the segment's own line (|r1 x r2| = h |B - A| with h < 1e-10 |B - A|) the velocity
    # is zero; without a core the formula is 0/0 there (a bound segment at its own midpoint).
    on_line = cx * cx + cy * cy + cz * cz <= ON_LINE2 * l2 * l2
    f = (n1 + n2) / (FOUR_PI * den) * (1.0 - on_line)
    return f * cx, f * cy, f * cz


@njit(cache=True, fastmath=FASTMATH, parallel=True, error_model="numpy")
def induced_velocity(points, ax, ay, az, bx, by, bz, gamma, core_radius, mirror):
    """Velocity [m/s] induced at ``points`` (m, 3) by segments of circulation ``gamma`` [m^2/s].

    Each segment is evaluated once per point (and once more for its image when
    ``mirror``); parallel over points.
    """
    m = points.shape[0]
    ns = ax.shape[0]
    core2 = core_radius * core_radius
    out = np.zeros((m, 3))
    for i in prange(m):
        px = points[i, 0]
        py = points[i, 1]
        pz = points[i, 2]
        ux = 0.0
        uy = 0.0
        uz = 0.0
        if mirror:
            for s in range(ns):
                g = gamma[s]
                vx, vy, vz = _segment(px, py, pz, ax[s], ay[s], az[s], bx[s], by[s], bz[s], core2)
                wx, wy, wz = _segment(px, -py, pz, ax[s], ay[s], az[s], bx[s], by[s], bz[s], core2)
                ux += g * (vx + wx)
                uy += g * (vy - wy)
                uz += g * (vz + wz)
        else:
            for s in range(ns):
                g = gamma[s]
                vx, vy, vz = _segment(px, py, pz, ax[s], ay[s], az[s], bx[s], by[s], bz[s], core2)
                ux += g * vx
                uy += g * vy
                uz += g * vz
        out[i, 0] = ux
        out[i, 1] = uy
        out[i, 2] = uz
    return out


# --------------------------------------------------------------------------- lattices
# A lattice is a grid of vertex rows (R1, C1) flattened row by row (vertex v = i C1 + j) and
# given as structure-of-arrays x, y, z. Its segments are the spanwise v -> v + 1 (j < C1 - 1)
# and the chordwise v -> v + C1 (i < R1 - 1), with net strengths g_span[v], g_chord[v] [m^2/s]
# (zero where there is no segment, e.g. the spanwise "wrap" from the end of a row to the
# start of the next). Per target point the vectors to the vertices and their lengths are
# computed once and shared by the (up to four) segments meeting there: one square root per
# vertex instead of two per segment, and the segment loops read contiguous memory (SIMD).
# Measured on one core: 20-40 % less time per segment-point evaluation than the segment
# kernels above.


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def lattice_regularisation(x, y, z, n_cols, n_bound_rows, bound_core, wake_core):
    """eps = rc^2 |B - A|^2 / 2 of every spanwise and chordwise segment (eps_span, eps_chord).

    Segments on and between the first ``n_bound_rows`` vertex rows (the wing) take the core
    ``bound_core`` [m], the others ``wake_core``.
    """
    nv = x.shape[0]
    eps_s = np.zeros(nv)
    eps_c = np.zeros(nv)
    b2 = 0.5 * bound_core * bound_core
    w2 = 0.5 * wake_core * wake_core
    for v in range(nv):
        row = v // n_cols
        if v + 1 < nv and v % n_cols < n_cols - 1:
            eps_s[v] = (b2 if row < n_bound_rows else w2) * _length2(x, y, z, v, v + 1)
        if v + n_cols < nv:
            eps_c[v] = (b2 if row + 1 < n_bound_rows else w2) * _length2(x, y, z, v, v + n_cols)
    return eps_s, eps_c


LAMB_OSEEN = 1.25643
"""alpha_L of the Lamb-Oseen vortex: its core radius (peak swirl) grows as r_c^2 = 4 alpha_L nu t (Lamb 1932)."""


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def aged_regularisation(x, y, z, n_cols, core, row_age, g_span, g_chord, viscosity, eddy_coefficient):
    """eps = rc^2 |B - A|^2 / 2 of every segment with its core grown by the age of its vertex row [s]:

        rc^2 = core^2 + 4 alpha_L delta nu t,   delta nu = nu + a1 |Gamma|,

    the diffusive growth of a vortex core (Lamb-Oseen) with Squire's eddy viscosity, delta = 1 + a1 Re_v,
    Re_v = |Gamma| / nu (Squire 1965; Ramasamy & Leishman, J. Am. Helicopter Soc. 52, 2007). ``row_age``
    (n_rows,): age of each vertex row (0 on the wing); a chordwise segment takes the mean of its two rows';
    ``viscosity`` nu [m^2/s], ``eddy_coefficient`` a1 [-]. With nu = a1 = 0 this is
    :func:`lattice_regularisation` with one core everywhere.
    """
    nv = x.shape[0]
    eps_s = np.zeros(nv)
    eps_c = np.zeros(nv)
    c2 = core * core
    growth = 4.0 * LAMB_OSEEN
    for v in range(nv):
        row = v // n_cols
        if v + 1 < nv and v % n_cols < n_cols - 1:
            rc2 = c2 + growth * (viscosity + eddy_coefficient * abs(g_span[v])) * row_age[row]
            eps_s[v] = 0.5 * rc2 * _length2(x, y, z, v, v + 1)
        if v + n_cols < nv:
            age = 0.5 * (row_age[row] + row_age[row + 1])
            rc2 = c2 + growth * (viscosity + eddy_coefficient * abs(g_chord[v])) * age
            eps_c[v] = 0.5 * rc2 * _length2(x, y, z, v, v + n_cols)
    return eps_s, eps_c


@njit(cache=True, inline="always")
def _length2(x, y, z, v, w):
    lx = x[w] - x[v]
    ly = y[w] - y[v]
    lz = z[w] - z[v]
    return lx * lx + ly * ly + lz * lz


@njit(cache=True, inline="always")
def scratch(nv):
    """Per-task work arrays (rx, ry, rz, |r|) for the vectors from a point to nv vertices."""
    return np.empty(nv), np.empty(nv), np.empty(nv), np.empty(nv)


@njit(cache=True, fastmath=FASTMATH, inline="always", error_model="numpy")
def vertex_vectors(px, py, pz, x, y, z, rx, ry, rz, rn):
    for v in range(x.shape[0]):
        dx = px - x[v]
        dy = py - y[v]
        dz = pz - z[v]
        rx[v] = dx
        ry[v] = dy
        rz[v] = dz
        rn[v] = np.sqrt(dx * dx + dy * dy + dz * dz)


@njit(cache=True, fastmath=FASTMATH, inline="always", error_model="numpy")
def segment_sum(v0, v1, step, g, eps, rx, ry, rz, rn):
    """Sum over segments v -> v + step, v in [v0, v1), of g_v times the kernel (4 pi v)."""
    ux = 0.0
    uy = 0.0
    uz = 0.0
    for v in range(v0, v1):
        w = v + step
        cx = ry[v] * rz[w] - rz[v] * ry[w]
        cy = rz[v] * rx[w] - rx[v] * rz[w]
        cz = rx[v] * ry[w] - ry[v] * rx[w]
        n12 = rn[v] * rn[w]
        den = n12 * (n12 + rx[v] * rx[w] + ry[v] * ry[w] + rz[v] * rz[w]) + eps[v] + TINY
        f = g[v] * (rn[v] + rn[w]) / den
        ux += f * cx
        uy += f * cy
        uz += f * cz
    return ux, uy, uz


# A twin of segment_sum rather than a flag, and used by its own drivers: a guarded loop in
# the same function, even one with an empty range, made the plain loops 25-100 % slower.
@njit(cache=True, fastmath=FASTMATH, inline="always", error_model="numpy")
def _segment_sum_exact(v0, v1, step, g, thr, rx, ry, rz, rn):
    """:func:`segment_sum` without a core; points on a segment (|r1 x r2|^2 <= thr_v) get zero."""
    ux = 0.0
    uy = 0.0
    uz = 0.0
    for v in range(v0, v1):
        w = v + step
        cx = ry[v] * rz[w] - rz[v] * ry[w]
        cy = rz[v] * rx[w] - rx[v] * rz[w]
        cz = rx[v] * ry[w] - ry[v] * rx[w]
        n12 = rn[v] * rn[w]
        den = n12 * (n12 + rx[v] * rx[w] + ry[v] * ry[w] + rz[v] * rz[w]) + TINY
        f = g[v] * (rn[v] + rn[w]) / den * (1.0 - (cx * cx + cy * cy + cz * cz <= thr[v]))
        ux += f * cx
        uy += f * cy
        uz += f * cz
    return ux, uy, uz


@njit(cache=True, fastmath=FASTMATH, inline="always", error_model="numpy")
def _lattice_points(points, out, i0, i1, x, y, z, g_s, g_c, eps_s, eps_c, n_cols, mirror):
    """out[i] = velocity at points[i] for i in [i0, i1) (image lattice added with ``mirror``)."""
    nv = x.shape[0]
    rx, ry, rz, rn = scratch(nv)
    for i in range(i0, i1):
        ux = 0.0
        uy = 0.0
        uz = 0.0
        for image in range(2 if mirror else 1):
            sy = 1.0 - 2.0 * image  # the image point (x, -y, z); its velocity's y is mirrored back
            vertex_vectors(points[i, 0], sy * points[i, 1], points[i, 2], x, y, z, rx, ry, rz, rn)
            ax, ay, az = segment_sum(0, nv - 1, 1, g_s, eps_s, rx, ry, rz, rn)
            cx, cy, cz = segment_sum(0, nv - n_cols, n_cols, g_c, eps_c, rx, ry, rz, rn)
            ux += ax + cx
            uy += sy * (ay + cy)
            uz += az + cz
        out[i, 0] = ux / FOUR_PI
        out[i, 1] = uy / FOUR_PI
        out[i, 2] = uz / FOUR_PI


# Target points per parallel task (one scratch allocation each). For the wake's velocity the
# callers hand the tasks out one at a time (numba.parallel_chunksize(1), cfd.uvlm) instead of
# numba's equal split: a thread that is descheduled (shared machines) or has the costlier
# points then does not hold up the others. (Set inside a kernel, the chunk size would stop
# numba caching it.) The wing's kernels keep the equal split: a few even chunks per step.
CHUNK = 16


def lattice_velocity(points, x, y, z, g_span, g_chord, n_cols, n_bound_rows, bound_core, wake_core, mirror):
    """Velocity [m/s] induced at ``points`` (m, 3) by a lattice (see above); parallel over points.

    Cores per :func:`lattice_regularisation`. With ``mirror`` the image lattice in y = 0
    (reversed circulation) is added, as for :func:`induced_velocity`. Needs a core on every
    segment that a point may lie on (the wake); the wing's exact kernel is
    :func:`lattice_velocity_exact`.
    """
    eps_s, eps_c = lattice_regularisation(x, y, z, n_cols, n_bound_rows, bound_core, wake_core)
    return regularised_velocity(points, x, y, z, g_span, g_chord, eps_s, eps_c, n_cols, mirror)


def lattice_velocity_serial(points, x, y, z, g_span, g_chord, n_cols, n_bound_rows, bound_core, wake_core, mirror):
    """:func:`lattice_velocity` in one thread (small calls: the thread pool's start costs more)."""
    eps_s, eps_c = lattice_regularisation(x, y, z, n_cols, n_bound_rows, bound_core, wake_core)
    return regularised_velocity_serial(points, x, y, z, g_span, g_chord, eps_s, eps_c, n_cols, mirror)


@njit(cache=True, fastmath=FASTMATH, parallel=True, error_model="numpy")
def regularised_velocity(points, x, y, z, g_span, g_chord, eps_s, eps_c, n_cols, mirror):
    """:func:`lattice_velocity` with the segments' regularisations given (e.g. :func:`aged_regularisation`)."""
    m = points.shape[0]
    out = np.empty((m, 3))
    for c in prange((m + CHUNK - 1) // CHUNK):
        _lattice_points(points, out, c * CHUNK, min(m, (c + 1) * CHUNK), x, y, z, g_span, g_chord, eps_s, eps_c,
                        n_cols, mirror)
    return out


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def regularised_velocity_serial(points, x, y, z, g_span, g_chord, eps_s, eps_c, n_cols, mirror):
    """:func:`regularised_velocity` in one thread."""
    out = np.empty((points.shape[0], 3))
    _lattice_points(points, out, 0, points.shape[0], x, y, z, g_span, g_chord, eps_s, eps_c, n_cols, mirror)
    return out


@njit(cache=True, fastmath=FASTMATH, parallel=True, error_model="numpy")
def lattice_velocity_exact(points, x, y, z, g_span, g_chord, n_cols, mirror):
    """Velocity [m/s] of a lattice without a core (the wing at its own segment midpoints); parallel.

    A point on a segment (h < 1e-10 |B - A| from its line, between its ends) gets no
    velocity from that segment.
    """
    nv = x.shape[0]
    thr_s = np.full(nv, -1.0)
    thr_c = np.full(nv, -1.0)
    for v in range(nv):
        if v + 1 < nv and v % n_cols < n_cols - 1:
            thr_s[v] = ON_LINE2 * _length2(x, y, z, v, v + 1) ** 2
        if v + n_cols < nv:
            thr_c[v] = ON_LINE2 * _length2(x, y, z, v, v + n_cols) ** 2
    m = points.shape[0]
    out = np.empty((m, 3))
    for chunk in prange((m + CHUNK - 1) // CHUNK):
        rx, ry, rz, rn = scratch(nv)
        for i in range(chunk * CHUNK, min(m, (chunk + 1) * CHUNK)):
            ux = 0.0
            uy = 0.0
            uz = 0.0
            for image in range(2 if mirror else 1):
                sy = 1.0 - 2.0 * image
                vertex_vectors(points[i, 0], sy * points[i, 1], points[i, 2], x, y, z, rx, ry, rz, rn)
                ax, ay, az = _segment_sum_exact(0, nv - 1, 1, g_span, thr_s, rx, ry, rz, rn)
                cx, cy, cz = _segment_sum_exact(0, nv - n_cols, n_cols, g_chord, thr_c, rx, ry, rz, rn)
                ux += ax + cx
                uy += sy * (ay + cy)
                uz += az + cz
            out[i, 0] = ux / FOUR_PI
            out[i, 1] = uy / FOUR_PI
            out[i, 2] = uz / FOUR_PI
    return out


def lattice_ring_influence(points, normals, x, y, z, n_cols, n_bound_rows, bound_core, wake_core, tied, mirror):
    """Influence matrix (m, nc ns) of the wing's ring strengths on the normal velocity at ``points`` [1/m].

    The lattice is the wing's ring lattice (nc + 1 vertex rows) and, with ``tied``, the
    newest wake row: the Kutta-tied wake ring carries the trailing-edge ring's strength, so
    the two act as one ring whose shared segment cancels. Entry [i, r] is the normal velocity
    at point i per unit strength of ring r (ring (i, j) = r / ns, r % ns). Cores per
    :func:`lattice_regularisation` (the tied ring's segments are wake segments). Parallel over points.
    """
    eps_s, eps_c = lattice_regularisation(x, y, z, n_cols, n_bound_rows, bound_core, wake_core)
    return regularised_ring_influence(points, normals, x, y, z, eps_s, eps_c, n_cols, tied, mirror)


@njit(cache=True, fastmath=FASTMATH, parallel=True, error_model="numpy")
def regularised_ring_influence(points, normals, x, y, z, eps_s, eps_c, n_cols, tied, mirror):
    """:func:`lattice_ring_influence` with the segments' regularisations given (the tied ring's cores grown with
    their age, cfd.uvlm)."""
    nv = x.shape[0]
    ns = n_cols - 1
    nc = nv // n_cols - 1 - (1 if tied else 0)
    m = points.shape[0]
    out = np.zeros((m, nc * ns))
    for chunk in prange((m + CHUNK - 1) // CHUNK):
        rx, ry, rz, rn = scratch(nv)
        s_s = np.empty(nv)  # normal velocity per unit strength of each spanwise segment
        s_c = np.empty(nv)
        for i in range(chunk * CHUNK, min(m, (chunk + 1) * CHUNK)):
            s_s[:] = 0.0
            s_c[:] = 0.0
            for image in range(2 if mirror else 1):
                sy = 1.0 - 2.0 * image
                nx = normals[i, 0]
                ny = sy * normals[i, 1]
                nz = normals[i, 2]
                vertex_vectors(points[i, 0], sy * points[i, 1], points[i, 2], x, y, z, rx, ry, rz, rn)
                _segment_normals(0, nv - 1, 1, eps_s, nx, ny, nz, rx, ry, rz, rn, s_s)
                _segment_normals(0, nv - n_cols, n_cols, eps_c, nx, ny, nz, rx, ry, rz, rn, s_c)
            for r in range(nc):
                for j in range(ns):
                    v = r * n_cols + j
                    a = s_s[v] - s_c[v] + s_c[v + 1]
                    if r < nc - 1 or not tied:
                        a -= s_s[v + n_cols]
                    else:  # trailing-edge ring and its tied wake ring
                        w = v + n_cols
                        a += -s_c[w] + s_c[w + 1] - s_s[w + n_cols]
                    out[i, r * ns + j] = a / FOUR_PI
    return out


@njit(cache=True, fastmath=FASTMATH, inline="always", error_model="numpy")
def _segment_normals(v0, v1, step, eps, nx, ny, nz, rx, ry, rz, rn, s):
    """s[v] += (4 pi v_v) . n per unit strength for segments v -> v + step, v in [v0, v1)."""
    for v in range(v0, v1):
        w = v + step
        cx = ry[v] * rz[w] - rz[v] * ry[w]
        cy = rz[v] * rx[w] - rx[v] * rz[w]
        cz = rx[v] * ry[w] - ry[v] * rx[w]
        n12 = rn[v] * rn[w]
        den = n12 * (n12 + rx[v] * rx[w] + ry[v] * ry[w] + rz[v] * rz[w]) + eps[v] + TINY
        s[v] += (rn[v] + rn[w]) / den * (cx * nx + cy * ny + cz * nz)


@njit(cache=True)
def lattice_strengths(ring_gamma, n_cols):
    """Net segment strengths (g_span, g_chord), flattened per vertex, of rings (R, C1 - 1) [m^2/s].

    Ring (i, j) runs (i, j) -> (i, j+1) -> (i+1, j+1) -> (i+1, j): spanwise segment (i, j)
    carries ring(i, j) - ring(i-1, j), chordwise segment (i, j) ring(i, j-1) - ring(i, j).
    """
    n_rows = ring_gamma.shape[0]
    ns = n_cols - 1
    nv = (n_rows + 1) * n_cols
    g_s = np.zeros(nv)
    g_c = np.zeros(nv)
    for i in range(n_rows + 1):
        for j in range(ns):
            g = ring_gamma[i, j] if i < n_rows else 0.0
            if i > 0:
                g -= ring_gamma[i - 1, j]
            g_s[i * n_cols + j] = g
    for i in range(n_rows):
        for j in range(n_cols):
            g = ring_gamma[i, j - 1] if j > 0 else 0.0
            if j < ns:
                g -= ring_gamma[i, j]
            g_c[i * n_cols + j] = g
    return g_s, g_c
