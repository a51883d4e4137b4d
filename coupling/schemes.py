"""Coupling schemes of a time step: loose (staggered) and strong (sub-iterated to convergence).

Both advance the coupled system from step n to n + 1 (t_n+1 = t_n + dt) through the protocols
of ``coupling.interfaces`` and return the fluid's loads of step n + 1.

- :func:`loose_step` (the conventional serial staggered scheme, Felippa, Park & Farhat 2001,
  Comput. Methods Appl. Mech. Eng. 190): the structure is advanced under the last loads
  (those of step n), the fluid solved once on the new interface state and committed. One
  solve of each per step; explicit in the coupling, so it is unstable when the fluid's
  added mass is comparable to the structure's (Causin, Gerbeau & Nobile 2005).
- :func:`strong_step` (implicit, Gauss-Seidel, as preCICE's serial-implicit scheme): from
  the structure's extrapolated state x^0 the fixed point x = S(F(x)) is iterated — the
  fluid's loads at x (the step's circulation and loads re-solved, the wake not convected),
  the structure's trial step under them x~ (from the step's snapshot), the residual
  r = x~ - x and the accelerated next iterate (``coupling.acceleration``) — until
  |r| <= tolerance |x~|; then the fluid commits (sheds and convects its wake once) and the
  structure keeps its last trial step.

A residual that is not finite, grows a thousandfold over its first value, or a step that
needs more than ``max_iterations`` raises :class:`~coupling.interfaces.CouplingError`
naming the step, the iteration and the residual.
"""

from __future__ import annotations

import numpy as np

from .acceleration import IQNILS, ConstantRelaxation
from .interfaces import CouplingError, Fluid, Structure

ABSOLUTE_FLOOR = 1e-14
"""Residual norm [m] below which a step counts as converged whatever its size (a wing at rest)."""


def loose_step(fluid: Fluid, structure: Structure, step: int, loads: np.ndarray) -> tuple[np.ndarray, int, float]:
    """Advance step ``step`` loosely under the previous step's ``loads``; returns (new loads, 1, nan): the explicit
    scheme does not iterate, so it has no residual to report (a 0 read as perfect convergence in a user's trial)."""
    x = structure.advance(loads)
    _, x_dot = structure.interface()
    new = fluid.solve(step, x, x_dot)
    if not np.all(np.isfinite(new)):
        raise CouplingError(f"the loose coupling diverged at step {step}: non-finite loads; the fluid's added mass "
                            "is too large for the explicit scheme: use coupling.scheme = \"strong\" with "
                            "acceleration = \"iqn-ils\" (or \"periodic\")", 1, float("inf"))
    fluid.commit()
    return new, 1, float("nan")


def strong_step(fluid: Fluid, structure: Structure, step: int, acceleration, tolerance: float,
                max_iterations: int) -> tuple[np.ndarray, int, float]:
    """Advance step ``step`` with sub-iterations to convergence (module docstring).

    Returns (loads of the step, iterations, relative residual of the accepted iterate).
    """
    saved = structure.snapshot()
    x = structure.predict()
    first = None
    for iteration in range(1, max_iterations + 1):
        structure.restore(saved)
        loads = fluid.solve(step, x, structure.velocity(x))
        x_tilde = structure.advance(loads, x)  # x: where the loads were computed (an added mass's iterate)
        r = x_tilde - x
        norm_r = float(np.linalg.norm(r))
        scale = float(np.linalg.norm(x_tilde))
        residual = norm_r / scale if scale > 0.0 else (0.0 if norm_r == 0.0 else float("inf"))
        if not (np.isfinite(norm_r) and np.all(np.isfinite(loads))):
            raise CouplingError(f"the strong coupling diverged at step {step}, iteration {iteration}: non-finite "
                                f"residual; {_remedy(acceleration, structure)}", iteration, residual)
        if norm_r <= tolerance * scale or norm_r <= ABSOLUTE_FLOOR * np.sqrt(r.size):
            fluid.commit()
            acceleration.converged(x.ravel(), x_tilde.ravel())
            return loads, iteration, residual
        first = norm_r if first is None else first
        if norm_r > 1e3 * first:
            raise CouplingError(f"the strong coupling diverged at step {step}, iteration {iteration}: residual "
                                f"{residual:.3g} grew {norm_r / first:.3g} times; "
                                f"{_remedy(acceleration, structure)}", iteration, residual)
        x = acceleration.update(x.ravel(), x_tilde.ravel()).reshape(x.shape)
    raise CouplingError(f"the strong coupling did not converge at step {step}: residual {residual:.3g} after "
                        f"{max_iterations} iterations (tolerance {tolerance:g}); raise coupling.max_iterations or "
                        f"{_remedy(acceleration, structure)}", max_iterations, residual)


