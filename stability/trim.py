"""Trim of the averaged model: mean thrust = drag, mean lift = weight, mean M = 0.

The vehicle is trimmed in steady level flight (reference study 001, "Force and
moment equilibrium"; Sun & Xiong 2005). Given a callable returning the
cycle-mean body-axis forces (X, Z) [N] and pitching moment M [N m] about the CG
at a flight speed U [m/s] and angle of attack alpha [rad], the forces are
resolved in the wind (= trim stability) axes of that condition,

    X_w =  X cos(alpha) + Z sin(alpha)    (thrust - drag, along the flight path)
    Z_w = -X sin(alpha) + Z cos(alpha)    (= -lift)

and the equations are, with the unknowns they are paired with:

- X_w = 0 ("thrust equals drag"), solved for the velocity, or for alpha when
  alpha is the only unknown and the mass follows from the lift;
- Z_w = -m g ("lift equals weight"): with ``mass=None`` ("from-lift", as the
  reference study tunes its weight) m = -Z_w/g at the solution; with a given
  mass it is solved for alpha;
- M + M_tail = 0: the tunable tail of the reference study supplies
  M_tail = -M (when ``tail`` is False the moment residual is only reported); or, with
  a real tail whose incidence i_t is an unknown ("tail_incidence"), M = 0 is solved
  for i_t (the forces then depend on it: forces(U, alpha, i_t)).

One unknown: a scan of ``scan_points`` values across the bounds (all evaluated
in one batch, so they can run in parallel), then Brent's method (scipy brentq)
in the sign-change bracket nearest the starting value. A scan point whose run failed (the batch's
:class:`FailedRun`: typically a flexible wing's coupled run beyond its aeroelastic limit, near a bound) is left
out, wherever it lies, and named in the result (``failed_scan``); the bracket is sought among the others, and
where they show none the message says the equilibrium may lie where the runs failed. A failed run of Brent's or
Newton's steps, or of the start flown before the scan, ends the trim. Two unknowns (velocity and
alpha): Newton's method on the residuals scaled by their tolerances (from a start far from the equilibrium, again
from the thrust = drag speed of a velocity scan at the starting alpha, one batch), with a
forward-difference Jacobian (its columns in one batch) updated by Broyden's formula, a
trust region and a backtracking line search, kept inside the bounds. The tail incidence,
when an unknown, is solved for M = 0 at every flight point the outer method visits
(secant in i_t), and the outer method solves the force equations for the others. Every evaluation is cached;
the evaluation budget and the tolerances come from the caller ([trim] section).
When no equilibrium exists within the bounds, TrimError lists what was scanned.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import brentq

from .derivatives import body_to_stability as _to_wind  # wind axes of (U, alpha) = its stability axes

ForceFn = Callable[..., Sequence[float]]  # (U, alpha[, i_t]) -> (X, Z, M) body axes about the CG
BatchFn = Callable[[list[tuple]], list[Sequence[float]]]  # [(U, alpha[, i_t])] -> [(X, Z, M)]

UNKNOWNS = ("velocity", "angle_of_attack", "tail_incidence")


class FailedRun:
    """A batch's entry for a flight point whose run failed; ``message`` says why (module docstring)."""

    def __init__(self, message: str):
        self.message = str(message)


class TrimError(RuntimeError):
    """No equilibrium found (message lists the evaluated conditions)."""

    def __init__(self, message: str, evaluations: list[dict]):
        super().__init__(message)
        self.evaluations = evaluations


