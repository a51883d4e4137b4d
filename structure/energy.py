"""The work balance of a beam's periodic response in its moving frame, over one cycle.

In a periodic state the kinetic and strain energy of the relative motion return to their values, so over a cycle
the work of the external loads f_ext (the aerodynamic ones) on the elastic velocities, plus the work of the moving
frame's terms (its loads f_0 - M a_frame - ..., and the time-varying stiffness and damping of the centrifugal,
Euler, Coriolis and geometric terms, D_K u + D_C v, structure.frame), equals the damping's dissipation:

    W_ext + W_frame = W_damp,   W = int_cycle v . f dt,
    f_frame = f_0(t) - D_K(t) u - D_C(t) v,   W_damp = int v . C v dt.

The integrals are the sums dt (v_k + v_k+1)/2 . (f_k + f_k+1)/2 over the cycle's steps, wrapped round (periodic):
with Newmark's average acceleration (trapezoidal in v and a) the discrete energy identity the step satisfies, so the
balance holds to the response's own departure from periodicity (the coupled spar of the tests: 2.4e-4 of W_damp after 12 cycles, 1e-2
after 5; tests/fsi/test_fsi_runs.py). Units: J per cycle.
"""

from __future__ import annotations

import numpy as np

from .frame import FrameOperators
from .model import BeamModel


def cycle_work(values: np.ndarray, rates: np.ndarray, dt: float) -> float:
    """int v . f dt [J] over one cycle of N samples (N, n) of a force-like ``values`` and a rate ``rates`` at equal
    steps dt [s]: each step's mean rate times its mean force (module docstring), wrapped round (sample N is 0)."""
    following = np.roll(np.arange(len(values)), -1)
    return float(dt * np.sum(0.25 * (rates + rates[following]) * (values + values[following])))


def periodic_work_balance(model: BeamModel, operators: FrameOperators | None, frame, times: np.ndarray,
                          displacements: np.ndarray, velocities: np.ndarray, loads: np.ndarray,
                          damping=None) -> dict:
    """The work balance (module docstring) of one cycle's samples of a periodic response: ``times`` (N,) [s] at
    equal steps, nodal ``displacements``, ``velocities`` and external ``loads`` (N, nodes, 6) [m, rad; m/s, rad/s;
    N, N m], the frame motion ``frame`` (t -> structure.frame.FrameState) with its ``operators`` (None: a fixed
    frame) and the free-DOF ``damping`` matrix [N s/m] (None: undamped). Returns the works [J per cycle]
    ``external``, ``frame``, ``damping`` and the ``imbalance`` (external + frame - damping) relative to the largest
    of the three."""
    times = np.asarray(times, dtype=float)
    dt = float(times[1] - times[0])
    u = np.array([model.restrict(x) for x in displacements])
    v = np.array([model.restrict(x) for x in velocities])
    f_ext = np.array([model.restrict(x) for x in loads])
    w_frame = 0.0
    if operators is not None:
        f_frame = []
        for t, u_k, v_k in zip(times, u, v):
            state = frame(t)
            d_k, d_c = operators.step_data(state)
            f_frame.append(operators.load(state) - operators.pattern.matrix(d_k) @ u_k
                           - operators.pattern.matrix(d_c) @ v_k)
        w_frame = cycle_work(np.array(f_frame), v, dt)
    w_ext = cycle_work(f_ext, v, dt)
    w_damp = 0.0 if damping is None else cycle_work(np.array([damping @ v_k for v_k in v]), v, dt)
    scale = max(abs(w_ext), abs(w_frame), abs(w_damp))
    imbalance = (w_ext + w_frame - w_damp) / scale if scale > 0.0 else 0.0
    return {"external": w_ext, "frame": w_frame, "damping": w_damp, "imbalance": imbalance}
