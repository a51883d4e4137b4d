"""The beam skeleton as the coupling's Structure: a Newmark integrator seen through the load transfer.

``BeamStructure`` holds a ``structure.newmark.Newmark`` integrator of the skeleton in its
(moving) wing frame and a ``coupling.transfer.Transfer`` to the aerodynamic points. Its
interface displacement is x = T u (``Transfer.displacements`` of the nodal
displacements and rotations), its interface velocity x' = T u', and interface loads go to
the nodes as T^T F. The velocity that the integrator gives a trial end-of-step
displacement x (what the fluid needs during a strong sub-iteration) follows from
Newmark's relations, which are linear and hold node by node, hence also for the images at
the aerodynamic points:

    a+ = (x - x_n - dt x'_n - dt^2 (1/2 - beta) a_n) / (beta dt^2),
    x'+ = x'_n + dt ((1 - gamma) a_n + gamma a+),

with (x_n, x'_n, a_n) the images of the start-of-step state (Newmark 1959; the same
relations in the generalised-alpha method).

The prediction of a step is the structure's own step under the loads extrapolated
quadratically from the last three steps, 3 F_n - 3 F_n-1 + F_n-2 (the nodal loads the
structure accepted at the last three snapshots of a strong scheme), before that
x_n + dt x'_n + dt^2 a_n / 2. Measured on the flexible bird wing (IQN-ILS iterations per
step): 3.8 with the load extrapolation, 4.1 with the quadratic extrapolation of the
displacements themselves, 4.9 with the Taylor guess above. The structure's step filters
what an extrapolation of its response would amplify: Newmark's average acceleration a_n
carries the undamped oscillation of the stiff modes (omega dt >> 1), which the loads do not.
The step costs one substitution: a step's moving-frame factorisation is made once and kept
for its repeats (structure.newmark).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from structure.newmark import Newmark

from .transfer import Transfer


class BeamStructure:
    """Newmark integrator + transfer (module docstring); the nodal histories are kept for output."""

    def __init__(self, integrator: Newmark, transfer: Transfer):
        if integrator.model is None:
            raise ValueError("BeamStructure needs an integrator of a beam model (Newmark.for_model)")
        self.integrator = integrator
        self.transfer = transfer
        self._nodal = None
        self._start = None
        self.last_loads = np.zeros((integrator.model.n_nodes, 6))  # nodal loads of the last advance [N, N m]
        self._loads: deque = deque(maxlen=3)  # nodal loads accepted at the last snapshots
        self._stepped = False
        self._update_nodal()

    def _update_nodal(self) -> None:
        m = self.integrator.model
        self._nodal = tuple(m.expand(v) for v in (self.integrator.u, self.integrator.v, self.integrator.a))

    @property
    def nodal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nodal displacements, velocities, accelerations (n, 6) of the present state, wing frame."""
        return self._nodal

    def snapshot(self):
        state = self.integrator.snapshot()
        self._start = tuple(self.transfer.displacements(q) for q in self._nodal)
        if self._stepped:  # the last advance was the accepted step's (the start at rest had no loads)
            self._loads.append(self.last_loads)
        return state

    def restore(self, state) -> None:
        self.integrator.restore(state)
        self._update_nodal()

    def advance(self, loads: np.ndarray) -> np.ndarray:
        """One time step under interface loads (m, 3) [N]; returns the new interface displacement (m, 3)."""
        self.last_loads = self.transfer.loads(np.asarray(loads, dtype=float).reshape(-1, 3))
        u, v, a = self.integrator.step(self.last_loads)
        self._nodal = (u, v, a)
        self._stepped = True
        return self.transfer.displacements(u)

    def interface(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, x') of the present state at the aerodynamic points."""
        return self.transfer.displacements(self._nodal[0]), self.transfer.displacements(self._nodal[1])

    def velocity(self, x: np.ndarray) -> np.ndarray:
        """The end-of-step interface velocity of a trial displacement x (module docstring), from the state
        of the last snapshot()."""
        if self._start is None:
            raise RuntimeError("velocity() needs the step's snapshot() first")
        x_n, v_n, a_n = self._start
        it = self.integrator
        dt, beta, gamma = it.dt, it.beta, it.gamma
        a_new = (np.asarray(x, dtype=float).reshape(x_n.shape) - x_n - dt * v_n - dt * dt * (0.5 - beta) * a_n) / (beta * dt * dt)
        return v_n + dt * ((1.0 - gamma) * a_n + gamma * a_new)

    def predict(self) -> np.ndarray:
        """The predicted interface displacement of the step being made, from the state of the last snapshot()
        (module docstring)."""
        if len(self._loads) == 3:
            f2, f1, f0 = self._loads
            state = self.integrator.snapshot()
            u, _, _ = self.integrator.step(3.0 * f0 - 3.0 * f1 + f2)
            self.restore(state)
            return self.transfer.displacements(u)
        dt = self.integrator.dt
        x_n, v_n, a_n = self._start
        return x_n + dt * v_n + 0.5 * dt * dt * a_n
