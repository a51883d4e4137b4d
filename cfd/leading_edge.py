"""Leading-edge suction parameter (LESP) of a vortex-ring lattice and the strengths of the leading-edge vortex shed
to hold it (numpy; the sheet itself lives in cfd.uvlm).

Ramesh, Gopalarathnam, Granlund, Ol & Edwards, J. Fluid Mech. 751 (2014) 500-538 (the LDVM): the leading-edge
suction parameter is A0, the coefficient of the leading-edge singularity of thin-airfoil theory. While |A0| stays
below a critical value (a property of the leading-edge shape and the Reynolds number) the flow stays attached at the
leading edge; beyond it vorticity is shed from the leading edge at the rate that holds |A0| at the critical value.

A0 from a lattice strip. Thin-airfoil theory's bound vorticity, with x = c (1 - cos theta) / 2 from the leading edge,

    gamma(theta) = 2 U [A0 (1 + cos theta) / sin theta + sum_n An sin(n theta)],

has the singular leading-edge term A0 alone near the leading edge: the first chordwise panel's circulation is
proportional to A0 (to O(An theta1^3)). In the lattice it is the first panel's bound circulation Gamma_1: the first
ring's strength less that of the leading-edge ring tied to the surface at this step, the two sharing the panel's
one bound spanwise vortex, the first ring's leading segment (cfd.uvlm).
The factor between them is the lattice's own: a flat plate at incidence alpha has A0 = alpha exactly, so

    A0 = Gamma_1 / (U c g1),

with g1 the first panel's circulation in the 2-D lumped-vortex solution (vortex at each panel's quarter chord, no
penetration at its three-quarter chord: the lattice's rule) of a flat plate at unit incidence, U = c = 1, on the
strip's own chordwise stations (:func:`first_panel_circulation`). The continuous integral of gamma over the panel,
U c A0 (theta1 + sin theta1) with cos theta1 = 1 - 2 dx / c, is not the lattice's: a lumped vortex carries 0.898 (4
uniform panels) to 0.887 (48) of it, tending to sqrt(pi)/2, so that integral would read A0 11 % low. U is the strip's
airspeed: the magnitude of the air's velocity relative to the strip's leading-edge midpoint, not below the flight
speed (the flight speed in the LDVM's pitch-about-the-leading-edge cases; the local flapping airspeed on a flapping
wing); c the strip's chord.
Sign: that of the lattice's ring circulation (positive: a wing at positive incidence).

Checked (tests/cfd/test_lesp.py): a flat plate of thin-airfoil theory has A0 = Cl / (2 pi); the mid-span
strip of a high-aspect-ratio steady lattice gives that within 1 %. Before the LDVM's case 1 sheds, the strip's LESP
follows the LDVM's within 0.007.
"""

from __future__ import annotations

import numpy as np
from numba import njit


def first_panel_circulation(stations: np.ndarray) -> np.ndarray:
    """g1 (...,): the first panel's circulation of the 2-D lumped-vortex flat plate at unit incidence (U = c = 1)
    on chordwise ``stations`` (..., nc + 1) from 0 (leading edge) to 1 (module docstring). The definition, for any
    stations; the solver's per-step use is the same system solved in :func:`strip_geometry`'s compiled loop."""
    dx = np.diff(stations, axis=-1)
    vortex = stations[..., :-1] + 0.25 * dx
    colloc = stations[..., :-1] + 0.75 * dx
    influence = 1.0 / (2.0 * np.pi * (colloc[..., :, None] - vortex[..., None, :]))  # downwash per unit circulation
    return np.linalg.solve(influence, np.ones(colloc.shape)[..., None])[..., 0, 0]


def strip_geometry(vertices: np.ndarray, vertex_velocities: np.ndarray, freestream: np.ndarray):
    """(chord c [m], g1 [-], airspeed U [m/s]) of every spanwise strip (ns,) of a lattice (nc + 1, ns + 1, 3).

    c: leading- to trailing-edge distance at mid-strip; g1: :func:`first_panel_circulation` on the strip's
    chordwise stations (its vertices' projections on the chord line); U: |V_air - V_le| at the leading edge's
    midpoint, but not below the flight speed |V_air| (module docstring: where the flapping velocity cancels the
    flight speed, near the hinge at stroke reversal, the local speed goes to 0 and A0 would grow without bound;
    in hover, V_air = 0, nothing bounds it). Every solve computes it (the LESP is reported in attached flow too),
    so it is one compiled loop over the strips (tests/cfd/test_lesp.py checks it against the numpy definition).
    """
    return _strip_geometry(np.ascontiguousarray(vertices, dtype=np.float64),
                           np.ascontiguousarray(vertex_velocities, dtype=np.float64),
                           np.ascontiguousarray(freestream, dtype=np.float64))


