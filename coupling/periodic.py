"""Periodicity of a flapping run: the one test, and the loop that runs cycles until it passes.

A flapping wing (rigid or coupled) reaches a periodic state once its starting transient
(the impulsive start of the wake, the free vibration of the structure) has died out.
After each cycle from the second on, the cycle is compared with the previous one
(:class:`PeriodicityTest`):

- ``measure = "means"`` (the loads): the change of each signal's cycle mean from the
  previous cycle, divided by its group's amplitude, the largest half peak-to-peak range of
  the group's signals over the cycle; for the body loads (X, Z, M) the groups are the
  forces (X, Z) and the moment (M), so a thrust change is measured against the force
  swing, not against the small mean thrust;
- ``measure = "waveform"`` (a response history, e.g. nodal deflections): the largest change
  of any sample, max_t |x_k(t) - x_k-1(t)|, divided by the group's amplitude, so a
  lingering free vibration that leaves the means alone is caught too.

Where a group's amplitude is below STEADY_SHARE of its largest cycle mean (a wing that does not
flap) that share of the mean is the scale instead (:meth:`PeriodicityTest.scales`): a swing that
vanishes is no measure, and a steady wing was never called periodic (cycle change 3.2 after 3
cycles of a prescribed wake that had settled to 0.2 % of its lift; a user's trial, 2026-12-24). A
flapping wing's swing is several times its mean, and its measure is the swing's as before.

A moment small because the CG lies near the wing's aerodynamic centre has a small swing and a small mean, whatever
the forces do: with ``moment_lever`` (the wing's mean chord) the moment's scale is not below the moment that
STEADY_SHARE of the largest mean force makes at that lever (a steady wing with its CG on its root's quarter chord,
M = 1.3e-4 N m beside a lift of 0.34 N, was never called periodic: its cycle change 0.032 where the moment moved by
4e-7 N m, its centre of pressure by 1e-5 chords, a trial). Where the floor holds, the moment's change is that of
the centre of pressure of the mean force, in tenths of a chord: a tolerance of 1e-3 asks it to move by under 1e-4
chords a cycle. A flapping wing's moment swings by 0.2 to 0.5 times its force swing times its chord (the bundled
rigid cases, measured 2026-12-25), far above a tenth of its mean force at that lever, so there the swing stays the
measure.

The run is periodic when the change is below the tolerance. A one-cycle change measures
what the last cycle moved, not what is left: a transient that decays by a factor q per
cycle still has q / (1 - q) times the change to go, which for a lightly damped mode
(q near 1) is many times the change; give such a structure damping or a tighter tolerance.
:func:`run_cycles` drives any
stepper (one call per time step, returning the monitored signals) through whole cycles
until the test passes, or for a fixed count of cycles. Example::

    >>> import numpy as np
    >>> test = PeriodicityTest(1e-3, groups=((0,),))
    >>> out = run_cycles(lambda k: (np.sin(2 * np.pi * k / 20) + 0.5 ** (k // 20),), 20, 30, test)
    >>> out.periodic, out.cycles
    (True, 11)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, NamedTuple, Optional, Sequence

import numpy as np
from scipy import stats

from .interfaces import CouplingError

STEADY_SHARE = 0.1
"""The share of a group's largest cycle mean below which its swing is not the periodicity test's scale (module
docstring)."""

LOAD_GROUPS = ((0, 1), (2,))
"""Signal groups of the body loads (X, Z, M): forces, moment."""


@dataclass(frozen=True)
class PeriodicityTest:
    """The periodicity test of the module docstring.

    tolerance: the largest relative change of a periodic run; groups: tuples of signal
    indices that share one amplitude (default: every signal its own); measure: "means" or
    "waveform"; floor: the smallest amplitude used, per group (guards an idle signal); moment_lever [m]: the last
    group's scale is at least STEADY_SHARE of the first group's largest cycle mean times it (the body loads' moment
    against the forces': module docstring; 0: none).
    """

    tolerance: float
    groups: Optional[tuple[tuple[int, ...], ...]] = LOAD_GROUPS
    measure: str = "means"
    floor: Sequence[float] = (1e-12, 1e-15)
    moment_lever: float = 0.0

    def __post_init__(self):
        if self.measure not in ("means", "waveform"):
            raise ValueError(f"unknown periodicity measure {self.measure!r}")
        if not self.tolerance > 0.0:
            raise ValueError("the periodicity tolerance must be positive")

    def change(self, previous: np.ndarray, current: np.ndarray) -> float:
        """Relative change (module docstring) between two cycles of samples (steps, signals)."""
        prev = np.asarray(previous, dtype=float).reshape(len(previous), -1)
        cur = np.asarray(current, dtype=float).reshape(len(current), -1)
        if prev.shape != cur.shape:
            raise ValueError(f"cycles of different shapes {prev.shape} and {cur.shape}")
        if self.measure == "means":
            delta = np.abs(cur.mean(axis=0) - prev.mean(axis=0))
        else:
            delta = np.abs(cur - prev).max(axis=0)
        return float(np.max(delta / self.scales(cur[None])))

    def scales(self, cycles: np.ndarray) -> np.ndarray:
        """Each signal's scale (signals,) over ``cycles`` (cycles, steps, signals): its group's amplitude, the largest
        half peak-to-peak range of the group's signals over a cycle, but not below STEADY_SHARE of the largest
        magnitude of a group signal's cycle mean (a wing that does not flap: module docstring) nor the group's
        floor; the last group's not below STEADY_SHARE of the first group's largest mean times ``moment_lever``."""
        groups = self.groups or tuple((j,) for j in range(cycles.shape[2]))
        half_range = 0.5 * (cycles.max(axis=1) - cycles.min(axis=1)).max(axis=0)
        mean = np.abs(cycles.mean(axis=1)).max(axis=0)
        scales = np.empty(cycles.shape[2])
        for g, members in enumerate(groups):
            members = list(members)
            floor = self.floor[min(g, len(self.floor) - 1)]
            scales[members] = max(float(half_range[members].max()), STEADY_SHARE * float(mean[members].max()), floor)
        if self.moment_lever > 0.0 and len(groups) > 1:
            last = list(groups[-1])
            forces = list(groups[0])
            scales[last] = np.maximum(scales[last], STEADY_SHARE * float(mean[forces].max()) * self.moment_lever)
        return scales

    def periodic(self, change: float) -> bool:
        return bool(change < self.tolerance)


TREND_CONFIDENCE = 0.95
"""Confidence at which :class:`CycleScatter` calls the cycle changes falling or growing (one-sided), or the cycle
means drifting (two-sided, over the signals together)."""


@dataclass(frozen=True)
class CycleScatter:
    """How the cycle means of a run that did not become periodic moved over its last cycles.

    ``changes``: the test's change of every cycle from the second (``changes[i]`` between cycles i + 1
    and i + 2, 1-based). The window is the last half of the cycles after the first, at least 3
    (``first_cycle`` .. ``last_cycle``, 1-based). ``decay``: the factor by which the changes into and
    within the window fall per cycle (a least-squares line through their logarithms), and ``trend`` what
    the window shows at ``TREND_CONFIDENCE`` (Student's t on the slopes of lines through the changes'
    logarithms and through each signal's cycle means): "falling", the changes fall (a transient still dying
    out, which more cycles make periodic); "growing", they grow (a run moving away from a periodic state);
    "drifting", the changes neither fall nor grow but a signal's cycle means move one way (a slow
    transient, or a state still changing); "none", neither: the cycle means scatter about their average,
    which more cycles leave where it is (a chaotic free wake: slow flight at a high Strouhal number, a
    shedding leading edge), or a transient too slow to show over the window. ``means``: each signal's
    mean over the window's cycles (meaningful when the trend is "none"); ``standard_errors``: their
    standard errors, the cycle means' standard deviation over the root of their number, which is their
    uncertainty if the cycle means scatter independently (a free wake's are correlated from cycle to
    cycle, and then it is larger); ``relative_error``: the largest standard error over its group's
    amplitude, as the test measures a change. Over a window of 3 to 4 cycles (10 cycles run or fewer) the
    tests have 1 or 2 degrees of freedom: a slow trend often shows as "none".
    """

    first_cycle: int
    last_cycle: int
    changes: tuple
    decay: float
    trend: str
    means: tuple
    standard_errors: tuple
    relative_error: float

    def cycles_to(self, tolerance: float) -> int | None:
        """More cycles a falling transient needs until its change is below ``tolerance`` (None otherwise)."""
        if self.trend != "falling":
            return None
        last = self.changes[-1]
        if last < tolerance:
            return 0
        return int(np.ceil(np.log(tolerance / last) / np.log(self.decay)))

    def describe(self, tolerance: float, names: Sequence[str], cycles_key: str = "aero.max_cycles",
                 free_wake: bool = True) -> str:
        """What the window shows and what to do, for a warning (``cycles_key``: the setting of the cycle count;
        ``free_wake``: whether the run's wake is free, the one that can scatter)."""
        window = self.changes[self.first_cycle - 2:]
        span = f"cycles {self.first_cycle}-{self.last_cycle}"
        moved = f"the cycle changes into and over {span} are {', '.join(f'{c:.2g}' for c in window)}"
        if self.trend == "falling":
            return (f"{moved}: a transient, falling by a factor {self.decay:.2g} per cycle, about "
                    f"{self.cycles_to(tolerance)} more cycle(s) to the tolerance {tolerance:g} (raise {cycles_key})")
        if self.trend == "growing":
            return (f"{moved}: they grow (factor {self.decay:.2g} per cycle), the run moves away from a periodic "
                    f"state (an instability of the wake or of the coupling)")
        if self.trend == "drifting":
            return (f"{moved}: they neither fall nor grow, but the cycle means move one way over {span} (a slow "
                    f"transient, or a state still changing; more cycles would tell: raise {cycles_key})")
        averages = ", ".join(f"{n} = {m:.4g} +- {e:.2g}" for n, m, e in zip(names, self.means, self.standard_errors))
        cycles = self.last_cycle - self.first_cycle + 1
        if not free_wake:  # a prescribed wake does not scatter: a slow transient, which more cycles show
            return (f"{moved}: over {cycles} cycles they show no trend (factor {self.decay:.2g} per cycle, within the "
                    f"scatter); a prescribed wake does not scatter, so a transient too slow to show: raise "
                    f"{cycles_key}; averaged over {span}: {averages}")
        return (f"{moved}: they neither fall nor grow (factor {self.decay:.2g} per cycle, within the scatter), so the "
                f"cycle means scatter about their average, which more cycles will not make periodic (a chaotic free "
                f"wake, as in slow flight or with leading-edge shedding; or a transient too slow to show in "
                f"{cycles} cycles); averaged over {span}: {averages} (standard errors of independent cycles, "
                f"{self.relative_error:.2g} of the amplitude)")

    def summary(self, names: Sequence[str]) -> dict:
        """The summary.json form: the window, the trend, and the averages with their standard errors by name (null
        with a trend: a trend has no average to give)."""
        steady = self.trend == "none"
        return {"first_cycle": self.first_cycle, "last_cycle": self.last_cycle, "decay_per_cycle": self.decay,
                "trend": self.trend, "mean": dict(zip(names, self.means)) if steady else None,
                "standard_error": dict(zip(names, self.standard_errors)) if steady else None,
                "relative_error": self.relative_error if steady else None}


def cycle_scatter(cycles: Sequence[np.ndarray], test: PeriodicityTest) -> CycleScatter | None:
    """The :class:`CycleScatter` of a run's cycles of samples (each (steps, signals), the first the start-up);
    None with fewer than 4 cycles (a window of 3 after the first)."""
    cycles = [np.asarray(c, dtype=float).reshape(len(c), -1) for c in cycles]
    n = len(cycles)
    if n < 4:
        return None
    changes = tuple(test.change(cycles[i - 1], cycles[i]) for i in range(1, n))
    size = max(3, (n - 1) // 2)
    window = np.array(cycles[n - size:])  # (size, steps, signals)
    logs = np.log(np.maximum(np.array(changes[n - size - 1:]), 1e-300))  # the changes into and within the window
    slope, margin = _slope(logs, TREND_CONFIDENCE)
    means = window.mean(axis=1)  # (size, signals): the cycle means
    scales = test.scales(window)
    # a factor within 1e-9 of 1, or means that move by less than 1e-12 of their amplitude over the window, are
    # round-off, not a trend (a noise-free run would otherwise be classified by its last bits)
    if slope + margin < 0.0 and slope < -1e-9:
        trend = "falling"
    elif slope - margin > 0.0 and slope > 1e-9:
        trend = "growing"
    else:
        # each signal's drift at the same confidence over the signals together (Bonferroni)
        level = 1.0 - (1.0 - TREND_CONFIDENCE) / means.shape[1]
        drift = [_slope(means[:, j], 0.5 + 0.5 * level) for j in range(means.shape[1])]
        moving = [abs(b) > m and abs(b) * size > 1e-12 * scales[j] for j, (b, m) in enumerate(drift)]
        trend = "drifting" if any(moving) else "none"
    errors = means.std(axis=0, ddof=1) / np.sqrt(size)
    relative = float(np.max(errors / scales))
    return CycleScatter(n - size + 1, n, changes, float(np.exp(slope)), trend,
                        tuple(float(m) for m in means.mean(axis=0)), tuple(float(e) for e in errors), relative)


def _slope(y: np.ndarray, confidence: float) -> tuple[float, float]:
    """(slope, its margin at ``confidence``) of the least-squares line through y against 0, 1, 2, ... (Student's t
    quantile times the slope's standard error; y of at least 3 values)."""
    x = np.arange(y.size, dtype=float) - 0.5 * (y.size - 1)
    slope = float(x @ y / (x @ x))
    residual = y - y.mean() - slope * x
    se = float(np.sqrt(residual @ residual / (y.size - 2) / (x @ x)))
    return slope, float(stats.t.ppf(confidence, y.size - 2) * se)


class CycleOutcome(NamedTuple):
    """What :func:`run_cycles` did: cycles run, the last cycle change (inf after one cycle), periodic, and for a
    run that ended without being periodic how its last cycles scattered (:func:`cycle_scatter`)."""

    cycles: int
    change: float
    periodic: bool
    scatter: Optional[CycleScatter] = None


def run_cycles(step: Callable[[int], Sequence[float]], steps_per_cycle: int, max_cycles: int, test: PeriodicityTest,
               fixed_cycles: Optional[int] = None, cycle_end: Optional[Callable[[int], None]] = None) -> CycleOutcome:
    """Call ``step(k)`` for k = 0, 1, ... (the global step index) cycle after cycle until ``test`` passes
    (at most ``max_cycles``), or for exactly ``fixed_cycles`` cycles when given (the test is then only
    reported). ``step`` returns the monitored signals of step k; ``cycle_end(cycle)`` is called after each
    cycle (0-based)."""
    limit = fixed_cycles if fixed_cycles is not None else max_cycles
    history = []
    change, periodic = np.inf, False
    cycles = 0
    for cycle in range(limit):
        samples = np.array([step(cycle * steps_per_cycle + k) for k in range(steps_per_cycle)], dtype=float)
        cycles = cycle + 1
        if cycle_end is not None:
            cycle_end(cycle)
        if history:
            change = test.change(history[-1], samples)
            periodic = test.periodic(change)
            if fixed_cycles is None and periodic:
                break
        history.append(samples)
    scatter = None if periodic else cycle_scatter(history, test)
    return CycleOutcome(cycles, float(change), bool(periodic), scatter)


class PeriodicOutcome(NamedTuple):
    """What a converged :func:`periodic_scheme` did: cycle iterations (aero cycles run), the last deformation
    change, the last load change (the fluid's periodicity measure), and the last cycle's interface loads by
    phase (N, m, 3)."""

    cycles: int
    deformation_change: float
    load_change: float
    loads: np.ndarray


def structure_periodic_response(structure, loads: np.ndarray, test: PeriodicityTest, max_cycles: int):
    """Integrate ``structure`` (coupling.interfaces.Structure) cycle after cycle under the periodic interface
    loads ``loads`` (N, m, 3) — load k acts at the end of the step that reaches phase k — until the interface
    displacement's waveform is periodic by ``test``; returns (x (N, m, 3), cycles), the last cycle ordered by
    phase (x[k] at phase k; the interface velocity the fluid flies is x's derivative, :func:`periodic_derivative`)."""
    n = loads.shape[0]
    previous, change = None, float("inf")
    for cycle in range(1, max_cycles + 1):
        xs = [None] * n
        for j in range(1, n + 1):
            xs[j % n] = structure.advance(loads[j % n])  # the step's interface displacement
        x = np.array(xs)
        if previous is not None:
            change = test.change(previous, x.reshape(n, -1))
            if test.periodic(change):
                return x, cycle
        previous = x.reshape(n, -1)
    raise CouplingError(f"the structure did not reach a periodic response in {max_cycles} cycles under the "
                        f"cycle's loads (change {change:.3g}); give "
                        "[structure] damping (the periodic scheme needs it) or use coupling.scheme = \"strong\"")


def periodic_derivative(x: np.ndarray, period: float) -> np.ndarray:
    """dx/dt (N, ...) of a periodic history ``x`` (N, ...) sampled at N equal steps of one ``period`` [s] (sample k
    at t = k T / N): the derivative of its trigonometric interpolant (FFT along the first axis), exact for every
    harmonic below the Nyquist frequency; with N even the Nyquist term, whose derivative the samples do not
    determine, is dropped."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    spectrum = np.fft.rfft(x, axis=0)
    k = np.arange(spectrum.shape[0], dtype=float)
    if n % 2 == 0:
        k[-1] = 0.0
    factor = (2j * np.pi / period) * k
    return np.fft.irfft(spectrum * factor.reshape((-1,) + (1,) * (x.ndim - 1)), n, axis=0)


def periodic_scheme(fluid, structure, steps_per_cycle: int, acceleration, tolerance: float, max_iterations: int,
                    on_step: Callable[[int, np.ndarray], Sequence[float]], load_test: PeriodicityTest,
                    period: float, structure_cycles: int = 200, log=None) -> PeriodicOutcome:
    """The periodic coupling of the reference study (Yang et al.; ``coupling`` package docs).

    Iteration i: the fluid (coupling.interfaces.Fluid) flies one whole cycle, continuing its wake, on the
    deformation history D_i (the interface displacement x at every phase; D_1 = 0, the rigid wing) with its
    velocity x' = dD_i/dt (:func:`periodic_derivative` over the ``period`` [s]), step by step committed, and
    ``on_step(step, loads)`` returns the caller's monitored signals (the body loads X, Z, M) of each step;
    the structure is loaded with that cycle's interface loads until its response is periodic
    (:func:`structure_periodic_response`, waveform test at a tenth of ``tolerance``), giving D~_i; the
    deformation change |D~_i - D_i| / |D~_i| and the fluid's cycle change (``load_test`` on the monitored signals
    of cycles i and i - 1) are logged; both below their tolerances end the iteration, else D_i+1 =
    acceleration(D_i, D~_i) on the whole history. Without convergence in ``max_iterations`` cycles it raises
    CouplingError.

    Why the velocity is the history's own derivative, as a moving CFD mesh's grid velocity follows from its
    positions, and not the structure's (Newmark's) velocity: the step does not resolve a stiff wing's modes (omega
    dt >> 1) and average acceleration leaves their oscillation undamped in v while the sampled x hardly shows it.
    Measured on the bundled flexible bird wing 1000 times stiffer (first mode 870 Hz, omega dt = 14): the
    structure's velocity scaled by T / 2 pi was 10 times the displacement and changed by 40-140 % from one cycle
    iteration to the next, and the iteration, on x and that velocity, did not converge in 30 (deformation change
    1.0-1.2 for 6 iterations, then 1e-3 to 5e-3); with the derivative it converges in 8 (measured 2026-12-24). On
    the heavy spar wing of the tests the periodic solution agrees with the strong scheme's as before (forces within
    1.2e-3 of their amplitude, displacements within 1.0e-3, tests/fsi/test_fsi_runs.py) in 8 cycle iterations
    instead of 10.
    """
    if getattr(structure, "added_mass", None) is not None:
        raise ValueError("the periodic scheme has no iterate to balance a structure's added mass (coupling.beam)")
    n = steps_per_cycle
    m = fluid.points.shape[0]
    D = np.zeros((n, m, 3))  # x by phase
    # every interface coordinate in one group: the largest swing of the wing is the scale
    structure_test = PeriodicityTest(0.1 * tolerance, groups=(tuple(range(3 * m)),), measure="waveform")
    acceleration.initialize()
    previous_signals = None
    first = None
    change = deformation = np.inf
    history = []  # the deformation changes, for the message of a run that does not converge
    for iteration in range(1, max_iterations + 1):
        loads = np.empty((n, m, 3))
        signals = []
        velocity = periodic_derivative(D, period)
        for k in range(n):
            step = (iteration - 1) * n + k
            loads[k] = fluid.solve(step, D[k], velocity[k])
            fluid.commit()
            signals.append(on_step(step, loads[k]))
        signals = np.asarray(signals, dtype=float)
        if not np.all(np.isfinite(loads)):  # not 200 structure cycles of NaN before saying so
            raise CouplingError(f"the periodic coupling diverged at cycle iteration {iteration}: non-finite loads; "
                                f"{_diverged_remedy(acceleration)}", iteration, np.inf)
        if previous_signals is not None:
            change = load_test.change(previous_signals, signals)
        previous_signals = signals
        D_tilde, structure_cycles_run = structure_periodic_response(structure, loads, structure_test,
                                                                    structure_cycles)
        r = float(np.linalg.norm(D_tilde - D))
        scale = float(np.linalg.norm(D_tilde))
        deformation = r / scale if scale > 0.0 else (0.0 if r == 0.0 else np.inf)  # as the strong scheme's
        history.append(deformation)
        if log is not None:
            log.add(iteration, 1, deformation, change, structure_cycles_run)
        if not np.isfinite(r):
            raise CouplingError(f"the periodic coupling diverged at cycle iteration {iteration}: non-finite "
                                f"deformation; {_diverged_remedy(acceleration)}", iteration, deformation)
        first = r if first is None else first
        if deformation <= tolerance and load_test.periodic(change):
            acceleration.converged(D.ravel(), D_tilde.ravel())
            return PeriodicOutcome(iteration, deformation, change, loads)
        if iteration > 2 and r > 1e3 * first:
            raise CouplingError(f"the periodic coupling diverged at cycle iteration {iteration}: deformation change "
                                f"{deformation:.3g} grew {r / first:.3g} times; {_diverged_remedy(acceleration)}",
                                iteration, deformation)
        D = acceleration.update(D.ravel(), D_tilde.ravel()).reshape(D.shape)
    raise CouplingError(f"the periodic coupling did not converge in {max_iterations} cycle iterations: deformation "
                        f"change {deformation:.3g} (tolerance {tolerance:g}), load change {change:.3g} (tolerance "
                        f"{load_test.tolerance:g}); {_unconverged_remedy(history, tolerance, acceleration)}",
                        max_iterations, deformation)


def _diverged_remedy(acceleration) -> str:
    """What to try after a diverged cycle iteration, given the acceleration in use (a user's trial on IQN-ILS was told
    to use IQN-ILS)."""
    iqn = type(acceleration).__name__ == "IQNILS"
    return ("try a smaller coupling.relaxation (IQN-ILS's first step), or coupling.scheme = \"strong\" (the periodic "
            "scheme's structure sees no aerodynamic damping or added mass)" if iqn else
            "use acceleration = \"iqn-ils\" (it converged where constant relaxation diverged, a user's trial), or a "
            "smaller coupling.relaxation, or coupling.scheme = \"strong\"")


def _unconverged_remedy(history: list, tolerance: float, acceleration=None) -> str:
    """What the periodic scheme's last deformation changes say to do, by their trend over the last few iterations:
    falling (more iterations, about how many; a slow fall, IQN-ILS too), stalled near zero (a floor of the loads'
    own cycle-to-cycle scatter, which no iteration removes: a user's trial's stiff wing sat at 7e-4 for 13
    iterations with a free wake, told a light wing needed the strong scheme), stalled far from it (no convergence at
    all: changes near 1 were told to loosen a tolerance that cannot exceed 1, a user's trial), or growing (a light
    wing, whose structure here sees no aerodynamic damping or added mass)."""
    last = np.asarray(history[-4:], dtype=float)
    shown = ", ".join(f"{v:.2g}" for v in last)
    iqn = type(acceleration).__name__ == "IQNILS"
    if last.size < 2 or not np.all(np.isfinite(last)) or np.any(last <= 0.0):
        return "raise coupling.max_iterations, or use coupling.scheme = \"strong\""
    rate = float(np.exp(np.mean(np.diff(np.log(last)))))  # the change's factor per iteration
    falling = rate < 0.8 or (rate < 1.0 and bool(np.all(np.diff(last) < 0.0)))
    if falling:
        more = max(1, int(np.ceil(np.log(tolerance / last[-1]) / np.log(rate) - 1e-9)))
        slow = "" if rate < 0.8 or iqn else ", or acceleration = \"iqn-ils\", which converges in fewer"
        return (f"its last changes {shown} fall by {rate:.2g} per iteration: raise coupling.max_iterations (about "
                f"{more} more){slow}")
    if rate <= 1.25 and last[-1] < STALLED_FLOOR:
        return (f"its last changes {shown} no longer fall: the loads' own cycle-to-cycle scatter (a free wake's) sets "
                "a floor no iteration removes: loosen coupling.tolerance above it, or use coupling.scheme = "
                "\"strong\" (each cycle iteration also flies another cycle: the wake grows unless "
                "aero.wake_length_cycles ends it)")
    if rate <= 1.25:
        return (f"its last changes {shown} stay far from zero: the iteration does not converge on this wing (the "
                "periodic scheme's structure sees no aerodynamic damping or added mass: it needs a wing heavy against "
                "the air it moves)" + ("" if iqn else "; try acceleration = \"iqn-ils\"")
                + ", or use coupling.scheme = \"strong\"")
    return (f"its last changes {shown} grow: a light wing needs coupling.scheme = \"strong\" (the periodic scheme's "
            "structure sees no aerodynamic damping or added mass)")


STALLED_FLOOR = 0.05
"""A deformation change that stalls below this is read as the loads' scatter floor; above it, as no convergence."""
