"""Prescribed flapping and feathering of a mirrored wing pair: the one flapping law, exact rates.

Every angle of the prescribed motion is a Fourier series in time with analytic rate and
acceleration (:class:`FourierMotion`),

    a(t) = a0 + sum_n [c_n cos(n w t) + s_n sin(n w t)],        w = 2 pi f,
    a'(t) = sum_n n w [-c_n sin(n w t) + s_n cos(n w t)],
    a''(t) = -sum_n (n w)^2 [c_n cos(n w t) + s_n sin(n w t)],

so the sinusoid phi_mean + phi_amp sin(w t) is ``FourierMotion.sinusoid(f, phi_amp, phi_mean)``.
The same law objects drive the lattice here, the moving frame of the beam skeleton
(``structure.frame.PrescribedFrame`` takes :meth:`WingKinematics.pose`) and the multi-body
wings (``stability.wing_motion.WingMotion`` takes the angle laws), so the three move
identically; ``fsi`` translates ``[kinematics]`` into them once.

Frames (DESIGN.md §3): body axes x forward, y starboard, z down. The solver runs in
the body frame, which for steady flight (constant U and alpha, no rotation) is an
inertial frame moving with the vehicle: the air there streams past with the velocity
-U (cos alpha, 0, sin alpha) (:func:`freestream`). Pitching the body by alpha tilts the
flapping axis with it, because the hinge axis is fixed in body axes.

Pose of the right wing (:class:`WingKinematics`; wing-frame point X_w, hinge at
``root_position`` h, feathering axis through a = (x_a, 0, 0)):

    X(t) = h + R_x(-phi) [ a + R_y(theta) (X_w - a) ] = O(t) + R(t) X_w,   R = R_x(-phi) R_y(theta),

phi = flapping angle (positive tip up: the right wing turns by -phi about +x),
theta = feathering angle (positive leading edge up, about the wing's y axis through
the spar at x = x_a). With the pitch-axis point P = h + R_x(-phi) a, the wing's angular
velocity and acceleration in body axes and the motion of its origin O = P - R a are

    omega = -phi' e_x + theta' u_y,                u_y = R_x(-phi) e_y,
    alpha = -phi'' e_x + theta'' u_y + theta' (-phi' e_x) x u_y,
    P' = (-phi' e_x) x (P - h),   P'' = (-phi'' e_x) x (P - h) + (-phi' e_x) x ((-phi' e_x) x (P - h)),
    O' = P' - omega x (R a),      O'' = P'' - alpha x (R a) - omega x (omega x (R a)),

and every wing point moves with dX/dt = O' + omega x (R X_w) (exact rigid-body kinematics).
The left wing is the mirror image (y -> -y) of the right one at every instant (symmetric
flapping).

Pitching of the whole body about its CG r_cg (:func:`body_pitch_state`): a body point
at X (flapping state above) is turned by the body pitch angle Theta (positive nose up,
a right-hand turn about +y_body, DESIGN.md §3) at the rate q = dTheta/dt:

    X_p = r_cg + R_y(Theta) (X - r_cg),
    dX_p/dt = R_y(Theta) dX/dt + q R_y'(Theta) (X - r_cg),

and at Theta = 0 the added velocity is omega x (X - r_cg) with omega = (0, q, 0):
(q (z - z_cg), 0, -q (x - x_cg)) — a point behind the CG moves down for q > 0.

Example::

    >>> from cfd.geometry import build_wing_lattice
    >>> kin = WingKinematics.sinusoid(10.0, 0.6)          # 10 Hz, +-0.6 rad
    >>> x, v = kin.right_wing_state(build_wing_lattice("rectangle", 0.2, 0.1, 2, 4), 0.025)
    >>> round(float(x[0, -1, 2]), 4)                       # quarter period: tip up (-z)
    -0.1129
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from .geometry import mirror_left
from .vectors import cross


@dataclass(frozen=True)
class FourierMotion:
    """Angle a(t) [rad] = mean + sum_n cos[n-1] cos(n W t) + sin[n-1] sin(n W t), W = 2 pi frequency [Hz].

    The one law of every prescribed angle (module docstring); :meth:`evaluate` gives the angle,
    its rate and its acceleration [rad, rad/s, rad/s^2].
    """

    frequency: float = 0.0
    mean: float = 0.0
    cos: tuple[float, ...] = ()
    sin: tuple[float, ...] = ()

    def __post_init__(self):
        object.__setattr__(self, "cos", tuple(float(c) for c in self.cos))
        object.__setattr__(self, "sin", tuple(float(s) for s in self.sin))
        n = max(len(self.cos), len(self.sin))
        c = self.cos + (0.0,) * (n - len(self.cos))
        s = self.sin + (0.0,) * (n - len(self.sin))
        w = 2.0 * math.pi * self.frequency
        terms = tuple((w * k, ck, sk) for k, (ck, sk) in enumerate(zip(c, s), start=1) if ck != 0.0 or sk != 0.0)
        object.__setattr__(self, "_terms", terms)

    @classmethod
    def sinusoid(cls, frequency: float, amplitude: float, mean: float = 0.0, phase: float = 0.0) -> "FourierMotion":
        """a = mean + amplitude sin(2 pi f t + phase)."""
        return cls(frequency, mean, cos=(amplitude * math.sin(phase),), sin=(amplitude * math.cos(phase),))

    @classmethod
    def constant(cls, value: float) -> "FourierMotion":
        """a = value at all times."""
        return cls(mean=float(value))

    def evaluate(self, t):
        """(a, a', a'') at time t [s]: scalars for a scalar t (plain float arithmetic: it runs inside
        ODE right-hand sides), arrays for an array."""
        if np.ndim(t) == 0:
            return self._series(float(t), math.cos, math.sin, self.mean, 0.0, 0.0)
        t = np.asarray(t, dtype=float)
        return self._series(t, np.cos, np.sin, np.full_like(t, self.mean), np.zeros_like(t), np.zeros_like(t))

    def _series(self, t, cos, sin, a, ad, add):
        """The harmonic sums of :meth:`evaluate` added to (a, ad, add), with the given cos and sin."""
        for k, c, s in self._terms:
            ck, sk = cos(k * t), sin(k * t)
            h = c * ck + s * sk
            a += h
            ad += k * (s * ck - c * sk)
            add -= k * k * h
        return a, ad, add

    def rate_bound(self) -> float:
        """An upper bound of |a'(t)|: sum_n n W sqrt(c_n^2 + s_n^2), each harmonic's rate amplitude [rad/s]
        (exact for a single harmonic)."""
        return float(sum(k * math.hypot(c, s) for k, c, s in self._terms))

    def rms_rate(self) -> float:
        """RMS of a'(t) over a period: sqrt(sum_n (n W)^2 (c_n^2 + s_n^2) / 2) [rad/s]."""
        return math.sqrt(sum(0.5 * k * k * (c * c + s * s) for k, c, s in self._terms))

    def frozen(self, t: float | None = None) -> "FourierMotion":
        """The constant law held at the mean (t None) or at the angle of time t."""
        return FourierMotion.constant(self.mean if t is None else self.evaluate(float(t))[0])