@dataclass(frozen=True)
class TrimSettings:
    """What to solve and how.

    unknowns: subset of ("velocity", "angle_of_attack", "tail_incidence"); mass [kg] or None for
    "from-lift"; gravity [m/s^2]; tail: a tunable tail cancels M; bounds
    velocity [m/s], alpha and tail incidence [rad]; tail_incidence: its start (and its value when not an
    unknown is the caller's); force_tolerance [N] on |X_w| (and |Z_w + m g|), moment_tolerance [N m] on |M|;
    velocity_tolerance [m/s] and alpha_tolerance [rad]: bracket width at which
    Brent stops; fd_velocity_step [m/s], fd_alpha_step [rad]: Newton's
    finite-difference steps; max_evaluations: budget of distinct evaluations;
    scan_points: number of scan values for one unknown.
    """

    unknowns: tuple[str, ...] = ("velocity",)
    mass: float | None = None
    gravity: float = 9.81
    tail: bool = True
    velocity_bounds: tuple[float, float] = (1.0, 20.0)
    alpha_bounds: tuple[float, float] = (np.radians(-10.0), np.radians(20.0))
    tail_incidence_bounds: tuple[float, float] = (np.radians(-20.0), np.radians(20.0))
    tail_incidence: float = 0.0  # start of the search [rad]
    fd_incidence_step: float = np.radians(0.5)
    force_tolerance: float = 1e-4
    moment_tolerance: float = 1e-5
    velocity_tolerance: float = 1e-9
    alpha_tolerance: float = 1e-10
    fd_velocity_step: float = 0.05
    fd_alpha_step: float = np.radians(0.25)
    max_evaluations: int = 40
    scan_points: int = 5

    def equations(self) -> list[str]:
        """Equations solved, paired with self.unknowns: "X" (X_w = 0), "Z" (Z_w = -m g), "M" (M = 0, for the
        tail incidence)."""
        unknowns = tuple(self.unknowns)
        if not unknowns or any(u not in UNKNOWNS for u in unknowns) or len(set(unknowns)) != len(unknowns):
            raise ValueError(f"trim unknowns must be a non-empty subset of {list(UNKNOWNS)}, got {list(unknowns)}")
        flight = [u for u in unknowns if u != "tail_incidence"]
        moment = ["M"] if "tail_incidence" in unknowns else []
        if moment and self.tail:
            raise ValueError("the tail incidence trims M = 0 itself: a tunable tail moment (tail = true) as well "
                             "would leave it undetermined")
        if not flight:
            raise ValueError("trim unknowns need the velocity or the angle of attack (X = 0, thrust = drag)")
        if self.mass is None:
            if len(flight) != 1:
                raise ValueError(
                    "with mass = \"from-lift\" only X = 0 is solved, so exactly one unknown "
                    "(velocity or angle_of_attack) is allowed; give a mass to solve for both")
            return ["X"] + moment
        if len(flight) == 2:
            return ["X", "Z"] + moment
        return (["X"] if flight[0] == "velocity" else ["Z"]) + moment


@dataclass
class TrimResult:
    """Trim state and residuals.

    velocity [m/s], angle_of_attack [rad], mass [kg], tail_moment [N m] (of the tunable tail),
    tail_incidence [rad] (the trimmed one when it is an unknown, else None);
    forces: body-axis X, Z [N], M [N m] at trim (aero only); residual: X = X_w,
    Z = Z_w + m g [N], M = M + tail_moment [N m]; evaluations: every distinct
    evaluation in order; solved: the equations that were solved.
    """

    velocity: float
    angle_of_attack: float
    mass: float
    tail_moment: float
    forces: dict[str, float]
    residual: dict[str, float]
    converged: bool
    solved: list[str]
    evaluations: list[dict] = field(default_factory=list)
    message: str = ""
    tail_incidence: float | None = None
    failed_scan: list[dict] = field(default_factory=list)  # scan points left out, their runs failed: point, message


NEAR_TOLERANCE = 10.0
"""An exhausted trim whose forces are met and whose M lies within this many moment tolerances is told of the runs'
scatter (:meth:`_Cached.nearest_hint`); beyond it, of the budget."""


