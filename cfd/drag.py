"""Parasite drag added to the inviscid UVLM loads (a documented engineering model).

The UVLM is inviscid; trim in X needs a viscous drag. Two parts:

1. Body: D_body = 1/2 rho |V|^2 CdS along the air velocity relative to the body
   (V = freestream in body axes), acting at the CG (no moment).
2. Wing skin friction, panel by panel, from the local relative velocity of the panel
   (air velocity minus panel velocity, the component tangent to the panel; the
   induced velocity is neglected), both faces wetted:

       F = 1/2 rho |V_t| V_t C_f (2 A),   Re = |V_t| c / nu,

   with c the local chord of the panel's strip and the flat-plate mean friction
   coefficient C_f = 1.328 / sqrt(Re) (Blasius, laminar) or 0.074 / Re^0.2
   (Prandtl, turbulent; Schlichting, Boundary-Layer Theory, ch. 2 and 21). The force
   acts at the panel centroid, along the local relative velocity.
"""

from __future__ import annotations

import numpy as np
from numba import njit

FRICTION_MODELS = ("laminar", "turbulent", "none")


def friction_coefficient(reynolds: np.ndarray, model: str) -> np.ndarray:
    """Mean flat-plate skin-friction coefficient C_f(Re) (dimensionless)."""
    re = np.maximum(np.asarray(reynolds, dtype=float), 1.0)  # Re -> 0 would make C_f infinite at zero load
    if model == "laminar":
        return 1.328 / np.sqrt(re)
    if model == "turbulent":
        return 0.074 / re**0.2
    if model == "none":
        return np.zeros_like(re)
    raise ValueError(f"unknown friction model {model!r}; expected one of {FRICTION_MODELS}")


def wing_friction_forces(vertices, vertex_velocities, freestream, density, kinematic_viscosity, model):
    """Skin-friction force per panel (nc, ns, 3) [N] of one wing (see the module docstring).

    ``vertices`` and ``vertex_velocities`` are in the solver frame, ``freestream`` is the
    far-field air velocity there [m/s]. A coupled step calls it in every sub-iteration, so the
    panels' geometry and relative flow are one compiled loop (:func:`_panel_flow`).
    """
    area, v_t, speed, chord = _panel_flow(np.ascontiguousarray(vertices, dtype=np.float64),
                                          np.ascontiguousarray(vertex_velocities, dtype=np.float64),
                                          np.ascontiguousarray(freestream, dtype=np.float64))
    cf = friction_coefficient(speed * chord[None, :] / kinematic_viscosity, model)
    return (0.5 * density * cf * 2.0 * area * speed)[..., None] * v_t


@njit(cache=True, error_model="numpy")
def _panel_flow(x, xd, freestream):
    """Per panel (nc, ns): area [m^2] (|A|, A = (c - a) x (b - d) / 2 of cfd.geometry.panel_area_vectors), the air's
    velocity relative to the panel tangent to it (nc, ns, 3) [m/s] (the corners' mean velocity taken from the
    freestream, less its part along A), that speed, and the local chord of each strip (ns,) [m]: the mean of the
    leading- to trailing-edge lengths of its two sides. A degenerate panel (no area) gives NaN, as numpy would."""
    nc, ns = x.shape[0] - 1, x.shape[1] - 1
    area = np.empty((nc, ns))
    v_t = np.empty((nc, ns, 3))
    speed = np.empty((nc, ns))
    chord = np.empty(ns)
    side = np.empty(ns + 1)
    for j in range(ns + 1):
        side[j] = np.sqrt((x[nc, j, 0] - x[0, j, 0]) ** 2 + (x[nc, j, 1] - x[0, j, 1]) ** 2
                          + (x[nc, j, 2] - x[0, j, 2]) ** 2)
    for j in range(ns):
        chord[j] = 0.5 * (side[j] + side[j + 1])
    e = np.empty(3)
    f = np.empty(3)
    w = np.empty(3)
    for i in range(nc):
        for j in range(ns):
            for k in range(3):
                e[k] = x[i + 1, j + 1, k] - x[i, j, k]  # c - a
                f[k] = x[i, j + 1, k] - x[i + 1, j, k]  # b - d
            ax = 0.5 * (e[1] * f[2] - e[2] * f[1])
            ay = 0.5 * (e[2] * f[0] - e[0] * f[2])
            az = 0.5 * (e[0] * f[1] - e[1] * f[0])
            a = np.sqrt(ax * ax + ay * ay + az * az)
            area[i, j] = a
            nx, ny, nz = ax / a, ay / a, az / a
            for k in range(3):
                w[k] = freestream[k] - 0.25 * (xd[i, j, k] + xd[i, j + 1, k] + xd[i + 1, j + 1, k] + xd[i + 1, j, k])
            normal = w[0] * nx + w[1] * ny + w[2] * nz
            v_t[i, j, 0] = w[0] - normal * nx
            v_t[i, j, 1] = w[1] - normal * ny
            v_t[i, j, 2] = w[2] - normal * nz
            speed[i, j] = np.sqrt(v_t[i, j, 0] ** 2 + v_t[i, j, 1] ** 2 + v_t[i, j, 2] ** 2)
    return area, v_t, speed, chord


def body_drag_force(freestream, density, drag_area):
    """Body parasite drag [N] along the relative air velocity: 1/2 rho |V| V CdS."""
    v = np.asarray(freestream, dtype=float)
    return 0.5 * density * drag_area * np.linalg.norm(v) * v
