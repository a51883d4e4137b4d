"""The UVLM of a deflecting wing as the coupling's Fluid.

``FlappingWing`` turns an interface state (the lattice vertices' elastic deflection and its
rate, wing frame) into the UVLM's input and its loads back into interface loads:

- the deformed lattice X_w + x is carried by the wing's prescribed motion (the same pose
  that moves the beam's frame), its vertex velocities are the flapping motion's plus the
  elastic rate: V = O' + omega x R (X_w + x) + R x' (``cfd.kinematics.rigid_state``; a
  caller's ``state`` function may add more, e.g. a steady pitch rate);
- the loads are the UVLM's loads lumped at the lattice vertices (``StepResult.vertex_forces``,
  which carry the total force and moment exactly), plus any ``extra`` vertex loads (skin
  friction), turned into the wing frame by R^T.

``solve`` may be called repeatedly for one step (strong coupling); ``commit`` accepts the
last solve. The last solve's body-axis state and ``StepResult`` stay available for recording.
"""

from __future__ import annotations

from typing import Callable, Optional

import numpy as np

from cfd.apparent_mass import apparent_mass
from cfd.uvlm import StepResult, UVLMSolver


class FlappingWing:
    """The Fluid of a deflecting wing (module docstring).

    solver: a ``cfd.uvlm.UVLMSolver`` whose first surface is this wing; lattice: its undeformed
    vertices (nc + 1, ns + 1, 3), wing frame; dt [s]; rotation(t): the wing frame's rotation
    (wing -> solver axes); state(t, deflection, rate) -> (vertices, velocities) in the solver's
    axes; surfaces(x, v) -> the solver's per-surface lists (the mirrored left wing when the
    solver has two surfaces); extra(x, v, result) -> additional vertex loads of this wing in
    the solver's axes (lattice-shaped), or None.
    """

    def __init__(self, solver: UVLMSolver, lattice: np.ndarray, dt: float, rotation: Callable[[float], np.ndarray],
                 state: Callable, surfaces: Callable, extra: Optional[Callable] = None):
        self.solver = solver
        self.lattice = np.asarray(lattice, dtype=float)
        self.dt = float(dt)
        self.rotation = rotation
        self.state = state
        self.surfaces = surfaces
        self.extra = extra
        self.last: Optional[tuple[float, np.ndarray, np.ndarray, StepResult]] = None

    @property
    def points(self) -> np.ndarray:
        """The aerodynamic points (the lattice vertices) (m, 3), wing frame."""
        return self.lattice.reshape(-1, 3)

    def solve(self, step: int, x: np.ndarray, x_dot: np.ndarray) -> np.ndarray:
        """Interface loads (m, 3) [N, wing frame] of step ``step`` (t = step dt) with deflection x and its rate
        x' (m, 3); repeatable until :meth:`commit`."""
        t = step * self.dt
        shape = self.lattice.shape
        xb, vb = self.state(t, np.asarray(x, dtype=float).reshape(shape), np.asarray(x_dot, dtype=float).reshape(shape))
        result = self.solver.solve(*self.surfaces(xb, vb), self.dt)
        loads = result.vertex_forces[0]
        if self.extra is not None:
            more = self.extra(xb, vb, result)
            if more is not None:
                loads = loads + more
        self.last = (t, xb, vb, result)
        return loads.reshape(-1, 3) @ self.rotation(t)  # R^T F for every row: F_w = F_b R

    def commit(self) -> None:
        self.solver.commit()

    def apparent_mass(self, t: float = 0.0) -> np.ndarray:
        """The undeformed wing's apparent mass (cfd.apparent_mass) at the interface (3 m, 3 m) [kg], wing frame: the
        lattice posed at time t, the other surfaces (the image wing, a tail) in the solver taking part; the loads
        -M_a a that an acceleration a (m, 3) of the vertices makes through the unsteady pressure term."""
        zero = np.zeros(self.lattice.shape)
        xb, vb = self.state(t, zero, zero)
        vertices, _ = self.surfaces(xb, vb)
        opt = self.solver.options
        body = apparent_mass(vertices, opt.density, opt.symmetry)
        R = np.asarray(self.rotation(t), dtype=float)  # wing -> solver axes: a_b = R a_w, F_w = R^T F_b
        m = self.points.shape[0]
        return np.einsum("ai,paqb,bj->piqj", R, body.reshape(m, 3, m, 3), R).reshape(3 * m, 3 * m)