class _Cached:
    """Caches flight points (U, alpha) — or (U, alpha, i_t) when the tail incidence is an unknown — to their
    (X, Z, M) and enforces the evaluation budget."""

    def __init__(self, fn: ForceFn, batch: BatchFn | None, budget: int, weight: float | None = None):
        self.fn, self.batch, self.budget = fn, batch, budget
        self.weight = weight  # [N] of a given mass (the hint of an exhausted budget), None for "from-lift"
        self.cache: dict[tuple, tuple[float, float, float]] = {}
        self.log: list[dict] = []
        self.failed: dict[tuple, str] = {}  # points whose runs failed (FailedRun), their messages
        self.left_out: list[tuple] = []  # of those, the scan's points left out (_solve_1d)

    @staticmethod
    def key(point) -> tuple:
        return tuple(round(float(v), 12) for v in point)

    def _store(self, k, val):
        X, Z, M = (float(v) for v in val[:3])
        self.cache[k] = (X, Z, M)
        Xw, Zw = _to_wind(X, Z, k[1])
        self.log.append({**_point_entry(k), "X": X, "Z": Z, "M": M, "X_wind": Xw, "Z_wind": Zw})

    def _check_budget(self, n_new: int):
        if len(self.cache) + len(self.failed) + n_new > self.budget:
            raise TrimError(
                f"trim: evaluation budget of {self.budget} exhausted before convergence "
                f"(raise [trim] max_evaluations or loosen the tolerances)\n" + format_evaluations(self.log),
                self.log)

    def nearest_hint(self, s: "TrimSettings") -> str:
        """After an exhausted budget: the run nearest the equilibrium, each solved equation's residual over its
        tolerance, and where the forces are met and M is within NEAR_TOLERANCE times its tolerance, that the tail
        incidence's balance may have reached the runs' own scatter (a trial's last runs held X to 1.1e-4 N and M to
        1.5e-5 N m against 1e-5, their secant slope three times the tail's: a wing with a tail at 8 m/s had cycle
        means of M scattering by 1e-3 N m)."""
        eqs = s.equations()
        if not self.log or "M" not in eqs:
            return ""
        weight = self.weight

        def ratios(e) -> dict:  # the equations the trim solves, each residual over its tolerance
            out = {}
            if "X" in eqs:
                out["X"] = abs(e["X_wind"]) / s.force_tolerance
            if "Z" in eqs and weight is not None:
                out["Z"] = abs(e["Z_wind"] + weight) / s.force_tolerance
            out["M"] = abs(e["M"]) / s.moment_tolerance
            return out

        best = min(self.log, key=lambda e: max(ratios(e).values()))
        r = ratios(best)
        point = tuple(np.radians(best[k]) if k.endswith("_deg") else best[k]
                      for k in ("velocity", "angle_of_attack_deg", "tail_incidence_deg") if k in best)
        parts = ", ".join(f"|{k}| {r[k] * (s.moment_tolerance if k == 'M' else s.force_tolerance):.3g} "
                          f"({r[k]:.2g} of its tolerance)" for k in r)
        forces_met = all(v <= 1.0 for k, v in r.items() if k != "M")
        scatter = ""
        if forces_met and 1.0 < r["M"] <= NEAR_TOLERANCE:  # at the level a free wake's cycle means scatter
            scatter = (f": the forces are met and M is within {r['M']:.2g} times moment_tolerance = "
                       f"{s.moment_tolerance:g} N m, where the runs' own scatter can hold the balance (a free wake's "
                       "cycle means scatter whatever the periodicity tolerance): loosen [trim] moment_tolerance "
                       "above it, or raise [trim] max_evaluations")
        elif forces_met and r["M"] > NEAR_TOLERANCE:
            scatter = ": the forces are met, M not yet: raise [trim] max_evaluations"
        return f"; the nearest run, {_describe(point)}: {parts}{scatter}"

    def lift_hint(self) -> str:
        """With a given mass whose weight no run's lift reached: say so (a user's trial raised the budget in vain,
        the lift staying at 0.40-0.52 N against a weight of 0.785 N)."""
        if self.weight is None or not self.log:
            return ""
        best = max(self.log, key=lambda e: -e["Z_wind"])
        lift = -best["Z_wind"]
        if lift >= self.weight:
            return ""
        point = tuple(np.radians(best[k]) if k.endswith("_deg") else best[k]
                      for k in ("velocity", "angle_of_attack_deg", "tail_incidence_deg") if k in best)
        speeds = [e["velocity"] for e in self.log]
        alphas = [e["angle_of_attack_deg"] for e in self.log]
        # A search that flew part of the bounds only (Newton from a slow start: a user's trial) may have missed it.
        return (f"; no run's lift reached the weight: at most {lift:.4g} N ({_describe(point)}) against "
                f"{self.weight:.4g} N. The runs flew U = {min(speeds):.4g} to {max(speeds):.4g} m/s and alpha = "
                f"{min(alphas):.4g} to {max(alphas):.4g} deg: lift = weight may lie beyond them (lift grows as U^2: "
                f"start nearer it, from the [flight] velocity and angle_of_attack_deg, or allow more runs, [trim] "
                f"max_evaluations), or not exist within the bounds: then a smaller [vehicle] mass, wider bounds, or "
                f"[trim] mass = \"from-lift\" (the weight the wing carries)")

    def failure(self, keys) -> str:
        """The message of failed runs at ``keys`` (for a TrimError)."""
        runs = "; ".join(f"{_describe(k)}: {self.failed[k]}" for k in keys)
        return f"the run{'s' if len(keys) > 1 else ''} failed ({runs})"

    def __call__(self, point):
        k = self.key(point)
        if k in self.failed:  # not flown again
            raise TrimError("trim: " + self.failure([k]) + "\n" + format_evaluations(self.log), self.log)
        if k not in self.cache:
            self._check_budget(1)
            self._store(k, self.fn(*k))
        return self.cache[k]

    def many(self, points: list, tolerate: bool = False):
        """The (X, Z, M) of every point, in one batch where any are new; with ``tolerate``, None for a point whose
        run failed (the batch's FailedRun), else a TrimError naming it."""
        new = list(dict.fromkeys(self.key(p) for p in points if self.key(p) not in self.cache
                                 and self.key(p) not in self.failed))
        if new:
            self._check_budget(len(new))
            vals = self.batch(new) if self.batch is not None else [self.fn(*k) for k in new]
            for k, v in zip(new, vals):
                if isinstance(v, FailedRun):
                    self.failed[k] = v.message
                else:
                    self._store(k, v)
        failed = [k for k in dict.fromkeys(self.key(p) for p in points) if k in self.failed]
        if failed and not tolerate:
            raise TrimError("trim: " + self.failure(failed) + "\n" + format_evaluations(self.log), self.log)
        return [self.cache.get(self.key(p)) for p in points]


