"""A UVLM step that can be solved again before it is committed (strong coupling), and the loads lumped at
the lattice vertices (what the structure receives)."""

import numpy as np
import pytest

from cfd.geometry import build_wing_lattice
from cfd.kinematics import WingKinematics, freestream
from cfd.uvlm import UVLMOptions, UVLMSolver

pytestmark = pytest.mark.usefixtures("one_numba_thread")

WING = build_wing_lattice("rectangle", 0.15, 0.08, 3, 6)
MOTION = WingKinematics.sinusoid(10.0, np.radians(30.0), root_position=(0.0, 0.02, 0.0))


def _options(**kw):
    base = dict(freestream=freestream(5.0, np.radians(4.0)), density=1.225, core_radius=1e-3, wake="free",
                shed_fraction=0.25, far_field_theta=0.0, symmetry=True)
    base.update(kw)
    return UVLMOptions(**base)


@pytest.mark.parametrize("theta, steps", [(0.0, 12), (0.5, 30)])
def test_solve_does_not_change_the_solver_and_step_is_solve_then_commit(theta, steps):
    """Solving a step with other vertices in between leaves the next solve unchanged (bit for bit), and a
    solver driven by solve/commit equals one driven by step for a free wake over 12 steps; with the treecode
    too (30 steps: the wake's sums at the wing are the tree's from about the 20th), whose far field of a step is
    made at its first solve and kept for the others (cfd.uvlm._known_far_wake): the same bits as a solver that
    makes it afresh for every solve."""
    dt = MOTION.period / 20
    a = UVLMSolver([(3, 6)], _options(far_field_theta=theta))
    b = UVLMSolver([(3, 6)], _options(far_field_theta=theta))
    fresh = UVLMSolver([(3, 6)], _options(far_field_theta=theta))
    for k in range(steps):
        x, v = MOTION.right_wing_state(WING, k * dt)
        ra = a.step([x], [v], dt)
        fresh._far_wakes.clear()
        np.testing.assert_array_equal(fresh.step([x], [v], dt).force, ra.force)
        bent = x.copy()
        bent[..., 2] += 0.01 * x[..., 1]  # a trial deflection, solved and dropped
        b.solve([bent], [v], dt)
        first = b.solve([x], [v], dt)
        again = b.solve([x], [v], dt)
        np.testing.assert_array_equal(first.force, again.force)
        b.commit()
        np.testing.assert_array_equal(ra.force, first.force)
        np.testing.assert_array_equal(ra.gamma[0], first.gamma[0])
    np.testing.assert_array_equal(a.wake(0)[0], b.wake(0)[0])
    with pytest.raises(RuntimeError, match="solve"):
        b.commit()


@pytest.mark.parametrize("symmetry", [True, False])
def test_vertex_loads_carry_the_total_force_and_moment(symmetry):
    """The loads lumped at the lattice vertices sum to the surface's force, and their moment about any point
    is the moment of the segment and panel loads (cfd.panel_loads: every split is an affine combination
    of the points the loads act at), to round-off."""
    ref = np.array([-0.03, 0.0, 0.01])
    solver = UVLMSolver([(3, 6)] if symmetry else [(3, 6), (3, 6)], _options(symmetry=symmetry, moment_reference=ref))
    dt = MOTION.period / 20
    from cfd.kinematics import mirror_state

    for k in range(6):
        x, v = MOTION.right_wing_state(WING, k * dt)
        xs, vs = ([x], [v]) if symmetry else tuple(map(list, zip((x, v), mirror_state(x, v))))
        res = solver.step(xs, vs, dt)
    total_f = np.zeros(3)
    total_m = np.zeros(3)
    for surface, vf, pf in zip(xs, res.vertex_forces, res.panel_forces):
        pts = surface.reshape(-1, 3)
        f = vf.reshape(-1, 3)
        total_f += f.sum(axis=0)
        total_m += np.cross(pts - ref, f).sum(axis=0)
        np.testing.assert_allclose(f.sum(axis=0), pf.sum(axis=(0, 1)), rtol=0, atol=1e-13 * np.abs(pf).sum())
    if symmetry:  # the image: S F at S r
        S = np.array([1.0, -1.0, 1.0])
        pts = xs[0].reshape(-1, 3) * S
        f = res.vertex_forces[0].reshape(-1, 3) * S
        total_f += f.sum(axis=0)
        total_m += np.cross(pts - ref, f).sum(axis=0)
    scale = np.abs(res.force).max()
    np.testing.assert_allclose(total_f, res.force, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(total_m, res.moment, rtol=0, atol=1e-12 * scale * 0.2)