class WingPose(NamedTuple):
    """Rigid pose of the right wing frame at one instant, body axes.

    rotation R (wing -> body components); omega, alpha: angular velocity [rad/s] and
    acceleration [rad/s^2]; origin O (the point X_w = 0: the hinge when the feathering axis
    passes through it, else h + R_x(-phi) a - R a) [m], its velocity [m/s] and acceleration [m/s^2].
    """

    rotation: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    origin: np.ndarray
    origin_velocity: np.ndarray
    origin_acceleration: np.ndarray


def _ry(angle):
    """Right-hand rotation about +y by +angle (nose-up in body axes): +x -> -z, a positive angle lifts the leading edge."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _cross3(a, b):
    """a x b of two 3-tuples of floats."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _dry(angle):
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[-s, 0.0, c], [0.0, 0.0, 0.0], [-c, 0.0, -s]])


_ZERO_ANGLE = FourierMotion()


@dataclass(frozen=True)
class WingKinematics:
    """Flapping and feathering of the right wing relative to the body (module docstring).

    flap: phi(t), positive tip up; pitch: theta(t), feathering about the wing's y axis
    through x = pitch_axis_x [m] of the wing frame, positive leading edge up; both
    :class:`FourierMotion` [rad]. root_position: the hinge h in body axes [m].
    """

    flap: FourierMotion
    pitch: FourierMotion = field(default_factory=lambda: _ZERO_ANGLE)
    pitch_axis_x: float = 0.0
    root_position: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "root_position", tuple(float(v) for v in self.root_position))
        if self.pitch._terms and self.flap._terms and self.pitch.frequency != self.flap.frequency:
            raise ValueError("feathering and flapping must share one frequency (one flapping cycle)")

    @classmethod
    def sinusoid(cls, frequency: float, amplitude: float, mean: float = 0.0, **kwargs) -> "WingKinematics":
        """phi = mean + amplitude sin(2 pi f t), no feathering unless ``pitch`` is given."""
        return cls(FourierMotion.sinusoid(frequency, amplitude, mean), **kwargs)

    @property
    def frequency(self) -> float:
        """Flapping frequency f [Hz]."""
        return self.flap.frequency if self.flap._terms or not self.pitch._terms else self.pitch.frequency

    @property
    def period(self) -> float:
        """Flapping period 1/f [s]."""
        if not self.frequency > 0.0:
            raise ValueError("a wing held still (constant flap and pitch laws) has no flapping period")
        return 1.0 / self.frequency

    def __getstate__(self):
        state = dict(self.__dict__)
        state.pop("_last_pose", None)  # a cache: not part of the law (and its read-only flags do not pickle)
        return state

    def pose(self, t: float) -> WingPose:
        """Rotation, rates and origin motion of the wing frame at time t (module docstring); the arrays are
        read-only (the last pose is kept: a coupled step asks for the same instant many times)."""
        t = float(t)
        cached = self.__dict__.get("_last_pose")
        if cached is not None and cached[0] == t:
            return cached[1]
        phi, dphi, ddphi = self.flap.evaluate(t)
        theta, dtheta, ddtheta = self.pitch.evaluate(t)
        # plain float arithmetic on 3-tuples (the same operations as the matrix and vector forms of the module
        # docstring, which cost 70 us a pose in numpy's small-array calls against 8 us)
        c, s = math.cos(-phi), math.sin(-phi)
        ct, st = math.cos(theta), math.sin(theta)
        rot = ((ct, 0.0, st), (s * st, c, -s * ct), (-c * st, s, c * ct))  # R_x(-phi) R_y(theta)
        u_y = (0.0, c, s)
        w_flap = (-dphi, 0.0, 0.0)
        a_flap = (-ddphi, 0.0, 0.0)
        omega = (w_flap[0], dtheta * c, dtheta * s)
        wu = _cross3(w_flap, u_y)
        alpha = (a_flap[0] + dtheta * wu[0], ddtheta * c + dtheta * wu[1], ddtheta * s + dtheta * wu[2])
        xa = self.pitch_axis_x
        arm = (xa, 0.0, 0.0)  # P - h = R_x(-phi) a
        p_vel = _cross3(w_flap, arm)
        p_euler, p_centripetal = _cross3(a_flap, arm), _cross3(w_flap, p_vel)
        ra = (ct * xa, s * st * xa, -c * st * xa)  # R a
        w_ra = _cross3(omega, ra)
        a_ra, w_w_ra = _cross3(alpha, ra), _cross3(omega, w_ra)
        hinge = self.root_position
        pose = WingPose(np.array(rot), np.array(omega), np.array(alpha),
                        np.array([hinge[i] + arm[i] - ra[i] for i in range(3)]),
                        np.array([p_vel[i] - w_ra[i] for i in range(3)]),
                        np.array([(p_euler[i] + p_centripetal[i]) - a_ra[i] - w_w_ra[i] for i in range(3)]))
        for array in pose:
            array.setflags(write=False)
        object.__setattr__(self, "_last_pose", (t, pose))
        return pose

    def right_wing_state(self, wing_vertices: np.ndarray, t: float):
        """Positions and velocities (same shape as ``wing_vertices``) of the right wing, body axes [m, m/s].

        ``wing_vertices`` are in the wing frame (origin at the hinge). Velocities are
        relative to the body frame (the freestream is added by the solver).
        """
        return rigid_state(self.pose(t), wing_vertices)