def format_evaluations(log: list[dict]) -> str:
    """Table of evaluated conditions (for messages)."""
    incidence = any("tail_incidence_deg" in e for e in log)
    lines = ["  U [m/s]   alpha [deg]" + ("   i_t [deg]" if incidence else "") + "   X_wind [N]     Z_wind [N]     M [N m]"]
    for e in log:
        it = f"  {e['tail_incidence_deg']:10.4f}" if incidence else ""
        lines.append(f"  {e['velocity']:8.4f}  {e['angle_of_attack_deg']:10.4f}{it}  {e['X_wind']:+.5e}  "
                     f"{e['Z_wind']:+.5e}  {e['M']:+.5e}")
    return "\n".join(lines)


class _Done(Exception):
    def __init__(self, x: float):
        self.x = x


def trim(forces: ForceFn, velocity: float, angle_of_attack: float, settings: TrimSettings,
         batch: BatchFn | None = None) -> TrimResult:
    """Solve the trim equations (module docstring) from the start (velocity [m/s], alpha [rad], and
    settings.tail_incidence [rad] when it is an unknown).

    forces(U, alpha) -> (X, Z, M) body axes about the CG, or forces(U, alpha, i_t) when "tail_incidence" is an
    unknown; batch(list of such points) -> list of (X, Z, M), optional, evaluates a scan or a Jacobian's columns
    at once (e.g. in parallel). Raises TrimError when no equilibrium exists within the bounds or the budget runs
    out, ValueError for an inconsistent choice of unknowns.
    """
    f = _Cached(forces, batch, settings.max_evaluations,
                None if settings.mass is None else settings.mass * settings.gravity)
    try:
        return _trim(f, velocity, angle_of_attack, settings)
    except TrimError as error:  # a failure with a given mass: how far the runs' lift fell short of its weight
        hint = f.lift_hint() if "Z" in settings.equations() and not f.failed else ""  # not from a few runs
        if not hint and "exhausted" in str(error).partition("\n")[0]:
            hint = f.nearest_hint(settings)
        if not hint:
            raise
        head, _, table = str(error).partition("\n")
        raise TrimError(head + hint + ("\n" + table if table else ""), error.evaluations) from None


def _trim(f: "_Cached", velocity: float, angle_of_attack: float, settings: TrimSettings) -> TrimResult:
    """:func:`trim` on the cached forces ``f``."""
    eqs = settings.equations()
    unknowns = tuple(settings.unknowns)
    vb, ab, ib = settings.velocity_bounds, settings.alpha_bounds, settings.tail_incidence_bounds
    if not (vb[0] < vb[1] and ab[0] < ab[1] and ib[0] < ib[1]) or vb[0] <= 0:
        raise ValueError(f"trim bounds must be increasing with a positive velocity: {vb}, {ab}, {ib}")
    with_incidence = "tail_incidence" in unknowns
    start = [float(np.clip(velocity, *vb)), float(np.clip(angle_of_attack, *ab))]
    if with_incidence:
        start.append(float(np.clip(settings.tail_incidence, *ib)))
    start = tuple(start)
    g = settings.gravity
    index = {"velocity": 0, "angle_of_attack": 1, "tail_incidence": 2}

    def residuals(point) -> np.ndarray:
        X, Z, M = f(point)
        Xw, Zw = _to_wind(X, Z, point[1])
        return np.array([Xw if e == "X" else (Zw + settings.mass * g if e == "Z" else M) for e in eqs])

    if with_incidence:
        # M = 0 is solved for the tail incidence at every flight point the outer solver visits (_TailBalance):
        # the tail's moment is nearly linear in its incidence but scales with the dynamic pressure, so Newton on
        # (U, i_t) together mispredicts M far from the start (a step in U changes the incidence that balances it)
        balance = _TailBalance(f, settings)
        flight = [u for u in unknowns if u != "tail_incidence"]
        keep = [k for k, e in enumerate(eqs) if e != "M"]
        flight_eqs = [eqs[k] for k in keep]

        def balanced_residuals(point) -> np.ndarray:
            return residuals(balance(point))[keep]

        if len(flight) == 1:
            point = _solve_1d(f, balanced_residuals, start, flight[0], flight_eqs[0], settings,
                              scan_residuals=lambda p: residuals(p)[keep])
        else:
            point = _solve_newton(f, balanced_residuals, start, [index[u] for u in flight], flight_eqs, settings,
                                  far_start=lambda: _newton_start(f, lambda p: residuals(p)[keep], start, settings))
        point = balance(point)
        M = f(point)[2]
        if abs(M) > settings.moment_tolerance:
            at_bound = point[2] in (settings.tail_incidence_bounds[0], settings.tail_incidence_bounds[1])
            raise TrimError(
                (f"trim: the tail cannot balance the pitching moment within tail_incidence_bounds_deg at the "
                 f"equilibrium {_describe(point)}: M = {M:+.4g} N m" if at_bound else
                 f"trim: M = 0 not reached to moment_tolerance = {settings.moment_tolerance:g} N m by the tail "
                 f"incidence at the equilibrium {_describe(point)} (M = {M:+.4g} N m after "
                 f"{_TailBalance.ITERATIONS} secant steps): the runs' cycle means scatter by more than the tolerance; "
                 f"loosen [trim] moment_tolerance or tighten [aero] periodic_tolerance")
                + "\n" + format_evaluations(f.log), f.log)
    elif len(unknowns) == 1:
        point = _solve_1d(f, residuals, start, unknowns[0], eqs[0], settings)
    else:
        point = _solve_newton(f, residuals, start, [index[u] for u in unknowns], eqs, settings,
                              far_start=lambda: _newton_start(f, residuals, start, settings))
    U, a = point[0], point[1]
    X, Z, M = f(point)
    Xw, Zw = _to_wind(X, Z, a)
    mass = -Zw / g if settings.mass is None else settings.mass
    tail = -M if settings.tail else 0.0
    residual = {"X": Xw, "Z": Zw + mass * g, "M": M + tail}
    converged = abs(Xw) <= settings.force_tolerance if "X" in eqs else True
    if "Z" in eqs:
        converged = converged and abs(residual["Z"]) <= settings.force_tolerance
    if "M" in eqs:
        converged = converged and abs(residual["M"]) <= settings.moment_tolerance
    msg = "trimmed" if converged else "bracket closed to tolerance without reaching the force tolerance"
    unsolved = [k for k in ("X", "Z") if k not in eqs and not (k == "Z" and settings.mass is None)]
    if unsolved:
        msg += f"; not solved (reported only): {', '.join(unsolved)}"
    failed_scan = [{**_point_entry(k), "message": f.failed[k]} for k in f.left_out]
    if failed_scan:
        several = len(failed_scan) > 1
        msg += (f"; the scan's run{'s' if several else ''} at " + "; ".join(_describe(k) for k in f.left_out)
                + f" failed and {'were' if several else 'was'} left out")
    if settings.mass is None and mass <= 0:
        raise TrimError(f"trim: mean lift {-Zw:.4g} N is not positive at the equilibrium "
                        f"(U = {U:.4g} m/s, alpha = {np.degrees(a):.4g} deg): mass from lift impossible\n"
                        + format_evaluations(f.log), f.log)
    return TrimResult(U, a, float(mass), float(tail), {"X": X, "Z": Z, "M": M},
                      {k: float(v) for k, v in residual.items()}, bool(converged), eqs, f.log, msg,
                      float(point[2]) if with_incidence else None, failed_scan)


