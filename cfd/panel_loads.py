"""Panel loads of a vortex-ring lattice from its segment strengths (numba).

Katz & Plotkin, Low-Speed Aerodynamics (2nd ed.), sec. 13.12: Kutta-Joukowski on every
bound segment, F_s = rho Gamma_s (V_s x l_s) with V_s = V_inf + v_induced - V_segment the
velocity relative to the segment at its midpoint, plus the unsteady term of the pressure
jump, rho dPhi/dt A n per panel (eq. 13.148), dPhi/dt the rate of the panel's own potential jump
(:func:`panel_jump_rate`). Spanwise segment row r's load goes to panel
row r (the trailing-edge row's to the last panel row); a chordwise segment's load is split
equally between the panels on either side (all of it to the one panel at a wing edge).
Moments about ``ref`` at the segment midpoints and, for the unsteady term, the panel
centroids. With ``mirror`` the image wing's loads (S F at S r, S = diag(1, -1, 1)) are
added to the totals. Units: N, N m, Pa.

Leading-edge suction efficiency (``suction_efficiency`` eta_s < 1; DeLaurier, Aeronaut. J. 97,
1993, the suction efficiency of his modified strip theory; Polhamus, NASA TN D-3767, 1966, the
suction analogy): the leading-edge suction of thin-airfoil theory is the in-plane force of the
Kutta-Joukowski forces on the spanwise bound segments, P = F - (F.n) n (a flat plate's pressure
acts normal to it; in a vortex lattice each bound vortex carries its share of the suction, rho
Gamma times the normal relative velocity). F is normal to its segment, so P is too: on a swept
segment (sweep Lambda) the suction acts normal to the edge, as in Polhamus's analogy, with
|P| = T / cos(Lambda), T = P.t its chordwise part (t the panel's forward chordwise direction).
Of each segment's P pointing forward (P.t > 0) only eta_s P is kept, and the lost (1 - eta_s) |P|
is turned normal to the panel, on the side of the segment's own normal force (the vortex lift of
the analogy): F' = F + (1 - eta_s) (sign(F.n) |P| n - P). eta_s = 1 is the attached flow (no
change, bit for bit); an aft in-plane component (no suction) is left alone. Before 2026-12-24
only T was turned (a review found it: a swept wing kept the suction's spanwise part, T tan(Lambda),
in plane at eta_s = 0, and gained T instead of Polhamus's T / cos(Lambda) of normal force,
tests/cfd/test_suction.py); on the dove's quarter-elliptic wing, whose bound rows sweep only near the
tip, the change moved the rigid wing's mean lift by 0.07 % (cases/dove-rigid.toml, measured). The
chordwise segments' in-plane forces (the side edges' suction, on a rectangle of aspect ratio 6 a
quarter of the leading edge's) are kept: eta_s is the leading edge's. The correction acts where the
segment force acts, so the moments and vertex loads below include it.

Leading-edge shedding (cfd.leading_edge, cfd.uvlm): on a thin surface the pressure acts normal to it, and the only
in-plane (chordwise) force is the leading edge's suction, rho pi U^2 c A0^2 per unit span in thin-airfoil theory (the
LDVM's C_s = 2 pi A0^2). A strip that sheds holds A0 at the critical LESP, and its new vortex sheet lies within a
panel of the surface, where the in-plane Kutta-Joukowski forces of the lumped bound vortices are no longer that
suction. On such a strip (``separated``) the spanwise segments keep their forces' normal parts only (before
2026-12-24 also their in-plane spanwise parts, the suction's share normal to a swept segment, as the suction
efficiency did); the solver adds the suction of the held A0 at the leading edge (cfd.uvlm). On the LDVM's case 1
(tests/cfd/test_lesp.py) the drag while the angle is held at 25 deg is then 0.76 against the CFD's 0.79 (0.71 with the
lattice's own in-plane forces).

The same loads lumped at the lattice vertices (what a structure sees, ``coupling``): a
segment's force half to each of its two ring vertices, each ring vertex's share to the
lattice vertices it is an affine combination of (ring row i < nc is 0.75 v_i + 0.25 v_i+1,
the last one 1.25 v_nc - 0.25 v_nc-1, ``cfd.uvlm.ring_lattice``), and a panel's unsteady
force a quarter to each corner (the centroid is their mean). Every split puts the force
at the point it acts through as an affine combination, so the vertex loads have exactly
the total force and the total moment about any point of the segment and panel loads.
"""