@njit(cache=True, error_model="numpy")
def _strip_geometry(vertices, vertex_velocities, freestream):
    n_rows, n_cols = vertices.shape[0], vertices.shape[1]
    nc, ns = n_rows - 1, n_cols - 1
    chord = np.empty(ns)
    g1 = np.empty(ns)
    speed = np.empty(ns)
    mid = np.empty((n_rows, 3))
    stations = np.empty(n_rows)
    influence = np.empty((nc, nc))
    rhs = np.empty(nc)
    flight = np.sqrt(freestream[0] ** 2 + freestream[1] ** 2 + freestream[2] ** 2)
    for j in range(ns):
        for i in range(n_rows):
            for k in range(3):
                mid[i, k] = 0.5 * (vertices[i, j, k] + vertices[i, j + 1, k])
        line = mid[nc] - mid[0]
        c2 = line[0] ** 2 + line[1] ** 2 + line[2] ** 2
        chord[j] = np.sqrt(c2)
        for i in range(n_rows):
            stations[i] = ((mid[i, 0] - mid[0, 0]) * line[0] + (mid[i, 1] - mid[0, 1]) * line[1]
                           + (mid[i, 2] - mid[0, 2]) * line[2]) / c2
        # the lumped-vortex plate at unit incidence on these stations (first_panel_circulation)
        for r in range(nc):
            colloc = stations[r] + 0.75 * (stations[r + 1] - stations[r])
            for q in range(nc):
                vortex = stations[q] + 0.25 * (stations[q + 1] - stations[q])
                influence[r, q] = 1.0 / (2.0 * np.pi * (colloc - vortex))
            rhs[r] = 1.0
        g1[j] = np.linalg.solve(influence, rhs)[0]
        air = 0.0
        for k in range(3):
            d = freestream[k] - 0.5 * (vertex_velocities[0, j, k] + vertex_velocities[0, j + 1, k])
            air += d * d
        speed[j] = max(np.sqrt(air), flight)
    return chord, g1, speed


def suction_scale(chord: np.ndarray, g1: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """U c g1 [m^2/s]: the first panel's bound circulation per unit A0 (module docstring)."""
    return speed * chord * g1


def lesp(first_panel_circulation: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """A0 = Gamma_1 / (U c g1) per strip [-]; 0 on a strip with no airspeed."""
    out = np.zeros_like(first_panel_circulation)
    np.divide(first_panel_circulation, scale, out=out, where=scale > 0.0)
    return out


def shed_strengths(first_ring: np.ndarray, response: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Strengths b [m^2/s] of the leading-edge rings tied to the shedding strips so that their first panels carry
    ``target`` (the critical LESP's circulation, with the sign of the LESP).

    The ring strengths solved without shedding are gamma0; shedding b changes them by -G b (G = A^-1 B, B the tied
    rings' influence on the normal velocity at the collocation points), and a strip's first-panel circulation is its
    first ring's strength less its own tied ring's: gamma0_s - (G b)_s - b_s = target_s, i.e.
    (I + G_SS) b = gamma0_S - target. ``first_ring``: gamma0 of the shedding strips' first rings (k,);
    ``response``: G_SS (k, k), the first rings' response to unit tied strengths.
    """
    k = first_ring.shape[0]
    return np.linalg.solve(np.eye(k) + response, first_ring - target)


def compact_sheet(gamma: np.ndarray):
    """(rows, rings) to keep of a leading-edge sheet of rings ``gamma`` (R, ns), oldest first, on R + 1 vertex rows,
    so that a wing that stops shedding does not grow its sheet: leading (oldest) all-zero rings go with their rows,
    and where the two newest rings are equal on every strip (no vorticity left the leading edge in the step: the row
    between them carries none) that row goes and they become one ring. With nothing shed at all only the newest row is
    kept (the next step's tied rings start from it)."""
    n = gamma.shape[0]
    zero = ~np.any(gamma != 0.0, axis=1)
    if zero.all():
        return np.array([n]), np.arange(0)
    first = int(np.argmax(~zero))
    rows, rings = np.arange(first, n + 1), np.arange(first, n)
    if n - first >= 2 and np.array_equal(gamma[-1], gamma[-2]):
        rows = np.r_[rows[:-2], rows[-1]]
        rings = rings[:-1]
    return rows, rings
