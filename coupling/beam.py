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
quadratically from the last three steps, E_n+1 = 3 F_n - 3 F_n-1 + F_n-2 (the nodal loads the
structure accepted at the last three snapshots of a strong scheme), before that
x_n + dt x'_n + dt^2 a_n / 2. When the frame motion repeats every N steps (the integrator's
``period_steps``: a flapping cycle) the loads nearly repeat too, and from the third cycle on the
extrapolation is corrected by the error it made at the same phase one cycle earlier:
E_n+1 + (F_n+1-N - E_n+1-N). Its error is then that of the loads' change from cycle to cycle,
which a run that becomes periodic drives to zero (after the first cycle, whose start-up transient
does not repeat: corrected from the second cycle on, the second cycle took 3.9 sub-iterations per
step instead of 3.6). Measured on the flexible bird wing (IQN-ILS iterations per
step): 3.8 with the load extrapolation, 4.1 with the quadratic extrapolation of the
displacements themselves, 4.9 with the Taylor guess above; with the cycle's correction the third
to fifth cycles take 3.3, 3.05 and 3.0 instead of 3.6, 3.6 and 3.7. The structure's step filters
what an extrapolation of its response would amplify: Newmark's average acceleration a_n
carries the undamped oscillation of the stiff modes (omega dt >> 1), which the loads do not.
The step costs one substitution: a step's moving-frame factorisation and its load-independent
right-hand side are made once and kept for its repeats (structure.newmark).