import numpy as np
from numba import njit


def panel_jump_rate(ring_rate: np.ndarray, upstream_rate: np.ndarray | None = None) -> np.ndarray:
    """The rate of each panel's own potential jump [m^2/s^2] (nc, ns), the unsteady term's dPhi/dt on it, from the
    rings' dGamma/dt (nc, ns) (row 0 at the leading edge).

    Ring i begins at its panel's quarter chord (cfd.uvlm.ring_lattice), so the potential jump on panel i is the jump
    of ring i - 1 over its first quarter and ring i's over the rest: dPhi_i/dt = (dGamma_i-1/dt + 3 dGamma_i/dt) / 4,
    by area exactly on any planar panel whose chordwise edges are parallel (every planform of cfd.geometry's). Ahead
    of the first bound row the jump is ``upstream_rate``'s (ns,), a leading-edge sheet's tied ring (cfd.uvlm), or
    none: 0 in attached flow. Katz & Plotkin's eq. 13.148 takes dGamma_i/dt over the whole panel, which counts ring i's
    strip a quarter panel behind the trailing edge and none of the surface's first quarter: an error in the unsteady
    lift of the order of the chordwise panel, dGamma_TE/dt dc/4 (on a plunging plate of 8 chordwise panels at k = 1,
    10.1 % against Theodorsen; 6.5 % with the panel's own jump, docs/verification.md)."""
    rate = 0.75 * np.asarray(ring_rate, dtype=float)
    rate[1:] += 0.25 * ring_rate[:-1]
    if upstream_rate is not None:
        rate[0] += 0.25 * upstream_rate
    return rate


@njit(cache=True, inline="always")
def _cross(ax, ay, az, bx, by, bz):
    return ay * bz - az * by, az * bx - ax * bz, ax * by - ay * bx