def _remedy(acceleration, structure=None) -> str:
    """What to change in [coupling] / [aero] after a failed strong step, given the acceleration in use and whether the
    structure's steps take the air's apparent mass (coupling.beam: without it the fixed point's gain is the ratio of
    the air's added mass to the wing's, about 10 on the bird wing)."""
    apparent = ("" if structure is None or getattr(structure, "added_mass", False) is not None else
                "; coupling.added_mass = \"apparent\" (the air's apparent mass in the structure's steps) calms it most")
    if isinstance(acceleration, IQNILS):
        return ("try more aero.steps_per_cycle (a smaller step is a milder fixed point) or a smaller "
                "coupling.relaxation (IQN-ILS's first iteration)" + apparent)
    if type(acceleration) is ConstantRelaxation and acceleration.omega == 1.0:  # a user's trial lowered the
        # relaxation of acceleration = "none", which takes none, as the message had said
        return ("the plain fixed point (acceleration = \"none\", which takes no coupling.relaxation, or a relaxation "
                "of 1) does not converge here: use acceleration = \"iqn-ils\" or \"aitken\", or \"constant\" with a "
                "coupling.relaxation below 1" + apparent)
    return ("use acceleration = \"iqn-ils\", or try a smaller coupling.relaxation or more aero.steps_per_cycle"
            + apparent)


class CoupledMarch:
    """The loose or strong time march of a coupled system: :meth:`step` makes time step k.

    Step 0 is the impulsive start: the fluid solved on the undeformed interface and committed, the
    structure at rest (its state at construction); steps k >= 1 are :func:`loose_step` or
    :func:`strong_step`. The structure never takes step 0's loads, the impulsive start's added-mass spike
    (dGamma/dt = Gamma/dt): the strong scheme's first step is loaded by step 1's, and the loose scheme's first
    step, which takes the loads of the step before, by none (it starts from rest under its frame loads alone).
    ``log`` (coupling.interfaces.IterationLog), when given, records every step.
    """

    def __init__(self, fluid: Fluid, structure: Structure, scheme: str, acceleration, tolerance: float,
                 max_iterations: int, log=None):
        if scheme not in ("loose", "strong"):
            raise ValueError(f"a time march is 'loose' or 'strong', got {scheme!r}")
        if scheme == "strong" and acceleration is None:
            raise ValueError("the strong scheme needs an acceleration")
        if scheme == "loose" and getattr(structure, "added_mass", None) is not None:
            raise ValueError("the loose scheme has no iterate to balance a structure's added mass (coupling.beam)")
        self.fluid, self.structure, self.scheme = fluid, structure, scheme
        self.acceleration, self.tolerance, self.max_iterations = acceleration, tolerance, max_iterations
        self.log = log
        self.loads = None
        self._structure_loads = None  # what the next loose step loads the structure with
        if acceleration is not None:
            acceleration.initialize()

    def step(self, k: int) -> np.ndarray:
        """Make time step k (0, 1, 2, ... in order); returns the fluid's interface loads of the step."""
        if k == 0:
            x, x_dot = self.structure.interface()
            self.loads = self.fluid.solve(0, x, x_dot)
            self.fluid.commit()
            iterations, residual = 1, float("nan")  # a solve on the given interface: nothing iterated
            self._structure_loads = np.zeros_like(self.loads)  # not the start's spike (class docstring)
        else:
            try:
                if self.scheme == "loose":
                    self.loads, iterations, residual = loose_step(self.fluid, self.structure, k,
                                                                  self._structure_loads)
                    self._structure_loads = self.loads
                else:
                    self.loads, iterations, residual = strong_step(self.fluid, self.structure, k, self.acceleration,
                                                                   self.tolerance, self.max_iterations)
            except CouplingError as error:
                if self.log is not None:  # the failing step is in the log too
                    self.log.add(k, error.iterations, error.residual)
                raise
        if self.log is not None:
            self.log.add(k, iterations, residual)
        return self.loads