class _TailBalance:
    """The tail incidence i_t that makes M = 0 (to moment_tolerance) at a flight point (U, alpha).

    The moment is modelled as M = U^2 (m(U) + sigma i_t): the tail's moment slope scales with the dynamic
    pressure, and m(U) (the wings' and the tail's moment at zero incidence, per U^2) is interpolated linearly in
    U between the runs already made at this alpha: every evaluation, the scan's at the starting incidence too,
    informs it. The first incidence tried is the model's; secant steps follow (each updating sigma), at most
    ITERATIONS. sigma starts from a forward difference. Returns the point (U, alpha, i_t), at the bound of the
    incidence when M = 0 lies beyond it, or at the best incidence tried when the runs' cycle means scatter by
    more than the tolerance (trim() judges the solution's M)."""

    ITERATIONS = 6

    def __init__(self, f: _Cached, s: TrimSettings):
        self.f, self.s = f, s
        self.lo, self.hi = s.tail_incidence_bounds
        self.known: dict[tuple, float] = {}
        self.sigma: float | None = None  # dM/di_t / U^2 [N m s^2/m^2 per rad]

    def _moment(self, U: float, a: float, i: float) -> float:
        M = float(self.f((U, a, i))[2])
        if not np.isfinite(M):
            raise TrimError(f"trim: the run at {_describe((U, a, i))} returned a non-finite pitching moment ({M})\n"
                            + format_evaluations(self.f.log), self.f.log)
        return M

    def _predict(self, U: float, a: float) -> float | None:
        """The incidence the model balances at U, from the cached runs at this alpha (None without any)."""
        runs = [(k[0], M / k[0] ** 2 - self.sigma * k[2]) for k, (_, _, M) in self.f.cache.items()
                if len(k) == 3 and abs(k[1] - a) < 1e-12 and np.isfinite(M)]
        if not runs:
            return None
        speeds = sorted({u for u, _ in runs})
        m = np.array([np.mean([v for u, v in runs if u == w]) for w in speeds])
        zero = float(np.interp(U, speeds, m)) if len(speeds) == 1 or speeds[0] <= U <= speeds[-1] else \
            float(np.polyval(np.polyfit(speeds[:2] if U < speeds[0] else speeds[-2:],
                                        m[:2] if U < speeds[0] else m[-2:], 1), U))
        guess = -zero / self.sigma if self.sigma else float("nan")
        return float(np.clip(guess, self.lo, self.hi)) if np.isfinite(guess) else None

    def __call__(self, point) -> tuple:
        U, a = float(point[0]), float(point[1])
        key = (round(U, 12), round(a, 12))
        if key in self.known:
            return (U, a, self.known[key])
        if self.sigma is None:
            i0 = float(np.clip(point[2], self.lo, self.hi))
            h = self.s.fd_incidence_step if i0 + self.s.fd_incidence_step <= self.hi else -self.s.fd_incidence_step
            self.f.many([(U, a, i0), (U, a, i0 + h)])
            M0, M1 = self._moment(U, a, i0), self._moment(U, a, i0 + h)
            if M1 == M0:
                raise TrimError(f"trim: the pitching moment does not change with the tail incidence at "
                                f"{_describe((U, a, i0))} (M = {M0:+.4g} N m at i_t and i_t + {np.degrees(h):.3g} "
                                f"deg): the tail cannot trim it\n" + format_evaluations(self.f.log), self.f.log)
            self.sigma = (M1 - M0) / h / U ** 2
        guess = self._predict(U, a)
        i = float(np.clip(point[2], self.lo, self.hi)) if guess is None else guess
        M = self._moment(U, a, i)
        best = (abs(M), i)
        for _ in range(self.ITERATIONS):
            if abs(M) <= self.s.moment_tolerance:
                break
            new = float(np.clip(i - M / (self.sigma * U ** 2), self.lo, self.hi))
            if new == i:  # the incidence that balances M lies beyond the bounds
                break
            M_new = self._moment(U, a, new)
            if M_new != M:  # the secant slope (a slope of 0 would stop the steps: kept from before then)
                self.sigma = (M_new - M) / (new - i) / U ** 2
            i, M = new, M_new
            best = min(best, (abs(M), i))
        self.known[key] = best[1]
        return (U, a, best[1])


