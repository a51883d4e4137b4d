"""cfd.apparent_mass: the lattice's apparent mass.

References: (1) the solver itself: at the impulsive start in still air, the UVLM's vertex loads are its unsteady term,
rho (Gamma / dt) A n lumped at the corners, linear in the vertex velocities v, plus the Kutta-Joukowski forces of
the moving segments, quadratic in v (Gamma times the segments' own velocity and the velocity they induce), so the
central difference of the loads at +v and -v must be -M_a v / dt to round-off (a wrong sign, collocation weight,
lumping or image fails it); (2) the two-dimensional
flat plate in heave, whose apparent mass per unit span is rho pi c^2 / 4 (Lamb, Hydrodynamics, sec. 71): a wing of
aspect ratio 40, its chordwise panels doubled from 8 to 16, converges to first order (the lattice's edges), and the
Richardson extrapolation of the two is within 2 % of it (the tips of an aspect-ratio-40 wing take about 1 %)."""

import numpy as np

from cfd.apparent_mass import apparent_mass
from cfd.geometry import build_tail_lattice, build_wing_lattice
from cfd.uvlm import UVLMOptions, UVLMSolver


def test_the_impulsive_start_from_rest_is_the_apparent_mass_over_the_step():
    rng = np.random.default_rng(3)
    wing = build_wing_lattice("quarter-ellipse", 0.25, 0.12, 4, 7, "uniform", "cosine")
    wing = wing + np.array([0.0, 0.02, 0.0])  # off the symmetry plane, as a hinge offset puts it
    wing[..., 2] += 0.01 * np.sin(3.0 * wing[..., 1]) + 0.004 * rng.normal(size=wing.shape[:2])  # warped
    tail = build_tail_lattice(0.08, 0.05, 0.05, 0.0, 2, 3) + np.array([-0.3, 0.0, 0.02])
    v = 0.1 * rng.normal(size=wing.shape)
    dt = 2.5e-3
    opt = UVLMOptions(freestream=np.zeros(3), density=1.1, core_radius=1e-3, wake="free", shed_fraction=0.25,
                      far_field_theta=0.0, symmetry=True)
    solver = UVLMSolver([(4, 7), (2, 3)], opt)

    def linear(k, velocities):  # surface k's vertex loads, their part linear in the velocities
        plus = solver.solve([wing, tail], velocities, dt).vertex_forces[k]
        minus = solver.solve([wing, tail], [-u for u in velocities], dt).vertex_forces[k]
        return 0.5 * (plus - minus).ravel()

    loads = linear(0, [v, np.zeros_like(tail)])
    expected = -(apparent_mass([wing, tail], 1.1, True) @ v.ravel()) / dt
    np.testing.assert_allclose(loads, expected, rtol=0.0, atol=1e-10 * np.abs(expected).max())
    tail_loads = linear(1, [np.zeros_like(wing), np.ones_like(tail)])
    np.testing.assert_allclose(apparent_mass([wing, tail], 1.1, True, surface=1) @ np.ones(tail.size) / -dt,
                               tail_loads, rtol=0.0, atol=1e-10 * np.abs(tail_loads).max())


def test_a_long_plate_in_heave_has_the_two_dimensional_apparent_mass():
    rho, c, aspect_ratio = 1.225, 0.1, 40.0
    per_span = []
    for nc in (8, 16):
        plate = build_wing_lattice("rectangle", 0.5 * aspect_ratio * c, c, nc, 40, "uniform", "uniform")
        heave = np.zeros(plate.shape)
        heave[..., 2] = 1.0
        force = -(apparent_mass([plate], rho, True) @ heave.ravel()).reshape(plate.shape)
        assert abs(force[..., 0].sum()) < 1e-12 and abs(force[..., 1].sum()) < 1e-12
        per_span.append(-force[..., 2].sum() / (0.5 * aspect_ratio * c) / (rho * np.pi * c ** 2 / 4.0))
    coarse, fine = per_span
    assert 0.0 < fine - 1.0 < coarse - 1.0  # from above, halving (first order)
    assert abs(2.0 * fine - coarse - 1.0) < 0.02
