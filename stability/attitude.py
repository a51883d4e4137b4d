"""Attitude kinematics: unit quaternions, direction-cosine matrices, Euler angles.

Conventions (DESIGN §3): inertial frame x north, z down; body frame x forward,
y starboard, z down.  A quaternion ``q = [q0, q1, q2, q3]`` (scalar first) rotates
body-axis components into inertial components, ``v_I = C(q) v_B``.

Equations (Stevens, Lewis & Johnson, *Aircraft Control and Simulation*, 3rd ed.,
§1.8 and eq. 1.8-15):

    C(q) = [[1-2(q2²+q3²), 2(q1q2-q0q3), 2(q1q3+q0q2)],
            [2(q1q2+q0q3), 1-2(q1²+q3²), 2(q2q3-q0q1)],
            [2(q1q3-q0q2), 2(q2q3+q0q1), 1-2(q1²+q2²)]]

    dq/dt = ½ q ⊗ [0, ω_B]                   (ω_B body rates p, q, r in rad/s)

Euler angles are the 3-2-1 (yaw ψ, pitch θ, roll φ) sequence, radians.
"""

from __future__ import annotations

import math

import numpy as np


def quat_to_dcm(q: np.ndarray) -> np.ndarray:
    """Body-to-inertial direction-cosine matrix C(q) of a unit quaternion (normalised here)."""
    q0, q1, q2, q3 = (float(v) for v in q)
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    q0, q1, q2, q3 = q0 / n, q1 / n, q2 / n, q3 / n
    return np.array([
        [1.0 - 2.0 * (q2 * q2 + q3 * q3), 2.0 * (q1 * q2 - q0 * q3), 2.0 * (q1 * q3 + q0 * q2)],
        [2.0 * (q1 * q2 + q0 * q3), 1.0 - 2.0 * (q1 * q1 + q3 * q3), 2.0 * (q2 * q3 - q0 * q1)],
        [2.0 * (q1 * q3 - q0 * q2), 2.0 * (q2 * q3 + q0 * q1), 1.0 - 2.0 * (q1 * q1 + q2 * q2)],
    ])


def euler_to_quat(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Unit quaternion of the 3-2-1 Euler angles (φ, θ, ψ) [rad] (Stevens & Lewis eq. 1.8-17)."""
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cy, sy = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    return np.array([
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ])


def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """3-2-1 Euler angles [roll, pitch, yaw] [rad] of quaternion(s) q, shape (4,) or (n, 4)."""
    q = np.asarray(q, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q0, q1, q2, q3 = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    roll = np.arctan2(2.0 * (q2 * q3 + q0 * q1), 1.0 - 2.0 * (q1 * q1 + q2 * q2))
    pitch = np.arcsin(np.clip(-2.0 * (q1 * q3 - q0 * q2), -1.0, 1.0))
    yaw = np.arctan2(2.0 * (q1 * q2 + q0 * q3), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
    # in (-pi, pi]: arctan2 gives -pi for a zero of negative sign over a negative cosine (a trial started at a pitch
    # of exactly 90 deg read roll = yaw = -180 deg where a loop reads +180)
    roll, yaw = (np.where(a == -np.pi, np.pi, a) for a in (roll, yaw))
    return np.stack([roll, pitch, yaw], axis=-1)


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix [v]x with [v]x w = v × w."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def rot_x(a: float) -> np.ndarray:
    """Active rotation by angle a [rad] about +x (right-hand rule)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    """Active rotation by angle a [rad] about +y (right-hand rule)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    """Active rotation by angle a [rad] about +z (right-hand rule)."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