def _solve_1d(f: _Cached, residuals, start: tuple, unknown: str, eq: str, s: TrimSettings,
              scan_residuals=None) -> tuple:
    """Scan, then Brent in the sign-change bracket nearest the start. ``scan_residuals`` (default
    ``residuals``) judges the scan's points: with a tail incidence to balance, the scan's runs at the starting
    incidence (the force equation hardly depends on it), and Brent's iterates balanced."""
    scan_r = residuals if scan_residuals is None else scan_residuals
    lo, hi = s.velocity_bounds if unknown == "velocity" else s.alpha_bounds
    j = 0 if unknown == "velocity" else 1
    x0 = start[j]
    xtol = s.velocity_tolerance if unknown == "velocity" else s.alpha_tolerance

    def point(x: float) -> tuple:
        return start[:j] + (float(x),) + start[j + 1:]

    def r(x: float) -> float:
        return float(residuals(point(x))[0])

    if scan_residuals is None and abs(r(x0)) <= s.force_tolerance:
        return point(x0)
    grid, failed = _scan(f, point, lo, hi, x0, s)
    if failed:  # the bracket is sought among the others
        if grid.size < 2:
            raise TrimError("trim: " + f.failure(failed) + ": fewer than two of the scan's runs are left to "
                            "bracket the equilibrium; narrow the [trim] bounds away from the failing runs\n"
                            + format_evaluations(f.log), f.log)
    vals = np.array([float(scan_r(point(x))[0]) for x in grid])
    hit = np.flatnonzero(np.abs(vals) <= s.force_tolerance)
    if hit.size and scan_residuals is None:
        return point(grid[hit[np.argmin(np.abs(grid[hit] - x0))]])
    brackets = np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0)
    if brackets.size == 0:
        name = "thrust - drag (X)" if eq == "X" else "Z + m g"
        unit = "m/s" if unknown == "velocity" else "deg"
        shown = grid if unknown == "velocity" else np.degrees(grid)
        above = bool(np.all(vals > 0))
        trend = "exceeds zero" if above else "stays below zero"
        where = "speed" if unknown == "velocity" else "angle of attack"
        meaning = ("" if eq != "X" else f" (thrust exceeds drag at every {where})" if above
                   else f" (drag exceeds thrust at every {where})")
        if failed:  # the sign change may lie where the runs failed: no bound to widen then
            flew = ", ".join(f"{v:.4g}" for v in shown)
            raise TrimError(
                f"trim: no sign change of {name} among the scan's runs that flew ({unknown} {flew} {unit}: it "
                f"{trend}{meaning}); the equilibrium may lie where the runs failed: {f.failure(failed)}; narrow the "
                f"[trim] bounds to where the runs fly, or make them fly there\n" + format_evaluations(f.log), f.log)
        raise TrimError(
            f"trim: no equilibrium within the bounds: {name} {trend} for every {unknown} scanned in "
            f"[{shown[0]:.4g}, {shown[-1]:.4g}] {unit}{meaning}; "
            f"widen [trim] bounds or change the drag/kinematics\n" + format_evaluations(f.log), f.log)
    mids = 0.5 * (grid[brackets] + grid[brackets + 1])
    i = brackets[np.argmin(np.abs(mids - x0))]
    if scan_residuals is not None:
        # the scan judged its points at the starting tail incidence; balanced, the root may lie in another
        # interval: the intervals are tried with their ends balanced, the scan's brackets first, nearest the start
        balanced: dict[int, float] = {}

        def at(k: int) -> float:
            if k not in balanced:
                balanced[k] = r(grid[k])
            return balanced[k]

        middle = 0.5 * (grid[:-1] + grid[1:])
        order = sorted(range(grid.size - 1), key=lambda k: (k not in set(brackets.tolist()), abs(middle[k] - x0)))
        for k in order:
            for end in (k, k + 1):
                if abs(at(end)) <= s.force_tolerance:
                    return point(grid[end])
            if np.sign(at(k)) * np.sign(at(k + 1)) < 0:
                i = k
                break
        else:
            raise TrimError(f"trim: no equilibrium within the bounds once the tail balances M at the scanned "
                            f"{unknown} values\n" + format_evaluations(f.log), f.log)

    def r_stop(x: float) -> float:
        v = r(x)
        if abs(v) <= s.force_tolerance:
            raise _Done(x)
        return v

    try:
        x = brentq(r_stop, grid[i], grid[i + 1], xtol=xtol, rtol=4 * np.finfo(float).eps,
                   maxiter=max(s.max_evaluations, 1))
    except _Done as done:
        x = done.x
    return point(float(x))