def rigid_state(pose: WingPose, wing_points: np.ndarray, wing_velocities: np.ndarray | None = None):
    """Body-axis positions and velocities of wing-frame points carried by ``pose`` [m, m/s].

    X = O + R X_w, V = O' + omega x (R X_w) + R V_w, where V_w (optional, same shape) is the
    points' own velocity relative to the wing frame (e.g. an elastic deflection rate).
    """
    rel = np.asarray(wing_points, dtype=float) @ pose.rotation.T
    pos = pose.origin + rel
    vel = pose.origin_velocity + cross(pose.omega, rel)
    if wing_velocities is not None:
        vel = vel + np.asarray(wing_velocities, dtype=float) @ pose.rotation.T
    return pos, vel


def body_pitch_state(positions: np.ndarray, velocities: np.ndarray, center, angle: float, rate: float):
    """Positions and velocities of body points after a rigid pitch of the body about ``center``.

    ``positions``, ``velocities`` (..., 3): body-axis state before the pitch (e.g. from
    :meth:`WingKinematics.right_wing_state`) [m, m/s]; ``center``: the point the body turns
    about, usually the CG (3,) [m]; ``angle``: pitch angle Theta [rad] and ``rate``
    q = dTheta/dt [rad/s], both positive nose up. Exact rigid-body kinematics (module docstring):

        X_p = c + R_y(Theta) (X - c),   V_p = R_y(Theta) V + q R_y'(Theta) (X - c).

    The quasi-steady q-series of the stability derivatives uses angle = 0 (attitude
    held at trim): positions unchanged, velocities plus omega x (X - c).
    """
    c = np.asarray(center, dtype=float)
    rel = np.asarray(positions, dtype=float) - c
    ry, dry = _ry(float(angle)), _dry(float(angle))
    # at the held attitude keep the given positions bit for bit (c + (X - c) rounds)
    pos = np.array(positions, dtype=float) if angle == 0.0 else c + rel @ ry.T
    vel = np.asarray(velocities, dtype=float) @ ry.T + float(rate) * (rel @ dry.T)
    return pos, vel


def mirror_state(positions: np.ndarray, velocities: np.ndarray):
    """Mirror image (y -> -y) of a lattice state with the spanwise index reversed.

    Same index convention as ``cfd.geometry.mirror_left``: j increases along +y on both wings.
    """
    return mirror_left(positions), mirror_left(velocities)


def freestream(velocity: float, angle_of_attack: float) -> np.ndarray:
    """Air velocity relative to the body, in body axes [m/s]: -U (cos alpha, 0, sin alpha).

    The vehicle flies along its velocity U (cos alpha, 0, sin alpha) in body axes
    (alpha > 0: the nose is above the flight path, so the path has a +z body component).
    """
    return -velocity * np.array([np.cos(angle_of_attack), 0.0, np.sin(angle_of_attack)])


def wind_axes(angle_of_attack: float):
    """Unit vectors (thrust, lift) in body axes: thrust along the flight direction, lift normal to it, up."""
    ca, sa = np.cos(angle_of_attack), np.sin(angle_of_attack)
    return np.array([ca, 0.0, sa]), np.array([sa, 0.0, -ca])
