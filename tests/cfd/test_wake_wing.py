"""Wake points kept off the wing (cfd/wake_wing.py, issue 11): exact geometry on a flat plate, and nothing changes
for a wake that never comes near the wing."""

import numpy as np
import pytest

from cfd.geometry import build_wing_lattice
from cfd.kinematics import WingKinematics, freestream
from cfd.uvlm import UVLMOptions, UVLMSolver
from cfd.wake_wing import keep_off_surface

PLATE = np.stack(np.meshgrid(np.linspace(0, 1, 3), np.linspace(0, 1, 4), [0.0], indexing="ij"), axis=-1)[:, :, 0, :]


def _points(*xyz):
    return np.array(xyz, float).reshape(1, -1, 3)


def test_a_point_convected_through_the_plate_is_put_back_at_the_clearance_on_its_side():
    before = _points([0.3, 0.4, 0.1], [0.6, 0.7, -0.2], [1.5, 0.5, 0.1], [0.5, 0.5, 0.3])
    after = _points([0.32, 0.41, -0.05], [0.6, 0.7, 0.1], [1.5, 0.5, -0.1], [0.5, 0.5, 0.2])
    moved = keep_off_surface(after, before, PLATE, PLATE, 0.01, 0)
    assert moved == 2
    np.testing.assert_allclose(after[0, 0], [0.32, 0.41, 0.01], atol=1e-15)  # from above: kept above
    np.testing.assert_allclose(after[0, 1], [0.6, 0.7, -0.01], atol=1e-15)  # from below: kept below
    np.testing.assert_allclose(after[0, 2], [1.5, 0.5, -0.1])  # passed beside the plate: untouched
    np.testing.assert_allclose(after[0, 3], [0.5, 0.5, 0.2])  # stayed clear above it


def test_a_point_that_comes_within_the_clearance_is_lifted_to_it_and_tied_rows_are_left():
    before = np.concatenate([_points([0.5, 0.5, 0.05]), _points([0.5, 0.5, 0.05])])
    after = np.concatenate([_points([0.5, 0.5, 0.002]), _points([0.5, 0.5, 0.002])])
    assert keep_off_surface(after, before, PLATE, PLATE, 0.01, 1) == 1
    assert after[0, 0, 2] == 0.002 and after[1, 0, 2] == pytest.approx(0.01)



def test_with_mirror_symmetry_a_point_on_the_symmetry_plane_stays_on_it():
    """A plate flapped 30 degrees about x (its normal has a y part) with a wake point on its root, y = 0, within the
    clearance: with the solver's mirror symmetry it is moved within y = 0 to the clearance from the plate's plane (it
    continues into its image there); without, along the normal, off the plane."""
    c, s = np.cos(np.radians(30.0)), np.sin(np.radians(30.0))
    flapped = PLATE @ np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]).T  # y' = c y, z' = s y: tip up by 30 deg
    normal = np.array([0.0, -s, c])
    for mirror in (True, False):
        point = _points([0.5, 0.0, 0.003])
        assert keep_off_surface(point, point.copy(), flapped, flapped, 0.01, 0, mirror) == 1
        assert (point[0, 0, 1] == 0.0) == mirror
        assert point[0, 0] @ normal == pytest.approx(0.01, rel=1e-12)

def test_a_point_the_wing_sweeps_through_is_pushed_ahead_of_it():
    """The plate rises 0.1 through a still wake point 0.05 above its old position: the point ends 0.01 above the plate
    where it is now, ahead of it (it was above the plate); a point the plate left behind below it stays put."""
    raised = PLATE + np.array([0.0, 0.0, 0.1])
    still = _points([0.5, 0.5, 0.05], [0.5, 0.5, -0.05])
    assert keep_off_surface(still, still.copy(), raised, PLATE, 0.01, 0) == 1
    np.testing.assert_allclose(still[0], [[0.5, 0.5, 0.11], [0.5, 0.5, -0.05]], atol=1e-15)


def test_a_point_moved_off_one_panel_of_a_folded_wing_does_not_land_across_the_next():
    """A wing folded at x = 0.5 (the outer panel tilted up 60 deg): a point pushed off the flat panel along its normal
    would go through the tilted one; the repeated sweep leaves it off both."""
    folded = PLATE.copy()
    folded[2, :, 0] = 0.5 + 0.5 * np.cos(np.radians(60.0))
    folded[2, :, 2] = 0.5 * np.sin(np.radians(60.0))
    before = _points([0.49, 0.5, 0.01])
    after = _points([0.49, 0.5, -0.002])
    keep_off_surface(after, before, folded, folded, 0.02, 0)
    p = after[0, 0]
    for i in range(2):
        a, b, d = folded[i, 1], folded[i + 1, 1], folded[i, 2]
        n = np.cross(b - a, d - a)
        n /= np.linalg.norm(n)
        assert (p - a) @ n > 0.0  # on the side it came from, of both panels


def _flap(clearance, speed, alpha_deg, steps=40):
    """(forces, the last wake, the clearance's moves) of a 3 x 6 rectangle flapping 20 deg at 10 Hz."""
    import cfd.uvlm

    wing = build_wing_lattice("rectangle", 0.15, 0.08, 3, 6, "uniform", "uniform")
    motion = WingKinematics.sinusoid(10.0, np.radians(20.0))
    opt = UVLMOptions(freestream=freestream(speed, np.radians(alpha_deg)), density=1.225, core_radius=1e-3,
                      wake="free", symmetry=True, far_field_theta=0.0, shed_fraction=0.25, wake_clearance=clearance)
    solver = UVLMSolver([(3, 6)], opt)
    dt = motion.period / 20
    moves = []
    real = cfd.uvlm.keep_off_surface
    cfd.uvlm.keep_off_surface = lambda *a: moves.append(real(*a)) or moves[-1]
    try:
        forces = []
        for k in range(steps):
            x, v = motion.right_wing_state(wing, k * dt)
            forces.append(solver.step([x], [v], dt).force)
    finally:
        cfd.uvlm.keep_off_surface = real
    return np.array(forces), solver.wake(0)[0], sum(moves)


def test_in_slow_flight_the_solver_moves_wake_points_and_stays_finite():
    """At 0.5 m/s and 25 deg the flapping wing meets its own young wake: the clearance moves vertices (the wake
    differs from the unmoved one) and every load stays finite."""
    forces, wake, moves = _flap(2e-3, 0.5, 25.0)
    free_forces, free_wake, _ = _flap(0.0, 0.5, 25.0)
    assert moves > 0 and np.all(np.isfinite(forces))
    assert not np.array_equal(wake, free_wake)


def test_a_wake_that_stays_off_the_wing_is_unchanged_bit_for_bit():
    """At 5 m/s the flapping wing's wake leaves it behind: the clearance is applied at every step and moves nothing,
    and every load and the wake are the same bits as without it."""
    forces, wake, moves = _flap(1e-3, 5.0, 4.0)
    free_forces, free_wake, _ = _flap(0.0, 5.0, 4.0)
    assert moves == 0
    np.testing.assert_array_equal(forces, free_forces)
    np.testing.assert_array_equal(wake, free_wake)