@njit(cache=True)
def panel_loads(rings, ring_vel, area_vectors, centroids, g_span, g_chord, v_span, v_chord, vinf, dgdt, rho, ref,
                mirror, suction_efficiency, separated):
    """Loads of one surface.

    rings, ring_vel: ring-lattice vertices and their velocities (nc + 1, ns + 1, 3) [m, m/s];
    area_vectors, centroids: of the panels (nc, ns, 3) [m^2, m] (cfd.geometry); g_span
    (nc + 1, ns), g_chord (nc, ns + 1): net segment strengths [m^2/s]; v_span (nc + 1, ns, 3),
    v_chord (nc, ns + 1, 3): induced velocity at the segment midpoints [m/s]; vinf (3,) air
    velocity [m/s]; dgdt (nc, ns) the panels' dPhi/dt [m^2/s^2] (panel_jump_rate); rho [kg/m^3]; ref (3,) moment
    reference [m]; suction_efficiency eta_s in [0, 1] (module docstring; 1: attached flow); separated (ns,): true on
    the strips that shed from their leading edge (module docstring).

    Returns panel forces (nc, ns, 3), the pressure jump along the normal F.A / |A|^2 (nc, ns),
    the total force (3,) and moment (3,), and the loads lumped at the lattice vertices
    (nc + 1, ns + 1, 3) (module docstring; this surface only, without the image).
    """
    nc = g_chord.shape[0]
    ns = g_span.shape[1]
    pf = np.zeros((nc, ns, 3))
    dp = np.empty((nc, ns))
    force = np.zeros(3)
    moment = np.zeros(3)
    ring_f = np.zeros((nc + 1, ns + 1, 3))  # segment loads at the ring vertices
    vf = np.zeros((nc + 1, ns + 1, 3))
    for r in range(nc + 1):  # spanwise segments
        p = min(r, nc - 1)
        for j in range(ns):
            lx = rings[r, j + 1, 0] - rings[r, j, 0]
            ly = rings[r, j + 1, 1] - rings[r, j, 1]
            lz = rings[r, j + 1, 2] - rings[r, j, 2]
            vx = v_span[r, j, 0] + vinf[0] - 0.5 * (ring_vel[r, j, 0] + ring_vel[r, j + 1, 0])
            vy = v_span[r, j, 1] + vinf[1] - 0.5 * (ring_vel[r, j, 1] + ring_vel[r, j + 1, 1])
            vz = v_span[r, j, 2] + vinf[2] - 0.5 * (ring_vel[r, j, 2] + ring_vel[r, j + 1, 2])
            cx, cy, cz = _cross(vx, vy, vz, lx, ly, lz)
            k = rho * g_span[r, j]
            fx, fy, fz = k * cx, k * cy, k * cz
            if suction_efficiency < 1.0:
                fx, fy, fz = _suction_corrected(fx, fy, fz, rings, area_vectors, p, j, suction_efficiency)
            if separated[j]:
                fx, fy, fz = _normal_only(fx, fy, fz, rings, area_vectors, p, j)
            pf[p, j, 0] += fx
            pf[p, j, 1] += fy
            pf[p, j, 2] += fz
            for q in (j, j + 1):
                ring_f[r, q, 0] += 0.5 * fx
                ring_f[r, q, 1] += 0.5 * fy
                ring_f[r, q, 2] += 0.5 * fz
            _moment(moment, 0.5 * (rings[r, j, 0] + rings[r, j + 1, 0]), 0.5 * (rings[r, j, 1] + rings[r, j + 1, 1]),
                    0.5 * (rings[r, j, 2] + rings[r, j + 1, 2]), fx, fy, fz, ref, mirror)
    for r in range(nc):  # chordwise segments
        for j in range(ns + 1):
            lx = rings[r + 1, j, 0] - rings[r, j, 0]
            ly = rings[r + 1, j, 1] - rings[r, j, 1]
            lz = rings[r + 1, j, 2] - rings[r, j, 2]
            vx = v_chord[r, j, 0] + vinf[0] - 0.5 * (ring_vel[r, j, 0] + ring_vel[r + 1, j, 0])
            vy = v_chord[r, j, 1] + vinf[1] - 0.5 * (ring_vel[r, j, 1] + ring_vel[r + 1, j, 1])
            vz = v_chord[r, j, 2] + vinf[2] - 0.5 * (ring_vel[r, j, 2] + ring_vel[r + 1, j, 2])
            cx, cy, cz = _cross(vx, vy, vz, lx, ly, lz)
            k = rho * g_chord[r, j]
            w = 1.0 if j == 0 or j == ns else 0.5  # share of each neighbouring panel
            for q in (j - 1, j):
                if 0 <= q < ns:
                    pf[r, q, 0] += w * k * cx
                    pf[r, q, 1] += w * k * cy
                    pf[r, q, 2] += w * k * cz
            for q in (r, r + 1):
                ring_f[q, j, 0] += 0.5 * k * cx
                ring_f[q, j, 1] += 0.5 * k * cy
                ring_f[q, j, 2] += 0.5 * k * cz
            _moment(moment, 0.5 * (rings[r, j, 0] + rings[r + 1, j, 0]), 0.5 * (rings[r, j, 1] + rings[r + 1, j, 1]),
                    0.5 * (rings[r, j, 2] + rings[r + 1, j, 2]), k * cx, k * cy, k * cz, ref, mirror)
    for i in range(nc):  # panels: unsteady term, pressure jump
        for j in range(ns):
            ax = area_vectors[i, j, 0]
            ay = area_vectors[i, j, 1]
            az = area_vectors[i, j, 2]
            fu = rho * dgdt[i, j]
            pf[i, j, 0] += fu * ax
            pf[i, j, 1] += fu * ay
            pf[i, j, 2] += fu * az
            _moment(moment, centroids[i, j, 0], centroids[i, j, 1], centroids[i, j, 2], fu * ax, fu * ay, fu * az,
                    ref, mirror)
            dp[i, j] = (pf[i, j, 0] * ax + pf[i, j, 1] * ay + pf[i, j, 2] * az) / (ax * ax + ay * ay + az * az)
            for c in range(3):
                force[c] += pf[i, j, c]
                quarter = 0.25 * fu * area_vectors[i, j, c]
                vf[i, j, c] += quarter
                vf[i, j + 1, c] += quarter
                vf[i + 1, j, c] += quarter
                vf[i + 1, j + 1, c] += quarter
    for r in range(nc + 1):  # ring vertices -> lattice vertices (cfd.uvlm.ring_lattice)
        lo, hi, w_lo, w_hi = (r, r + 1, 0.75, 0.25) if r < nc else (nc, nc - 1, 1.25, -0.25)
        for j in range(ns + 1):
            for c in range(3):
                vf[lo, j, c] += w_lo * ring_f[r, j, c]
                vf[hi, j, c] += w_hi * ring_f[r, j, c]
    if mirror:
        force[0] *= 2.0
        force[1] = 0.0
        force[2] *= 2.0
    return pf, dp, force, moment, vf


