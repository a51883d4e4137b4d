"""Treecode for the free-wake roll-up: distant lattice rows by a multipole expansion (numba).

The velocity of straight vortex segments is the curl of the vector potential
(Saffman, Vortex Dynamics, 1992, sec. 2.2; Katz & Plotkin eq. 2.68)

    psi(P) = 1/(4 pi) sum_s Gamma_s int_s dx' / |P - x'|,   v = curl psi.

For a group of segments about a centre c, with R = P - c and s = x' - c, the Taylor
series of 1/|R - s| (Legendre polynomials of s.R / (s R))

    1/R + s.R/R^3 + (3 (s.R)^2 - s^2 R^2)/(2 R^5) + (5 (s.R)^3 - 3 s^2 (s.R) R^2)/(2 R^7) + O(s^4/R^5)

gives, term by term (the curl of each),

    4 pi v = M0 x R / R^3 + w(M1) / R^3 - 3 R x (M1 R) / R^5                       (monopole, dipole)
             + 3 w(N) / R^5 + 3/2 R x t / R^5 - 15/2 R x q / R^7                      (quadrupole)
             + 15/2 w(W) / R^7 - 3/2 w(T) / R^5 - 35/2 R x Q / R^9 + 15/2 R x u / R^7  (octupole)

with the moments of the group (exact for straight segments of direction l, midpoint m
relative to c; <> the mean along the segment)

    M0_i = sum Gamma l_i,  M1_ij = sum Gamma l_i m_j,  M2_ijk = sum Gamma l_i (m_j m_k + l_j l_k / 12),
    M3_ijkl = sum Gamma l_i <s_j s_k s_l> = sum Gamma l_i (m_j m_k m_l + (m_j l_k l_l + l_j m_k l_l + l_j l_k m_l) / 12),

N_ij = M2_ijk R_k, t_i = M2_ijj, q_i = M2_ijk R_j R_k, (M1 R)_i = M1_ij R_j,
W_ij = M3_ijkl R_k R_l, T_ij = M3_ijkk, Q_i = W_ij R_j, u_i = T_ij R_j, and the axial
vector w(X)_a = eps_abc X_cb. The truncation error falls as R^-6 (tests/cfd/test_treecode.py):
relative to the group's own velocity O((a/R)^4) for a group of radius a with a monopole, O((a/R)^3)
for closed rings, whose velocity falls as R^-3 (one ring at R = 4a: 1.0e-2, measured in a review
2026-12-24).
The octupole costs 7 % more time per step than the quadrupole alone at the same theta and
divides the error by 3.6; at theta = 0.5 it is about as accurate as the quadrupole at 0.4
(benchmark case: last-cycle forces within 6.6e-4 of the amplitude against 9.3e-4, cycle
means 8.2e-5 against 4.8e-5) and 10-15 % faster (single thread, CPU time).

Groups: a binary tree over the vertex rows of one lattice (cfd.biot_savart layout); a
leaf holds ``LEAF_ROWS`` rows of segments across the whole span. A target point takes a
node's expansion when R > a / theta (Barnes & Hut, Nature 324, 1986, opening criterion)
and otherwise opens it; leaves that are opened are summed segment by segment with the
regularised kernel. theta = 0 is the direct sum. Nodes across the whole span are wide (a wake of the benchmark's
0.15 m semi-span opens its leaves within 13 rows), yet narrower groups cost more: a tree per spanwise band of 3, 4
or 6 columns, the same segments, took 0.34, 0.30 and 0.25 s for the benchmark's 6 x 12 run against 0.22 s (measured
2026-12-25: each band's far part is one more expansion per point, and an expansion reads 78 moments).

Used for the velocity the wake induces (cfd/uvlm.py): at the wake vertices (convection),
at the collocation points (the known wake's part of the no-penetration condition) and at
the bound-segment midpoints (loads), where the wing's own segments are summed directly; the
convection of the free vertices takes the wing's rows in the same tree as its wake (cfd/uvlm.py).
The error this costs is measured in tests/cfd/test_treecode.py and benchmarks/uvlm.py.
"""

import numpy as np
from numba import njit, prange

from .biot_savart import CHUNK, FASTMATH, FOUR_PI, lattice_regularisation, scratch, segment_sum, vertex_vectors