With ``added_mass`` M_a (the fluid's apparent mass at the interface, cfd.apparent_mass) the step is solved
with the structure's mass plus T^T M_a T (``Newmark.add_step_mass``) and loaded by the fluid's loads plus
M_a a*(x), a*(x) the interface acceleration a+ above of the iterate x the fluid's loads were computed at (the
``trial`` of :meth:`BeamStructure.advance`). At the coupled solution x is the step's own displacement, so a* is
its acceleration and the two M_a terms cancel: the solution is that of the plain step. Before it, the fluid's
loads respond to the iterate's acceleration much as -M_a a* does (the UVLM's own discrete response is about
0.75 M_a, its backward difference's 3/2 times Newmark's gamma, plus the Kutta-Joukowski forces' share; M_a itself
converged best, scaled by 0.75 to 1.5: docs/verification.md), so the structure no longer has that response to
overcome and the fixed point loses the added-mass part of its gain (about 10 on the flexible bird wing without it).
The prediction then extrapolates the balanced loads, M_a a* included, so it extrapolates accelerations too: on the
bird wing that changes nothing measurable, on the light test spar (3 x 6 panels) its error grows tenfold and
IQN-ILS takes 4.75 sub-iterations per step against 4.5 without the apparent mass (a prediction that iterates the
balance to the predicted step's own acceleration took 4.77, at a few more substitutions per step: not adopted).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from structure.newmark import Newmark

from .transfer import Transfer


PERIODIC_PREDICTION_CYCLES = 2
"""Cycles accepted before the prediction takes the correction of the same phase one cycle earlier (module
docstring)."""

EXACT_IMAGES_STEPS = 40
"""Steps after which the interface images carried by Newmark's relations (:meth:`BeamStructure._step`) are formed
from the nodal state again: carried, their round-off in x grows as the steps' count to the power 1.5 (the velocity's
random walk, integrated), 1.5e-13 of the deflection after 400 steps and 1.2e-11 after 8,000 (a review, 2026-12-25);
formed again every 40 steps it stays within 3e-13 of the run's largest deflection
(tests/coupling/test_coupled_march.py)."""


class BeamStructure:
    """Newmark integrator + transfer (module docstring); the nodal histories are kept for output.

    A trial step works on the free DOFs alone: the interface loads go to them through the free columns of
    the transfer, the integrator steps its free-DOF state (``Newmark.step_free``: one substitution per
    repeat of a step) and the interface displacement comes back through the same columns; the full nodal
    arrays (``nodal``, ``last_loads``) are formed when asked for.
    """

    def __init__(self, integrator: Newmark, transfer: Transfer, added_mass: np.ndarray | None = None):
        if integrator.model is None:
            raise ValueError("BeamStructure needs an integrator of a beam model (Newmark.for_model)")
        self.integrator = integrator
        self.transfer = transfer
        free = integrator.model.free
        self._T_free = np.ascontiguousarray(transfer.operator[:, free])  # (3m, nf): clamped DOFs do not move
        # the interface values from the distinct points' rows: coincident points get one value bitwise (Transfer)
        distinct, self._point_index = transfer.distinct_operator
        self._T_distinct = np.ascontiguousarray(distinct[:, free])
        self.added_mass = None  # (3m, 3m) [kg]: the fluid's apparent mass at the interface (module docstring)
        if added_mass is not None:
            added_mass = np.asarray(added_mass, dtype=float)
            if added_mass.shape != (self._T_free.shape[0],) * 2:
                raise ValueError(f"an added mass of shape {added_mass.shape} for {self._T_free.shape[0]} interface "
                                 "values")
            self._balance = self._T_free.T @ added_mass  # (nf, 3m): the balancing load T^T M_a a* per a*
            integrator.add_step_mass(self._balance @ self._T_free)
            self.added_mass = added_mass
        self._root = _root_attachment(transfer, integrator.model)
        self._nodal = None
        self._saved = None
        self._start = None
        self._start_carried = 0
        # (x, x', x'') of the integrator's state (its arrays u, v, a: ``_owner``), and the steps they were carried
        self._images = None
        self._owner = None
        self._carried = 0
        self._interface_loads = np.zeros((transfer.points.shape[0], 3))  # of the last advance [N]
        self._last_loads = np.zeros((integrator.model.n_nodes, 6))
        self._period = integrator.period_steps
        # free-DOF loads accepted at the last snapshots: three, and a cycle more with a period
        self._loads: deque = deque(maxlen=3 if self._period is None else self._period + 3)
        self._accepted = 0
        self._last_free = None  # free-DOF loads of the last advance
        self._stepped = False

    def _x(self, q: np.ndarray) -> np.ndarray:
        """Interface values (m, 3) of free-DOF values q (nf,)."""
        return (self._T_distinct @ q).reshape(-1, 3)[self._point_index]

    @property
    def nodal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Nodal displacements, velocities, accelerations (n, 6) of the present state, wing frame."""
        if self._nodal is None:
            m, it = self.integrator.model, self.integrator
            self._nodal = (m.expand(it.u), m.expand(it.v), m.expand(it.a))
        return self._nodal

    @property
    def last_loads(self) -> np.ndarray:
        """Nodal loads (n, 6) [N, N m] of the last advance, wing frame: the transferred loads, and on the clamped nodes
        also those of the points attached to them (the transfer's ``fixed`` root chord, which it does not transfer),
        each on its nearest clamped node with its moment there, so that the nodal loads' total force and moment about
        any point are the interface loads' (the hinge reacts them all)."""
        if self._last_loads is None:
            loads = self.transfer.loads(self._interface_loads)
            if self._root is not None:
                points, nodes, arms = self._root
                forces = self._interface_loads[points]
                np.add.at(loads[:, :3], nodes, forces)
                np.add.at(loads[:, 3:], nodes, np.cross(arms, forces))
            self._last_loads = loads
        return self._last_loads

    def snapshot(self):
        it = self.integrator
        state = it.snapshot()
        self._saved = state
        self._start = self._present_images()
        self._start_carried = self._carried
        if self._stepped:  # the last advance was the accepted step's (the start at rest had no loads)
            self._loads.append(self._last_free)
            self._accepted += 1
        return state

    def restore(self, state) -> None:
        self.integrator.restore(state)
        self._nodal = None
        if state is self._saved and self._start is not None:
            self._keep_images(self._start, self._start_carried)

    def _keep_images(self, images, carried: int) -> None:
        """Take ``images`` (read-only: the callers get them) as those of the integrator's present arrays."""
        for q in images:
            q.setflags(write=False)
        it = self.integrator
        self._images, self._owner, self._carried = images, (it.u, it.v, it.a), carried

    def _present_images(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, x', x'') at the aerodynamic points of the integrator's present state: those its last step left
        (:meth:`_step`) while its arrays are the ones they were made for (Newmark replaces its arrays at every change
        of state, never edits them in place: a state set from outside, a restore or a step of the integrator alone
        gives new ones), else three matrix-vector products (OpenBLAS's product with three columns took 68 us against
        3 x 19, 273 x 252)."""
        it = self.integrator
        owner = self._owner
        if self._images is None or owner[0] is not it.u or owner[1] is not it.v or owner[2] is not it.a:
            self._keep_images(tuple(self._x(q) for q in (it.u, it.v, it.a)), 0)
        return self._images

    def _step(self, loads_free: np.ndarray, step_mass_load: np.ndarray | None = None) -> np.ndarray:
        """The integrator's step from its present state; returns the new interface displacement. Its images follow
        from those of the start and of the new acceleration alone, by Newmark's relations (module docstring), which
        the integrator's state obeys too: one matrix-vector product a step instead of three; every
        EXACT_IMAGES_STEPS steps they are formed from the nodal state instead."""
        x_n, v_n, a_n = self._present_images()
        carried = self._carried + 1
        it = self.integrator
        it.step_free(loads_free, step_mass_load)
        self._nodal = None
        if carried >= EXACT_IMAGES_STEPS:
            self._images = None
            return self._present_images()[0]
        dt, beta, gamma = it.dt, it.beta, it.gamma
        a = self._x(it.a)
        x = x_n + dt * v_n + dt * dt * ((0.5 - beta) * a_n + beta * a)
        self._keep_images((x, v_n + dt * ((1.0 - gamma) * a_n + gamma * a), a), carried)
        return x

    def advance(self, loads: np.ndarray, trial: np.ndarray | None = None) -> np.ndarray:
        """One time step under interface loads (m, 3) [N]; returns the new interface displacement (m, 3). With an
        ``added_mass`` the iterate ``trial`` (m, 3) that the loads were computed at is needed too (module docstring);
        without one it is not used."""
        self._interface_loads = np.array(loads, dtype=float).reshape(-1, 3)  # a copy: last_loads is formed later
        self._last_loads = None
        it = self.integrator
        aero = self._interface_loads.reshape(-1) @ self._T_free
        if self.added_mass is None:
            self._last_free = aero
            x = self._step(aero)
        else:
            if trial is None:
                raise ValueError("a step with the fluid's added mass needs the iterate its loads were computed at")
            balance = self._balance @ self._acceleration(trial).reshape(-1)
            x = self._step(aero, balance)
            # what the prediction extrapolates: the whole right-hand side as one load (a predicted step is undone)
            self._last_free = aero + balance * ((1.0 - it.alpha_m) / (1.0 - it.alpha_f))
        self._stepped = True
        return x

    def interface(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, x') of the present state at the aerodynamic points."""
        x, v, _ = self._present_images()
        return x, v

    def velocity(self, x: np.ndarray) -> np.ndarray:
        """The end-of-step interface velocity of a trial displacement x (module docstring), from the state
        of the last snapshot()."""
        _, v_n, a_n = self._start_state()
        dt, gamma = self.integrator.dt, self.integrator.gamma
        return v_n + dt * ((1.0 - gamma) * a_n + gamma * self._acceleration(x))

    def _start_state(self):
        if self._start is None:
            raise RuntimeError("a trial step needs the step's snapshot() first")
        return self._start

    def _acceleration(self, x: np.ndarray) -> np.ndarray:
        """a+ of a trial displacement x (module docstring)."""
        x_n, v_n, a_n = self._start_state()
        it = self.integrator
        dt, beta = it.dt, it.beta
        x = np.asarray(x, dtype=float).reshape(x_n.shape)
        return (x - x_n - dt * v_n - dt * dt * (0.5 - beta) * a_n) / (beta * dt * dt)

    def predict(self) -> np.ndarray:
        """The predicted interface displacement of the step being made, from the state of the last snapshot()
        (module docstring)."""
        if len(self._loads) >= 3:
            self.restore(self._saved)
            x = self._step(self._predicted_loads())
            self.restore(self._saved)
            return x
        dt = self.integrator.dt
        x_n, v_n, a_n = self._start
        return x_n + dt * v_n + 0.5 * dt * dt * a_n

    def _predicted_loads(self) -> np.ndarray:
        """Free-DOF loads of the step being made, extrapolated from the accepted ones (module docstring)."""
        loads = self._loads

        def extrapolated(k: int) -> np.ndarray:  # E of the step k steps before the one being made
            return 3.0 * loads[-1 - k] - 3.0 * loads[-2 - k] + loads[-3 - k]

        f = extrapolated(0)
        n = self._period
        if n is not None and self._accepted >= PERIODIC_PREDICTION_CYCLES * n + 3:
            f = f + (loads[-n] - extrapolated(n))
        return f


def _root_attachment(transfer: Transfer, model):
    """(fixed point indices, the nearest clamped node of each, the arm from that node to the point) of the transfer's
    fixed points (BeamStructure.last_loads), or None without any."""
    points = np.flatnonzero(transfer.fixed)
    if points.size == 0:
        return None
    clamped = np.asarray(model.clamped, dtype=int)
    if clamped.size == 0:
        raise ValueError("aerodynamic points fixed to a clamped root, but the beam model clamps no node")
    arms = transfer.points[points][:, None, :] - model.nodes[clamped][None, :, :]
    nearest = np.argmin(np.einsum("pcj,pcj->pc", arms, arms), axis=1)
    return points, clamped[nearest], arms[np.arange(points.size), nearest]
