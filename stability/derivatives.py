"""Cycle-averaged stability derivatives from perturbed runs around trim.

Method (Sun & Xiong 2005, J. Exp. Biol. 208, "Determination of the aerodynamic
derivatives"; the reference study 001, "Results of aerodynamic derivatives"): the
body attitude is held at its trim value and the flight velocity is perturbed in
the trim stability axes (x_s along the trim flight path, z_s down, rotated from
the body axes by the trim angle of attack alpha0):

- u-series: velocity (U0 + u, 0) in stability axes -> speed U0 + u, alpha = alpha0;
- w-series: velocity (U0, w) with w = U0 tan(d_alpha) (u held at 0) -> speed
  U0/cos(d_alpha), alpha = alpha0 + d_alpha;
- q-series (optional): a pitch rate q [rad/s] at the trim speed and attitude.

Each run's cycle-mean body-axis forces are resolved in the *trim* stability axes
(fixed axes, not the perturbed wind axes):

    X_s =  X_b cos(alpha0) + Z_b sin(alpha0)
    Z_s = -X_b sin(alpha0) + Z_b cos(alpha0),     M_s = M_b

and a least-squares straight line through the series, trim point included, gives
the derivative (slope): Xu = dX_s/du [N s/m], Mw = dM/dw [N s], Xq = dX_s/dq
[N s/rad], ... With symmetric steps the line's slope equals the central
difference and is blind to a quadratic term (odd moments of the steps vanish).
R^2 of each fit is reported; below ``r2_min`` a warning says the data are not linear.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .longitudinal import Derivatives

_NAMES = {"u": ("Xu", "Zu", "Mu"), "w": ("Xw", "Zw", "Mw"), "q": ("Xq", "Zq", "Mq")}


@dataclass(frozen=True)
class Perturbation:
    """One perturbed run.

    series "trim" | "u" | "w" | "q"; value the perturbation variable in the trim
    stability axes (u, w [m/s], q [rad/s]); velocity [m/s], angle_of_attack [rad]
    and pitch_rate [rad/s] the conditions of the run.
    """

    series: str
    value: float
    velocity: float
    angle_of_attack: float
    pitch_rate: float = 0.0

    def label(self) -> str:
        return "trim" if self.series == "trim" else f"{self.series}{self.value:+.6g}"


def mirrored(steps: Sequence[float]) -> list[float]:
    """Offsets for 'several steps each side': positive magnitudes -> -s..., +s... (sorted)."""
    mags = sorted({abs(float(s)) for s in steps if float(s) != 0.0})
    return [-s for s in reversed(mags)] + mags


def perturbation_plan(
    velocity: float,
    angle_of_attack: float,
    velocity_steps: Sequence[float],
    alpha_steps: Sequence[float],
    pitch_rate_steps: Sequence[float] = (),
    include_trim: bool = True,
) -> list[Perturbation]:
    """The runs of the u-, w- (and q-) series around trim (velocity [m/s], angles [rad]).

    velocity_steps du [m/s], alpha_steps d_alpha [rad], pitch_rate_steps dq [rad/s]
    are signed offsets (use ``mirrored`` for symmetric magnitudes).
    """
    runs = [Perturbation("trim", 0.0, velocity, angle_of_attack)] if include_trim else []
    for du in velocity_steps:
        runs.append(Perturbation("u", float(du), velocity + float(du), angle_of_attack))
    for da in alpha_steps:
        da = float(da)
        runs.append(Perturbation("w", velocity * np.tan(da), velocity / np.cos(da), angle_of_attack + da))
    for dq in pitch_rate_steps:
        runs.append(Perturbation("q", float(dq), velocity, angle_of_attack, float(dq)))
    return runs


def body_to_stability(X: float | np.ndarray, Z: float | np.ndarray, alpha0: float):
    """Body-axis (X, Z) -> trim stability axes (rotation by alpha0 about y; module docstring)."""
    c, s = np.cos(alpha0), np.sin(alpha0)
    return X * c + Z * s, -X * s + Z * c


def stability_to_body(Xs, Zs, alpha0: float):
    """Inverse of body_to_stability."""
    c, s = np.cos(alpha0), np.sin(alpha0)
    return Xs * c - Zs * s, Xs * s + Zs * c


@dataclass
class LinearFit:
    """y ~ intercept + slope x by least squares; r2 = 1 - SS_res/SS_tot."""

    slope: float
    intercept: float
    r2: float
    residuals: np.ndarray
    x: np.ndarray
    y: np.ndarray

    @property
    def max_residual(self) -> float:
        return float(np.max(np.abs(self.residuals))) if self.residuals.size else 0.0


def one_sided_slopes(x: Sequence[float], y: Sequence[float]) -> tuple[float, float] | None:
    """The least-squares slopes of the samples (x, y) on either side of the trim, (those with x <= 0, those with
    x >= 0; the trim, x = 0, in both), or None where a side has fewer than two distinct x: the range a derivative
    whose series is not a line lies in (:func:`fit_derivatives`'s warnings)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    sides = [x <= 0.0, x >= 0.0]
    if any(np.unique(x[side]).size < 2 for side in sides):
        return None
    negative, positive = (fit_linear(x[side], y[side]).slope for side in sides)
    return float(negative), float(positive)


def fit_linear(x: Sequence[float], y: Sequence[float]) -> LinearFit:
    """Least-squares straight line (numpy.linalg.lstsq); needs >= 2 distinct x.

    R^2 is 1 when the data are exactly on the line, including a flat line
    (SS_tot = 0 with SS_res = 0, where the ratio would be undefined).
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if np.unique(x).size < 2:
        raise ValueError("a derivative fit needs at least two distinct perturbation values")
    G = np.column_stack([np.ones_like(x), x])
    (b, a), *_ = np.linalg.lstsq(G, y, rcond=None)
    res = y - (b + a * x)
    ss_res = float(res @ res)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    scale = max(float(np.max(np.abs(y))), 1e-300) ** 2 * y.size
    if ss_tot <= 1e-28 * scale:
        r2 = 1.0 if ss_res <= 1e-28 * scale else 0.0
    else:
        r2 = 1.0 - ss_res / ss_tot
    return LinearFit(float(a), float(b), float(r2), res, x, y)


def quadratic_r2(x: Sequence[float], y: Sequence[float]) -> float:
    """R^2 of the least-squares parabola y ~ a + b x + c x^2 (1 with fewer than 4 distinct x: exact)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if np.unique(x).size < 4:
        return 1.0
    G = np.column_stack([np.ones_like(x), x, x * x])
    coef, *_ = np.linalg.lstsq(G, y, rcond=None)
    res = y - G @ coef
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    return 1.0 - float(res @ res) / ss_tot if ss_tot > 0.0 else 1.0


def central_difference(f_plus: float, f_minus: float, step: float) -> float:
    """(f(x+h) - f(x-h)) / (2h): O(h^2) error (Taylor series)."""
    return (f_plus - f_minus) / (2.0 * step)


@dataclass
class Sample:
    """A run and its cycle-mean body-axis forces about the CG: X, Z [N], M [N m]."""

    run: Perturbation
    X: float
    Z: float
    M: float


@dataclass
class DerivativeFit:
    """Fitted derivatives (SI), one LinearFit per derivative name, warnings."""

    derivatives: Derivatives
    fits: dict[str, LinearFit]
    warnings: list[str] = field(default_factory=list)
    pitch_rate: bool = False

    @property
    def r2(self) -> dict[str, float]:
        return {k: f.r2 for k, f in self.fits.items()}

    @property
    def residuals(self) -> dict[str, list[float]]:
        return {k: [float(v) for v in f.residuals] for k, f in self.fits.items()}


def fit_derivatives(samples: Sequence[Sample], alpha0: float, r2_min: float = 0.99) -> DerivativeFit:
    """Xu, Xw, Zu, Zw, Mu, Mw (and Xq, Zq, Mq when a q-series is present) from samples.

    The trim sample (series "trim", value 0) joins every series' fit. Forces are
    resolved in the trim stability axes (module docstring). A warning is added for
    each fit with R^2 < r2_min. It tells a curved series (a parabola fits it to
    r2_min: with steps symmetric about trim the even term leaves the slope unchanged,
    so the slope is still the derivative at trim) from one that is not smooth (odd
    terms or scatter bias the slope: smaller steps or tighter periodicity), where four
    or more distinct values allow it (three are fitted by any parabola: the warning says so).
    """
    trim = [s for s in samples if s.run.series == "trim"]
    values: dict[str, float] = {}
    fits: dict[str, LinearFit] = {}
    warnings: list[str] = []
    series_present = [k for k in ("u", "w", "q") if any(s.run.series == k for s in samples)]
    for key in ("u", "w"):
        if key not in series_present:
            raise ValueError(f"no {key}-series samples: cannot fit {', '.join(_NAMES[key])}")
    for key in series_present:
        group = trim + [s for s in samples if s.run.series == key]
        x = np.array([s.run.value for s in group])
        Xs, Zs = body_to_stability(np.array([s.X for s in group]), np.array([s.Z for s in group]), alpha0)
        Ms = np.array([s.M for s in group])
        for name, y in zip(_NAMES[key], (Xs, Zs, Ms)):
            fit = fit_linear(x, y)
            fits[name] = fit
            values[name] = fit.slope
            if fit.r2 < r2_min:
                r2_quad = quadratic_r2(x, y)
                symmetric = np.allclose(np.sort(x), np.sort(-x))
                if np.unique(x).size < 4:  # three points: a parabola fits any of them, curvature or scatter
                    warnings.append(
                        f"{name}: the {key}-series is not linear (R^2 = {fit.r2:.4f} for a line); with three points "
                        f"a parabola fits any series, so a curvature (which symmetric steps leave out of the slope) "
                        f"cannot be told from runs that are not smooth in {key} (which bias it: a user's tail in the "
                        f"wing's wake plane gave Mu of either sign with the steps): give four or more steps to tell"
                    )
                elif r2_quad >= r2_min and symmetric:
                    warnings.append(
                        f"{name}: the {key}-series is curved (R^2 = {fit.r2:.4f} for a line, {r2_quad:.4f} for a "
                        f"parabola); the steps are symmetric about trim, so the even term leaves the slope unchanged"
                    )
                else:
                    warnings.append(
                        f"{name}: the {key}-series is not linear (R^2 = {fit.r2:.4f} < {r2_min}, {r2_quad:.4f} with a "
                        f"quadratic term); largest residual {fit.max_residual:.3g} — use smaller steps or check the runs"
                    )
    return DerivativeFit(Derivatives(**values), fits, warnings, pitch_rate="q" in series_present)
