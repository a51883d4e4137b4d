"""Parasite drag model (cfd/drag.py) against flat-plate and CdS formulas."""

import numpy as np

from cfd.drag import body_drag_force, friction_coefficient, wing_friction_forces
from cfd.geometry import build_wing_lattice


def test_flat_plate_at_zero_incidence_is_blasius():
    """A rectangular plate aligned with the stream: D = 1/2 rho U^2 (2 S) 1.328/sqrt(U c / nu) (Blasius), along the stream."""
    wing = build_wing_lattice("rectangle", 0.2, 0.05, 4, 6)
    u, rho, nu = 6.0, 1.2, 1.5e-5
    f = wing_friction_forces(wing, np.zeros_like(wing), np.array([-u, 0.0, 0.0]), rho, nu, "laminar").sum(axis=(0, 1))
    expected = 0.5 * rho * u**2 * 2 * 0.2 * 0.05 * 1.328 / np.sqrt(u * 0.05 / nu)
    np.testing.assert_allclose(f, [-expected, 0.0, 0.0], rtol=1e-12, atol=1e-15)


def test_friction_follows_relative_velocity_and_ignores_normal_part():
    """A plate moving along its normal feels no friction from that motion; only the tangential part counts."""
    wing = build_wing_lattice("rectangle", 0.2, 0.05, 2, 2)
    vel = np.zeros_like(wing)
    vel[..., 2] = 3.0  # plunging down: normal to the plate
    f = wing_friction_forces(wing, vel, np.zeros(3), 1.2, 1.5e-5, "turbulent")
    assert np.allclose(f, 0.0)
    assert np.isclose(friction_coefficient(1e6, "turbulent"), 0.074 / 1e6**0.2)


def test_body_drag_area():
    f = body_drag_force(np.array([-5.0, 0.0, -0.3]), 1.225, 2e-4)
    speed = np.hypot(5.0, 0.3)
    np.testing.assert_allclose(f, 0.5 * 1.225 * 2e-4 * speed * np.array([-5.0, 0.0, -0.3]))


def test_friction_on_a_warped_moving_lattice_is_the_definition():
    """wing_friction_forces (a compiled loop over the panels) against the module docstring's formula written with
    numpy on a warped, tapered lattice with random vertex velocities: per panel the relative velocity of the corners'
    mean, less its part along the panel's area vector (cfd.geometry), the strip's mean side chord in Re, both faces
    wetted (round-off: 1e-14 of the largest force)."""
    from cfd.geometry import panel_area_vectors, panel_centroids

    rng = np.random.default_rng(5)
    wing = build_wing_lattice("quarter-ellipse", 0.25, 0.12, 4, 6)
    wing = wing + 2e-3 * rng.standard_normal(wing.shape)
    vel = 4.0 * rng.standard_normal(wing.shape)
    air, rho, nu = np.array([-9.0, 0.5, 1.0]), 1.2, 1.5e-5
    area_vec = panel_area_vectors(wing)
    area = np.linalg.norm(area_vec, axis=-1)
    normal = area_vec / area[..., None]
    rel = air - panel_centroids(vel)
    v_t = rel - np.einsum("ijk,ijk->ij", rel, normal)[..., None] * normal
    speed = np.linalg.norm(v_t, axis=-1)
    side = np.linalg.norm(wing[-1] - wing[0], axis=-1)
    chord = 0.5 * (side[:-1] + side[1:])
    for model in ("laminar", "turbulent"):
        cf = friction_coefficient(speed * chord / nu, model)
        expected = (0.5 * rho * cf * 2.0 * area * speed)[..., None] * v_t
        got = wing_friction_forces(wing, vel, air, rho, nu, model)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-14 * np.abs(expected).max())