def _scan(f: _Cached, point, lo: float, hi: float, x0: float, s: TrimSettings) -> tuple[np.ndarray, list]:
    """(the values of one unknown whose runs flew, the keys of those that failed) of a scan of ``scan_points`` values
    across [lo, hi] and the start x0, flown in one batch (``point(x)``: the flight point at x); a failed run is left
    out and named in the result (``left_out``: module docstring)."""
    grid = np.unique(np.append(np.linspace(lo, hi, max(int(s.scan_points), 2)), x0))
    f.many([point(x) for x in grid], tolerate=True)
    failed = [f.key(point(x)) for x in grid if f.key(point(x)) in f.failed]
    f.left_out.extend(k for k in failed if k not in f.left_out)
    return np.array([x for x in grid if f.key(point(x)) not in f.failed]), failed


def _newton_start(f: _Cached, residuals, start: tuple, s: TrimSettings) -> tuple:
    """Where Newton on the velocity and the angle of attack starts again when its first step from the start reaches
    beyond its trust region (_solve_newton's far_start): the speed at which thrust = drag at the starting
    incidence, interpolated in a scan of the velocity bounds (``scan_points`` runs and the start, in one batch) in the
    sign change of X_w (``residuals(point)[0]``) nearest the starting speed; the start itself where the scan shows
    none. Thrust - drag is far from linear in the speed and nearly flat at a slow start: from 6 m/s Newton walked to
    slow, steep flight, away from the trim at 18 m/s, and spent its runs (a user's trial); at the thrust = drag speed
    the lift is what is left to balance, nearly linear in the incidence. A scan's failed run is left out, as the
    one-unknown scan's (module docstring)."""
    def point(x: float) -> tuple:
        return (float(x),) + tuple(start[1:])

    speeds, _ = _scan(f, point, *s.velocity_bounds, start[0], s)
    if speeds.size < 2:
        return start
    thrust = np.array([float(residuals(point(x))[0]) for x in speeds])
    brackets = np.flatnonzero(np.sign(thrust[:-1]) * np.sign(thrust[1:]) < 0)
    if brackets.size == 0:
        return start
    i = brackets[np.argmin(np.abs(0.5 * (speeds[brackets] + speeds[brackets + 1]) - start[0]))]
    speed = speeds[i] - thrust[i] * (speeds[i + 1] - speeds[i]) / (thrust[i + 1] - thrust[i])
    return (float(speed),) + tuple(start[1:])


def _point_entry(point: tuple) -> dict:
    """A flight point (U, alpha[, i_t]) as the evaluations' records give it: velocity, angle_of_attack_deg and
    tail_incidence_deg."""
    entry = {"velocity": point[0], "angle_of_attack_deg": float(np.degrees(point[1]))}
    if len(point) == 3:
        entry["tail_incidence_deg"] = float(np.degrees(point[2]))
    return entry


def _describe(point: tuple) -> str:
    text = f"U = {point[0]:.4g} m/s, alpha = {np.degrees(point[1]):.4g} deg"
    return text + (f", i_t = {np.degrees(point[2]):.4g} deg" if len(point) == 3 else "")