LEAF_ROWS = 4  # vertex rows of segments per leaf (1, 2, 8: 13, 10 and 7 % slower on the benchmark, 2026-12-25)
# The 10 distinct index triples j <= k <= l of a third moment M3_i(jkl), in storage order.
M3_INDEX = ((0, 0, 0), (0, 0, 1), (0, 0, 2), (0, 1, 1), (0, 1, 2), (0, 2, 2), (1, 1, 1), (1, 1, 2), (1, 2, 2), (2, 2, 2))


@njit(cache=True)
def build_tree(n_rows, leaf_rows):
    """Nodes of a binary tree over vertex rows [0, n_rows): (row0, row1, left, right), children -1 at leaves.

    Node k covers the segments whose first vertex lies on rows [row0, row1); node 0 is the root.
    """
    n_leaves = max(1, (n_rows + leaf_rows - 1) // leaf_rows)
    size = 2 * n_leaves
    row0 = np.empty(size, np.int64)
    row1 = np.empty(size, np.int64)
    left = np.full(size, -1, np.int64)
    right = np.full(size, -1, np.int64)
    # iterative build: stack of (node, first leaf, last leaf + 1)
    stack = np.empty((size, 3), np.int64)
    stack[0, 0] = 0
    stack[0, 1] = 0
    stack[0, 2] = n_leaves
    top = 1
    count = 1
    while top > 0:
        top -= 1
        node = stack[top, 0]
        l0 = stack[top, 1]
        l1 = stack[top, 2]
        row0[node] = l0 * leaf_rows
        row1[node] = min(n_rows, l1 * leaf_rows)
        if l1 - l0 > 1:
            mid = (l0 + l1) // 2
            left[node] = count
            right[node] = count + 1
            stack[top, 0] = count
            stack[top, 1] = l0
            stack[top, 2] = mid
            stack[top + 1, 0] = count + 1
            stack[top + 1, 1] = mid
            stack[top + 1, 2] = l1
            top += 2
            count += 2
    return row0[:count], row1[:count], left[:count], right[:count]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def node_moments(x, y, z, g_s, g_c, n_cols, row0, row1, left, right):
    """Centre (k, 3), radius (k,), moments M0 (k, 3), M1 (k, 3, 3), M2 (k, 3, 3, 3) of every node, and of M3
    its 10 distinct components M3_i(jkl) (k, 3, 10) and the trace T_ij = M3_ijkk (k, 3, 3).

    The centre is the middle of the node's bounding box and the radius the largest distance
    from it to a vertex of the node's segments. Leaves sum their segments; a parent adds its
    children's moments moved to its own centre (d = c_child - c_parent, s' = s + d):
    M1'_ij = M1_ij + M0_i d_j, M2'_ijk = M2_ijk + M1_ij d_k + M1_ik d_j + M0_i d_j d_k,
    M3'_ijkl = M3_ijkl + (M2_ijk d_l + M2_ijl d_k + M2_ikl d_j)
               + (M1_ij d_k d_l + M1_ik d_j d_l + M1_il d_j d_k) + M0_i d_j d_k d_l.
    """
    k = row0.shape[0]
    nv = x.shape[0]
    n_rows = nv // n_cols
    centre = np.zeros((k, 3))
    radius = np.zeros(k)
    m0 = np.zeros((k, 3))
    m1 = np.zeros((k, 3, 3))
    m2 = np.zeros((k, 3, 3, 3))
    m3 = np.zeros((k, 3, 3, 3, 3))
    acc = np.empty((3, 20))
    prod = np.empty(20)
    # Children are numbered after their parents (build_tree), so a reverse sweep sees them first.
    for node in range(k - 1, -1, -1):
        v0 = row0[node] * n_cols
        v1 = min(row1[node] + 1, n_rows) * n_cols  # vertices: the row after the last holds chordwise ends
        lo0 = lo1 = lo2 = np.inf
        hi0 = hi1 = hi2 = -np.inf
        for v in range(v0, v1):
            lo0 = min(lo0, x[v])
            lo1 = min(lo1, y[v])
            lo2 = min(lo2, z[v])
            hi0 = max(hi0, x[v])
            hi1 = max(hi1, y[v])
            hi2 = max(hi2, z[v])
        c0 = 0.5 * (lo0 + hi0)
        c1 = 0.5 * (lo1 + hi1)
        c2 = 0.5 * (lo2 + hi2)
        centre[node, 0] = c0
        centre[node, 1] = c1
        centre[node, 2] = c2
        a2 = 0.0
        for v in range(v0, v1):
            a2 = max(a2, (x[v] - c0) ** 2 + (y[v] - c1) ** 2 + (z[v] - c2) ** 2)
        radius[node] = np.sqrt(a2)
        if left[node] >= 0:
            for child in (left[node], right[node]):
                d = centre[child] - centre[node]
                for i in range(3):
                    m0[node, i] += m0[child, i]
                    for j in range(3):
                        m1[node, i, j] += m1[child, i, j] + m0[child, i] * d[j]
                        for q in range(3):
                            m2[node, i, j, q] += (m2[child, i, j, q] + m1[child, i, j] * d[q] + m1[child, i, q] * d[j]
                                                  + m0[child, i] * d[j] * d[q])
                            for p in range(3):
                                m3[node, i, j, q, p] += (
                                    m3[child, i, j, q, p]
                                    + m2[child, i, j, q] * d[p] + m2[child, i, j, p] * d[q] + m2[child, i, q, p] * d[j]
                                    + m1[child, i, j] * d[q] * d[p] + m1[child, i, q] * d[j] * d[p]
                                    + m1[child, i, p] * d[j] * d[q] + m0[child, i] * d[j] * d[q] * d[p])
            continue
        # Per segment the 20 products [1, s_j, <s_j s_k>, <s_j s_k s_l>] (j <= k <= l), summed
        # with weight Gamma l_i into acc[i]: one contiguous (vectorised) loop per component.
        acc[:] = 0.0
        for kind in range(2):
            step = 1 if kind == 0 else n_cols
            end = min(row1[node] * n_cols, nv - step)
            g = g_s if kind == 0 else g_c
            for v in range(v0, end):
                gv = g[v]
                w = v + step
                l0 = x[w] - x[v]
                l1 = y[w] - y[v]
                l2 = z[w] - z[v]
                s0 = 0.5 * (x[v] + x[w]) - c0
                s1 = 0.5 * (y[v] + y[w]) - c1
                s2 = 0.5 * (z[v] + z[w]) - c2
                prod[0] = 1.0
                prod[1] = s0
                prod[2] = s1
                prod[3] = s2
                # second moments m_j m_k + l_j l_k / 12: 00, 11, 22, 01, 02, 12
                prod[4] = s0 * s0 + l0 * l0 / 12.0
                prod[5] = s1 * s1 + l1 * l1 / 12.0
                prod[6] = s2 * s2 + l2 * l2 / 12.0
                prod[7] = s0 * s1 + l0 * l1 / 12.0
                prod[8] = s0 * s2 + l0 * l2 / 12.0
                prod[9] = s1 * s2 + l1 * l2 / 12.0
                # third moments m_j m_k m_l + (m_j l_k l_l + l_j m_k l_l + l_j l_k m_l) / 12, in m3s order
                prod[10] = s0 * s0 * s0 + 0.25 * s0 * l0 * l0
                prod[11] = s0 * s0 * s1 + (2.0 * s0 * l0 * l1 + s1 * l0 * l0) / 12.0
                prod[12] = s0 * s0 * s2 + (2.0 * s0 * l0 * l2 + s2 * l0 * l0) / 12.0
                prod[13] = s0 * s1 * s1 + (2.0 * s1 * l0 * l1 + s0 * l1 * l1) / 12.0
                prod[14] = s0 * s1 * s2 + (s0 * l1 * l2 + s1 * l0 * l2 + s2 * l0 * l1) / 12.0
                prod[15] = s0 * s2 * s2 + (2.0 * s2 * l0 * l2 + s0 * l2 * l2) / 12.0
                prod[16] = s1 * s1 * s1 + 0.25 * s1 * l1 * l1
                prod[17] = s1 * s1 * s2 + (2.0 * s1 * l1 * l2 + s2 * l1 * l1) / 12.0
                prod[18] = s1 * s2 * s2 + (2.0 * s2 * l1 * l2 + s1 * l2 * l2) / 12.0
                prod[19] = s2 * s2 * s2 + 0.25 * s2 * l2 * l2
                g0 = gv * l0
                g1 = gv * l1
                g2 = gv * l2
                for c in range(20):
                    acc[0, c] += g0 * prod[c]
                    acc[1, c] += g1 * prod[c]
                    acc[2, c] += g2 * prod[c]
        for i in range(3):
            m0[node, i] = acc[i, 0]
            for j in range(3):
                m1[node, i, j] = acc[i, 1 + j]
                m2[node, i, j, j] = acc[i, 4 + j]
            m2[node, i, 0, 1] = acc[i, 7]
            m2[node, i, 0, 2] = acc[i, 8]
            m2[node, i, 1, 2] = acc[i, 9]
            for c in range(10):
                a, b, e = M3_INDEX[c]
                m3[node, i, a, b, e] = acc[i, 10 + c]
        for i in range(3):  # fill the symmetric entries from those with j <= k (<= l)
            m2[node, i, 1, 0] = m2[node, i, 0, 1]
            m2[node, i, 2, 0] = m2[node, i, 0, 2]
            m2[node, i, 2, 1] = m2[node, i, 1, 2]
            for j in range(3):
                for q in range(3):
                    for p in range(3):
                        a, b, c = min(j, q, p), j + q + p - min(j, q, p) - max(j, q, p), max(j, q, p)
                        m3[node, i, j, q, p] = m3[node, i, a, b, c]
    # For the expansion: the 10 distinct M3_i(jkl), j <= k <= l (M3_INDEX order), and T_ij = M3_ijkk.
    m3s = np.empty((k, 3, 10))
    t3 = np.empty((k, 3, 3))
    for node in range(k):
        for i in range(3):
            for c in range(10):
                a, b, e = M3_INDEX[c]
                m3s[node, i, c] = m3[node, i, a, b, e]
            for j in range(3):
                t3[node, i, j] = m3[node, i, j, 0, 0] + m3[node, i, j, 1, 1] + m3[node, i, j, 2, 2]
    return centre, radius, m0, m1, m2, m3s, t3


@njit(cache=True, fastmath=FASTMATH, inline="always", error_model="numpy")
def _expansion(px, py, pz, node, centre, m0, m1, m2, m3s, t3):
    """4 pi v at P of one node's expansion (module doc), written as R x b + w(X) with
    b = -M0 / R^3 + (3/2 t - 3 M1 R) / R^5 + 15/2 (u - q) / R^7 - 35/2 Q / R^9 and
    X = M1 / R^3 + (3 N - 3/2 T) / R^5 + 15/2 W / R^7."""
    rx = px - centre[node, 0]
    ry = py - centre[node, 1]
    rz = pz - centre[node, 2]
    inv2 = 1.0 / (rx * rx + ry * ry + rz * rz)
    inv3 = inv2 * np.sqrt(inv2)
    inv5 = inv3 * inv2
    inv7 = inv5 * inv2
    inv9 = inv7 * inv2
    xx = rx * rx
    yy = ry * ry
    zz = rz * rz
    xy2 = 2.0 * rx * ry
    xz2 = 2.0 * rx * rz
    yz2 = 2.0 * ry * rz
    bx = 0.0
    by = 0.0
    bz = 0.0
    # X_ij (i != j) enters w(X) = (X_21 - X_12, X_02 - X_20, X_10 - X_01)
    x01 = x02 = x10 = x12 = x20 = x21 = 0.0
    for i in range(3):
        # W_ij = M3_ijkl R_k R_l from the distinct components
        w0 = (m3s[node, i, 0] * xx + m3s[node, i, 1] * xy2 + m3s[node, i, 2] * xz2
              + m3s[node, i, 3] * yy + m3s[node, i, 4] * yz2 + m3s[node, i, 5] * zz)
        w1 = (m3s[node, i, 1] * xx + m3s[node, i, 3] * xy2 + m3s[node, i, 4] * xz2
              + m3s[node, i, 6] * yy + m3s[node, i, 7] * yz2 + m3s[node, i, 8] * zz)
        w2 = (m3s[node, i, 2] * xx + m3s[node, i, 4] * xy2 + m3s[node, i, 5] * xz2
              + m3s[node, i, 7] * yy + m3s[node, i, 8] * yz2 + m3s[node, i, 9] * zz)
        n0 = m2[node, i, 0, 0] * rx + m2[node, i, 0, 1] * ry + m2[node, i, 0, 2] * rz
        n1 = m2[node, i, 1, 0] * rx + m2[node, i, 1, 1] * ry + m2[node, i, 1, 2] * rz
        n2 = m2[node, i, 2, 0] * rx + m2[node, i, 2, 1] * ry + m2[node, i, 2, 2] * rz
        m1r = m1[node, i, 0] * rx + m1[node, i, 1] * ry + m1[node, i, 2] * rz
        t = m2[node, i, 0, 0] + m2[node, i, 1, 1] + m2[node, i, 2, 2]
        q = n0 * rx + n1 * ry + n2 * rz
        qq = w0 * rx + w1 * ry + w2 * rz
        u = t3[node, i, 0] * rx + t3[node, i, 1] * ry + t3[node, i, 2] * rz
        b = -m0[node, i] * inv3 + (1.5 * t - 3.0 * m1r) * inv5 + 7.5 * (u - q) * inv7 - 17.5 * qq * inv9
        y0 = m1[node, i, 0] * inv3 + (3.0 * n0 - 1.5 * t3[node, i, 0]) * inv5 + 7.5 * w0 * inv7
        y1 = m1[node, i, 1] * inv3 + (3.0 * n1 - 1.5 * t3[node, i, 1]) * inv5 + 7.5 * w1 * inv7
        y2 = m1[node, i, 2] * inv3 + (3.0 * n2 - 1.5 * t3[node, i, 2]) * inv5 + 7.5 * w2 * inv7
        if i == 0:
            bx = b
            x01 = y1
            x02 = y2
        elif i == 1:
            by = b
            x10 = y0
            x12 = y2
        else:
            bz = b
            x20 = y0
            x21 = y1
    return (ry * bz - rz * by + x21 - x12, rz * bx - rx * bz + x02 - x20, rx * by - ry * bx + x10 - x01)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _direct_run(px, py, pz, x, y, z, g_s, g_c, eps_s, eps_c, n_cols, row0, row1, rx, ry, rz, rn):
    """4 pi v at P of the segments starting on vertex rows [row0, row1), summed directly."""
    nv = x.shape[0]
    v0 = row0 * n_cols
    v1 = min(row1 + 1, nv // n_cols) * n_cols  # the row after the run holds chordwise ends
    n_span = min(row1 * n_cols, nv - 1) - v0
    n_chord = min(row1 * n_cols, nv - n_cols) - v0
    # Views from v0, so that the loops index from a literal 0: numba then knows the indices
    # are not negative and drops its wrap-around test (a runtime start made the loops 4x slower).
    xs, ys, zs = x[v0:v1], y[v0:v1], z[v0:v1]
    vertex_vectors(px, py, pz, xs, ys, zs, rx, ry, rz, rn)
    sx, sy, sz = segment_sum(0, n_span, 1, g_s[v0:], eps_s[v0:], rx, ry, rz, rn)
    cx, cy, cz = segment_sum(0, n_chord, n_cols, g_c[v0:], eps_c[v0:], rx, ry, rz, rn)
    return sx + cx, sy + cy, sz + cz


@njit(cache=True, fastmath=FASTMATH, inline="always", error_model="numpy")
def _tree_point(px, py, pz, x, y, z, g_s, g_c, eps_s, eps_c, n_cols, tree, moments, theta, stack, near, rx, ry, rz, rn):
    """4 pi v at P from the lattice through the tree.

    Opened leaves are merged into runs of adjacent rows and summed directly over each run, so
    the direct part keeps the long contiguous loops of the plain lattice kernel.
    """
    row0, row1, left, right = tree
    centre, radius, m0, m1, m2, m3s, t3 = moments
    ux = 0.0
    uy = 0.0
    uz = 0.0
    stack[0] = 0
    top = 1
    n_near = 0
    while top > 0:
        top -= 1
        node = stack[top]
        # Elements, not row views: a view per visit costs reference counting (measured 3x slower).
        d2 = (px - centre[node, 0]) ** 2 + (py - centre[node, 1]) ** 2 + (pz - centre[node, 2]) ** 2
        a = radius[node]
        if a * a < theta * theta * d2:
            vx, vy, vz = _expansion(px, py, pz, node, centre, m0, m1, m2, m3s, t3)
            ux += vx
            uy += vy
            uz += vz
        elif left[node] >= 0:
            stack[top] = left[node]  # right child on top: leaves come in descending rows
            stack[top + 1] = right[node]
            top += 2
        elif n_near > 0 and near[n_near - 1, 0] == row1[node]:
            near[n_near - 1, 0] = row0[node]
        else:
            near[n_near, 0] = row0[node]
            near[n_near, 1] = row1[node]
            n_near += 1
    for k in range(n_near):
        sx, sy, sz = _direct_run(px, py, pz, x, y, z, g_s, g_c, eps_s, eps_c, n_cols, near[k, 0], near[k, 1],
                                 rx, ry, rz, rn)
        ux += sx
        uy += sy
        uz += sz
    return ux, uy, uz


def tree_velocity(points, x, y, z, g_span, g_chord, n_cols, core_radius, mirror, theta):
    """Velocity [m/s] at ``points`` of a lattice with one core radius [m] on every segment, by the treecode.

    Same arguments as :func:`cfd.biot_savart.lattice_velocity` (image added with ``mirror``);
    ``theta``: opening ratio (node radius / distance) below which a node's expansion is used.
    """
    eps_s, eps_c = lattice_regularisation(x, y, z, n_cols, 0, core_radius, core_radius)
    return regularised_tree_velocity(points, x, y, z, g_span, g_chord, eps_s, eps_c, n_cols, mirror, theta)


def lattice_tree(x, y, z, g_span, g_chord, n_cols):
    """(tree, moments) of a lattice: the binary tree over its vertex rows and its nodes' multipole moments, the serial
    part of a treecode sum, to be kept for sums at several sets of points (:func:`regularised_tree_velocity`)."""
    tree = build_tree(x.shape[0] // n_cols, LEAF_ROWS)
    return tree, node_moments(x, y, z, g_span, g_chord, n_cols, *tree)


def regularised_tree_velocity(points, x, y, z, g_span, g_chord, eps_s, eps_c, n_cols, mirror, theta, tree=None):
    """:func:`tree_velocity` with the segments' regularisations given (cores that grow with the wake's age);
    ``tree``: the lattice's :func:`lattice_tree`, when kept from an earlier sum (made here otherwise)."""
    tree, moments = lattice_tree(x, y, z, g_span, g_chord, n_cols) if tree is None else tree
    return _tree_sum(points, x, y, z, g_span, g_chord, eps_s, eps_c, n_cols, mirror, theta, tree, moments)


@njit(cache=True, fastmath=FASTMATH, parallel=True, error_model="numpy")
def _tree_sum(points, x, y, z, g_span, g_chord, eps_s, eps_c, n_cols, mirror, theta, tree, moments):
    """4 pi v -> v at ``points`` through ``tree`` and its ``moments`` (see tree_velocity)."""
    nv = x.shape[0]
    m = points.shape[0]
    out = np.empty((m, 3))
    for chunk in prange((m + CHUNK - 1) // CHUNK):
        rx, ry, rz, rn = scratch(nv)
        stack = np.empty(tree[0].shape[0] + 2, np.int64)
        near = np.empty((tree[0].shape[0], 2), np.int64)
        for i in range(chunk * CHUNK, min(m, (chunk + 1) * CHUNK)):
            ux = 0.0
            uy = 0.0
            uz = 0.0
            for image in range(2 if mirror else 1):
                sy = 1.0 - 2.0 * image
                vx, vy, vz = _tree_point(points[i, 0], sy * points[i, 1], points[i, 2], x, y, z, g_span, g_chord,
                                         eps_s, eps_c, n_cols, tree, moments, theta, stack, near, rx, ry, rz, rn)
                ux += vx
                uy += sy * vy
                uz += vz
            out[i, 0] = ux / FOUR_PI
            out[i, 1] = uy / FOUR_PI
            out[i, 2] = uz / FOUR_PI
    return out
