"""Transfer of the derivatives to a shifted CG, and the CG sweep.

Moment transfer. A force F = (X, 0, Z) with moment M about the point P (old CG)
has, about P' = P + d, d = (dx, 0, dz) (body or stability axes: x forward,
z down), the moment M' = M + ((P - P') x F)_y = M - (d x F)_y, and
(d x F)_y = dz X - dx Z, hence

    M' = M - dz X + dx Z.

Check: lift (Z < 0) behind a CG moved forward (dx > 0) pitches the nose down
(M' < M). All forces and their derivatives are unchanged; the moment
derivatives become Mu' = Mu - dz Xu + dx Zu, Mw' = Mw - dz Xw + dx Zw.

Pitch-rate derivatives. Under a pitch rate q the new point moves relative to the
old one with omega x d = (q dz, 0, -q dx), so u' = u + q dz, w' = w - q dx and a
force F(u, w, q) = F(u' - q dz, w' + q dx, q) gives Fq' = Fq - dz Fu + dx Fw for
F in (X, Z, M'), then the moment transfer above. (Only used when the pitch-rate
derivatives are included; the study sets them to zero.)

The shift d is given in body axes (the case's CG coordinates) and rotated into
the trim stability axes by the trim angle of attack alpha0 (derivatives.py).

Retrim. At the new CG the aerodynamic force that holds the trim, X0 = m g sin theta0 and Z0 = -m g cos theta0
(stability axes: the equilibrium of the equations of stability.longitudinal), leaves the mean moment

    M0' = -dz X0 + dx Z0

(about -m g dx; 0 at the trim's own CG), which the vehicle's trim device takes up when the vehicle is trimmed
there. "none": the derivatives moved as above, the moment left (the reference study's procedure; the retrimmed
vehicle's too where the trim device is a constant moment, as the study's tunable tail, which no perturbation
changes). "dynamic-pressure": a trim load that scales with the dynamic pressure (a tail's incidence or an elevator,
quasi-steady: q S_t a_t delta_i) takes it up with the moment -M0' (U / U0)^2, whose speed derivative gives

    Mu'' = Mu' - 2 M0' / U0,

the moved Mu without the speed derivative of the moment that is no longer there (Zu ~ 2 Z0 / U0 carries that of the
whole lift into dx Zu). Mw, Mq and the forces' derivatives are held as moved: the trim load's slope is its
surface's whatever its incidence, and the lift it adds comes off the wing by a change of attitude that scales with
the dynamic pressure too, so Zu and Zw keep their share of it. Checked against a quasi-steady wing and tail retrimmed at each CG
(tests/stability/test_sweep.py: Mu within 1 % of the term it adds, for a shift along x and along z). What this
holds that a retrim moves: the forces' derivatives and Mw through the retrim's change of attitude (in that test's
model a tenth-chord shift near the neutral point moved Xu by 11 %, Xw by 4.6 % and Mw by 3.4 %; Zu and Zw by under
0.3 %), and the weight and the speed, which a trim that takes the mass from the lift or solves for the speed moves
too (a trial's rigid dove retrimmed at 0.2 MAC by its own case: 105.8 g and 9.64 m/s against 113.8 g and 9.54 m/s,
its phugoid -0.132 +- 1.008i against the sweep's -0.140 +- 1.181i, the frequency 15 % apart). With the pitch-rate
derivatives, Mq' is moved with the Mu before the retrim (a second-order term). So the sweep is a first estimate:
rerun trim and derivatives at a CG that matters.

Inertia. "held": Iy unchanged (the default, as the reference study); "parallel-axis": the same mass
distribution about the new point, Iy' = Iy + m (dx^2 + dz^2) (Steiner's theorem). The latter is a
bound, not a model of a real change of CG: a mass distribution that stays the same keeps its CG, and
a CG moved by moving ballast m_b from x_b changes Iy by m_b ((x_b + delta)^2 - x_b^2) - m d^2 with
delta = m d / m_b, which depends on where the ballast is.

Sweep: eigenvalues of the system matrix for each CG value (one batched
numpy.linalg.eigvals over a (n, 4, 4) stack); critical values where the largest
real part of the eigenvalues changes sign, refined by bisection to a tolerance of
1e-6 of the swept range.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from .derivatives import body_to_stability
from .longitudinal import Derivatives, FlightCondition, system_matrix

INERTIA_MODES = ("held", "parallel-axis")
RETRIM_MODES = ("none", "dynamic-pressure")


def untrimmed_moment(fc: FlightCondition, shift_stability) -> float | np.ndarray:
    """M0' [N m] about the CG moved by (dx, dz) [m] in stability axes: the moment of the aerodynamic force that holds
    the trim (module docstring, "Retrim"), floats or arrays of one shape."""
    dx, dz = shift_stability
    x0 = fc.mass * fc.gravity * np.sin(fc.theta0)
    z0 = -fc.mass * fc.gravity * np.cos(fc.theta0)
    return -dz * x0 + dx * z0


def retrimmed(d: Derivatives, fc: FlightCondition, shift_stability, mode: str) -> Derivatives:
    """The moved derivatives ``d`` of a vehicle trimmed again at the CG moved by ``shift_stability`` (dx, dz) [m]
    with the trim device ``mode`` (:data:`RETRIM_MODES`, module docstring)."""
    if mode == "none":
        return d
    if mode == "dynamic-pressure":
        if not fc.U0 > 0.0:  # in hover the trim load follows no flight dynamic pressure
            raise ValueError("a retrim by a load scaling with the dynamic pressure needs a flight speed (U0 = "
                             f"{fc.U0:g} m/s)")
        return replace(d, Mu=d.Mu - 2.0 * untrimmed_moment(fc, shift_stability) / fc.U0)
    raise ValueError(f"retrim mode must be one of {RETRIM_MODES}, got {mode!r}")


def transfer_derivatives(d: Derivatives, shift_stability: tuple[float, float], pitch_rate: bool = True) -> Derivatives:
    """Derivatives about the CG moved by (dx, dz) [m] in stability axes (module docstring)."""
    dx, dz = shift_stability  # floats, or arrays of one shape (many CG positions at once)
    Xq, Zq, Mq = d.Xq, d.Zq, d.Mq
    if pitch_rate:
        Xq = d.Xq - dz * d.Xu + dx * d.Xw
        Zq = d.Zq - dz * d.Zu + dx * d.Zw
        Mq_vel = d.Mq - dz * d.Mu + dx * d.Mw  # velocity re-parametrisation, old moment
        Mq = Mq_vel - dz * Xq + dx * Zq         # then the moment transfer
    return Derivatives(
        Xu=d.Xu, Xw=d.Xw, Zu=d.Zu, Zw=d.Zw,
        Mu=d.Mu - dz * d.Xu + dx * d.Zu,
        Mw=d.Mw - dz * d.Xw + dx * d.Zw,
        Xq=Xq, Zq=Zq, Mq=Mq,
    )


def neutral_point_slope(d: Derivatives, alpha0: float) -> float:
    """k = dMw'/dx [N s/m] for a CG moved dx [m] along the body x axis (forward positive): this module's transfer is
    linear in the shift, Mw' = Mw + dx k, with the body x axis (cos alpha0, -sin alpha0) in the trim stability axes,
    k = cos(alpha0) Zw + sin(alpha0) Xw. Usually negative (lift grows with w: a CG moved forward lowers Mw)."""
    dx, dz = shift_in_stability_axes((1.0, 0.0), alpha0)
    return float(dx * d.Zw - dz * d.Xw)


def neutral_point_shift(d: Derivatives, alpha0: float) -> float | None:
    """The shift dx [m] along the body x axis (forward positive) of the CG at which Mw' = 0 (the stick-fixed neutral
    point of the cycle-averaged vehicle: Etkin & Reid, Dynamics of Flight, sec. 2.3): -Mw / k
    (:func:`neutral_point_slope`), or None where k vanishes against Zw and Xw (to 1e-9: Mw does not depend on the CG's
    x position)."""
    k = neutral_point_slope(d, alpha0)
    if abs(k) <= 1e-9 * (abs(d.Zw) + abs(d.Xw)):
        return None
    return float(-d.Mw / k)


def shift_in_stability_axes(shift_body: tuple[float, float], alpha0: float) -> tuple[float, float]:
    """Body-axis (dx, dz) -> trim stability axes (the rotation of the forces)."""
    sx, sz = body_to_stability(shift_body[0], shift_body[1], alpha0)
    return float(sx), float(sz)


def shifted_inertia(iy: float, mass: float, shift: tuple[float, float], mode: str) -> float:
    """Pitch inertia about the new CG: "held" or "parallel-axis" (module docstring) [kg m^2]."""
    if mode == "held":
        return iy
    if mode == "parallel-axis":
        return iy + mass * (shift[0] ** 2 + shift[1] ** 2)
    raise ValueError(f"inertia mode must be one of {INERTIA_MODES}, got {mode!r}")


@dataclass
class SweepResult:
    """values [m] of the swept CG coordinate, eigenvalues (n, 4) complex [1/s] sorted by
    decreasing real part, max_real (n,), critical: refined values where max_real crosses 0,
    critical_direction: "destabilising" or "stabilising" going from start to stop."""

    axis: str
    values: np.ndarray
    eigenvalues: np.ndarray
    max_real: np.ndarray
    critical: list[float]
    critical_direction: list[str]
    stable: np.ndarray


@dataclass(frozen=True)
class CGModel:
    """The data a CG position needs: derivatives about the reference CG (SI, stability
    axes), the flight condition there, the reference CG (x, z) body [m], alpha0 [rad], the pitch inertia at a new CG
    (:data:`INERTIA_MODES`) and the trim device that takes up the moment the shift leaves (:data:`RETRIM_MODES`)."""

    derivatives: Derivatives
    condition: FlightCondition
    cg_ref: tuple[float, float]
    alpha0: float
    inertia: str = "held"
    include_pitch_rate: bool = False
    retrim: str = "none"

    def matrix_at(self, axis: str, value: float) -> np.ndarray:
        return system_matrix(*self._at(axis, value), include_pitch_rate=self.include_pitch_rate)

    def _shift(self, axis: str, value: float):
        """(body-axis, stability-axis) shift (dx, dz) [m] of the CG at ``value`` along body ``axis``."""
        x0, z0 = self.cg_ref
        shift_body = (value - x0, 0.0) if axis == "x" else (0.0, value - z0)
        return shift_body, shift_in_stability_axes(shift_body, self.alpha0)

    def untrimmed_moment_at(self, axis: str, value: float) -> float:
        """M0' [N m] the shift to ``value`` along body ``axis`` leaves (:func:`untrimmed_moment`)."""
        return float(untrimmed_moment(self.condition, self._shift(axis, value)[1]))

    def _at(self, axis: str, value: float):
        shift_body, shift = self._shift(axis, value)
        c = self.condition
        d = retrimmed(transfer_derivatives(self.derivatives, shift, pitch_rate=self.include_pitch_rate), c, shift,
                      self.retrim)
        iy = shifted_inertia(c.pitch_inertia, c.mass, shift_body, self.inertia)
        return d, replace(c, pitch_inertia=iy)


