"""The small protocols through which the coupling schemes reach the two solvers, and what they report.

The interface data are flat arrays over the aerodynamic points (the lattice vertices), in
the wing frame: displacements x and velocities x' [m, m/s] from the structure, loads [N]
from the fluid. A scheme (``coupling.schemes``, ``coupling.periodic``) only calls:

- :class:`Fluid`: ``points`` the interface points; ``solve(step, x, x')`` the loads of time step ``step`` for that
  interface state, repeatable until ``commit()`` accepts the last solve (the wake is shed
  and convected once per step);
- :class:`Structure`: ``snapshot()`` / ``restore(state)`` around a trial step,
  ``advance(loads, trial)`` one time step under those loads (returns the new interface
  displacement; ``trial``: the iterate x the fluid computed them at, for a structure that
  takes the fluid's added mass into its step, ``coupling.beam``; the loose and periodic
  schemes give none), ``velocity(x)`` the interface velocity that the time integrator gives a
  displacement x at the end of the step being made, ``predict()`` an extrapolated guess of
  that displacement, ``interface()`` the present (x, x').

``coupling.fluid.FlappingWing`` and ``coupling.beam.BeamStructure`` implement them for the
UVLM and the Newmark-integrated skeleton.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np


class Fluid(Protocol):
    points: np.ndarray  # the aerodynamic interface points (m, 3), where x, x' and the loads live

    def solve(self, step: int, x: np.ndarray, x_dot: np.ndarray) -> np.ndarray: ...

    def commit(self) -> None: ...


class Structure(Protocol):
    def snapshot(self) -> Any: ...

    def restore(self, state: Any) -> None: ...

    def advance(self, loads: np.ndarray, trial: np.ndarray | None = None) -> np.ndarray: ...

    def velocity(self, x: np.ndarray) -> np.ndarray: ...

    def predict(self) -> np.ndarray: ...

    def interface(self) -> tuple[np.ndarray, np.ndarray]: ...


class CouplingError(RuntimeError):
    """The coupling diverged or did not converge; the message names the window (step or cycle), the
    iteration, the residual and a remedy. ``iterations`` and ``residual``: those of the failing window
    (0 and nan where the failure is not an iteration's)."""

    def __init__(self, message: str, iterations: int = 0, residual: float = float("nan")):
        super().__init__(message)
        self.iterations, self.residual = int(iterations), float(residual)

    def __reduce__(self):  # picklable with its fields (errors cross process and Dask boundaries)
        return type(self), (str(self), self.iterations, self.residual)


@dataclass
class IterationLog:
    """Iterations and final residuals per window: a time step of the marching schemes (its sub-iterations),
    or a cycle iteration of the periodic scheme (one coupling iteration each; ``load_changes`` the fluid's
    cycle change, ``structure_cycles`` the cycles the structure ran to its periodic response)."""

    kind: str  # "step" or "cycle"
    windows: list = field(default_factory=list)
    iterations: list = field(default_factory=list)
    residuals: list = field(default_factory=list)
    load_changes: list = field(default_factory=list)
    structure_cycles: list = field(default_factory=list)

    def add(self, window: int, iterations: int, residual: float, load_change: float = float("nan"),
            structure_cycles: int = 0) -> None:
        self.windows.append(int(window))
        self.iterations.append(int(iterations))
        self.residuals.append(float(residual))
        self.load_changes.append(float(load_change))
        self.structure_cycles.append(int(structure_cycles))

    @property
    def total(self) -> int:
        return int(sum(self.iterations))

    def mean_iterations(self) -> float:
        return float(np.mean(self.iterations)) if self.iterations else 0.0

    def rows(self) -> list[tuple]:
        """(window, iterations, residual, load change, structure cycles) per window."""
        return list(zip(self.windows, self.iterations, self.residuals, self.load_changes, self.structure_cycles))