def _solve_newton(f: _Cached, residuals, start: tuple, free: list[int], eqs: list[str], s: TrimSettings,
                  far_start=None) -> tuple:
    """Newton on the unknowns ``free`` (indices into the point (U, alpha[, i_t])), each residual scaled by its
    tolerance (forces by force_tolerance, M by moment_tolerance: the step weighs a newton against a newton-metre
    as the tolerances do), converged when every scaled residual is at most 1.

    The Jacobian is taken by forward differences (its columns in one batch) at the start and whenever a step
    fails, and updated by Broyden's rank-one formula after every accepted step (Dennis & Schnabel 1996, Numerical
    Methods for Unconstrained Optimization and Nonlinear Equations, section 8.1): one run per iteration instead
    of n + 1. A step is limited to a quarter of each unknown's bounds (a trust region: thrust - drag is far from
    linear in the speed, and a full step from a distant start leaves the region where the linearisation holds)
    and halved until the scaled residual norm decreases. ``far_start``: called once, where the first step from the
    start reaches beyond that region (the start far from the equilibrium, where the linearisation says little), for
    a better start (:func:`_newton_start`), from which the search begins again."""
    bounds = [s.velocity_bounds, s.alpha_bounds, s.tail_incidence_bounds]
    fd = [s.fd_velocity_step, s.fd_alpha_step, s.fd_incidence_step]
    lo = np.array([bounds[j][0] for j in free])
    hi = np.array([bounds[j][1] for j in free])
    h = np.array([fd[j] for j in free])
    reach = 0.25 * (hi - lo)
    scale = np.array([s.moment_tolerance if e == "M" else s.force_tolerance for e in eqs])
    n = len(free)

    def point(x: np.ndarray) -> tuple:
        p = list(start)
        for k, j in enumerate(free):
            p[j] = float(x[k])
        return tuple(p)

    def scaled(x: np.ndarray) -> np.ndarray:
        return residuals(point(x)) / scale

    def jacobian(x: np.ndarray, r: np.ndarray) -> np.ndarray:
        steps = [h[k] if x[k] + h[k] <= hi[k] else -h[k] for k in range(n)]  # stay inside the bounds
        perturbed = [x + steps[k] * np.eye(n)[k] for k in range(n)]
        f.many([point(p) for p in perturbed])  # the columns in one batch (in parallel where batch allows)
        return np.column_stack([(scaled(perturbed[k]) - r) / steps[k] for k in range(n)])

    x = np.array([start[j] for j in free])
    r = scaled(x)
    J, fresh = None, False
    while np.max(np.abs(r)) > 1.0:
        if J is None:
            J, fresh = jacobian(x, r), True
        try:
            dx = -np.linalg.solve(J, r)
        except np.linalg.LinAlgError:
            if not fresh:
                J = None
                continue
            raise TrimError(f"trim: singular Jacobian of ({', '.join(eqs)}) in the unknowns: the forces do not "
                            f"depend on them near {_describe(point(x))}\n" + format_evaluations(f.log),
                            f.log) from None
        limit = min(1.0, float(np.min(reach / np.maximum(np.abs(dx), 1e-300))))
        if limit < 1.0 and far_start is not None:
            better, far_start = far_start(), None
            moved = np.array([better[j] for j in free])
            if np.any(moved != x):
                x, J = moved, None
                r = scaled(x)
                continue
        dx *= limit
        step, norm0 = 1.0, np.linalg.norm(r)
        while True:
            xn = np.clip(x + step * dx, lo, hi)
            rn = scaled(xn)
            if np.linalg.norm(rn) < norm0 or step < 1.0 / 8:
                break
            step *= 0.5
        gained = np.linalg.norm(rn) < norm0
        slow = np.linalg.norm(rn) > 0.99 * norm0  # under 1 % gained (or lost)
        if slow and fresh:  # even a fresh Jacobian's step gains nothing: a floor of the residual
            if np.any((xn == lo) | (xn == hi)):
                raise TrimError("trim: no equilibrium within the bounds: the Newton step leaves the bounds at "
                                f"{_describe(point(xn))}\n" + format_evaluations(f.log), f.log)
            best = rn if gained else r
            raise TrimError(
                f"trim: Newton has stalled at {_describe(point(xn if gained else x))}: residual "
                f"{(best * scale).tolist()}, {np.max(np.abs(best)):.3g} times the tolerances: no equilibrium within "
                f"the bounds, or the runs' cycle means scatter by more than the tolerances\n"
                + format_evaluations(f.log), f.log)
        if gained:
            s_ = xn - x
            if np.dot(s_, s_) > 0:
                J = J + np.outer(rn - r - J @ s_, s_) / np.dot(s_, s_)
            x, r = xn, rn
        fresh = False
        if slow:  # Broyden's Jacobian has drifted: take it afresh here
            J = None
    return point(x)