@njit(cache=True, inline="always")
def _panel_axes(rings, area_vectors, p, j):
    """Unit normal n and forward chordwise direction t of panel (p, j): from its trailing-edge side to its
    leading-edge side, in the panel's plane."""
    ax = area_vectors[p, j, 0]
    ay = area_vectors[p, j, 1]
    az = area_vectors[p, j, 2]
    a = np.sqrt(ax * ax + ay * ay + az * az)
    nx, ny, nz = ax / a, ay / a, az / a
    dx = 0.5 * (rings[p, j, 0] + rings[p, j + 1, 0] - rings[p + 1, j, 0] - rings[p + 1, j + 1, 0])
    dy = 0.5 * (rings[p, j, 1] + rings[p, j + 1, 1] - rings[p + 1, j, 1] - rings[p + 1, j + 1, 1])
    dz = 0.5 * (rings[p, j, 2] + rings[p, j + 1, 2] - rings[p + 1, j, 2] - rings[p + 1, j + 1, 2])
    dn = dx * nx + dy * ny + dz * nz
    tx, ty, tz = dx - dn * nx, dy - dn * ny, dz - dn * nz
    t = np.sqrt(tx * tx + ty * ty + tz * tz)
    return nx, ny, nz, tx / t, ty / t, tz / t


@njit(cache=True, inline="always")
def _suction_corrected(fx, fy, fz, rings, area_vectors, p, j, eta):
    """The force of a spanwise segment on panel (p, j) with its leading-edge suction scaled by eta and the lost
    part turned normal to the panel, on the side of the force's normal component (module docstring)."""
    nx, ny, nz, tx, ty, tz = _panel_axes(rings, area_vectors, p, j)
    if fx * tx + fy * ty + fz * tz <= 0.0:  # an aft in-plane force is no leading-edge suction
        return fx, fy, fz
    normal = fx * nx + fy * ny + fz * nz
    px, py, pz = fx - normal * nx, fy - normal * ny, fz - normal * nz  # in plane: normal to the segment
    suction = np.sqrt(px * px + py * py + pz * pz)
    side = 1.0 if normal >= 0.0 else -1.0
    k = 1.0 - eta
    return fx + k * (side * suction * nx - px), fy + k * (side * suction * ny - py), fz + k * (side * suction * nz - pz)


@njit(cache=True, inline="always")
def _normal_only(fx, fy, fz, rings, area_vectors, p, j):
    """The force of a spanwise segment on panel (p, j) without its in-plane part (a strip shedding from its leading
    edge: its in-plane force is the leading edge's suction alone, normal to a swept segment as to a straight one;
    module docstring)."""
    nx, ny, nz, _, _, _ = _panel_axes(rings, area_vectors, p, j)
    normal = fx * nx + fy * ny + fz * nz
    return normal * nx, normal * ny, normal * nz


@njit(cache=True, inline="always")
def _moment(moment, px, py, pz, fx, fy, fz, ref, mirror):
    """moment += (p - ref) x F, and with ``mirror`` the image load S F at S p as well."""
    rx = px - ref[0]
    ry = py - ref[1]
    rz = pz - ref[2]
    moment[0] += ry * fz - rz * fy
    moment[1] += rz * fx - rx * fz
    moment[2] += rx * fy - ry * fx
    if mirror:
        ry = -py - ref[1]
        moment[0] += ry * fz - rz * (-fy)
        moment[1] += rz * fx - rx * fz
        moment[2] += rx * (-fy) - ry * fx