def _matrices(model: CGModel, axis: str, values: np.ndarray) -> np.ndarray:
    """(n, 4, 4) stack of CGModel.matrix_at over the values, vectorised through the same functions."""
    c = model.condition
    x0, z0 = model.cg_ref
    dxb = values - x0 if axis == "x" else np.zeros_like(values)
    dzb = values - z0 if axis == "z" else np.zeros_like(values)
    shift = body_to_stability(dxb, dzb, model.alpha0)
    d = retrimmed(transfer_derivatives(model.derivatives, shift, pitch_rate=model.include_pitch_rate), c, shift,
                  model.retrim)
    iy = shifted_inertia(c.pitch_inertia, c.mass, (dxb, dzb), model.inertia)
    return system_matrix(d, replace(c, pitch_inertia=iy), model.include_pitch_rate)


def _sorted_eigs(A: np.ndarray) -> np.ndarray:
    lam = np.linalg.eigvals(A)
    idx = np.lexsort((-lam.imag, -lam.real), axis=-1)
    return np.take_along_axis(lam, idx, axis=-1)


def sweep_cg(model: CGModel, axis: str, start: float, stop: float, count: int = 1000) -> SweepResult:
    """Eigenvalues for `count` CG values from start to stop [m] along body `axis` ("x" or "z")."""
    if axis not in ("x", "z"):
        raise ValueError(f"CG sweep axis must be 'x' or 'z', got {axis!r}")
    if count < 2:
        raise ValueError("CG sweep needs count >= 2")
    values = np.linspace(start, stop, int(count))
    lam = _sorted_eigs(_matrices(model, axis, values))
    max_real = lam[:, 0].real

    def g(v: float) -> float:
        return float(_sorted_eigs(_matrices(model, axis, np.array([v])))[0, 0].real)

    tol = 1e-6 * abs(stop - start)
    critical, direction = [], []
    # Crossings between grid points of nonzero max_real of opposite sign: refined by bisection between neighbours,
    # the first zero where the grid hits 0 exactly (once, not once per side); touching 0 and turning back is none.
    nonzero = np.flatnonzero(max_real != 0.0)
    for i, j in zip(nonzero[:-1], nonzero[1:]):
        if np.sign(max_real[i]) == np.sign(max_real[j]):
            continue
        critical.append(bisect(g, values[i], values[j], max_real[i], tol) if j == i + 1 else float(values[i + 1]))
        direction.append("destabilising" if max_real[j] > max_real[i] else "stabilising")
    return SweepResult(axis, values, lam, max_real, critical, direction, max_real < 0)


def bisect(g: Callable[[float], float], a: float, b: float, ga: float, tol: float) -> float:
    """Root of g in [a, b] (sign change, g(a) = ga) by bisection until |b - a| <= tol."""
    while abs(b - a) > tol:
        mid = 0.5 * (a + b)
        gm = g(mid)
        if gm == 0.0:
            return float(mid)
        if np.sign(gm) == np.sign(ga):
            a, ga = mid, gm
        else:
            b = mid
    return float(0.5 * (a + b))
