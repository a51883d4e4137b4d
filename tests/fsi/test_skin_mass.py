"""The skin's mass on the flexible wing ([structure] skin_mass, fsi.builders.skin_masses): the film's mass at its
panels' quadrature points, moved by the load transfer's map of the skeleton's displacements and rotations (the field
that moves the aerodynamic lattice), against the cruder lumping of each panel on its nearest node."""

import tomllib

import numpy as np
import pytest

from casedata import CASES
from fsi.builders import build_beam_model, case_skeleton, wing_lattice
from fsi.case import parse_case
from fsi.errors import UserError
from structure.frame import skew
from structure.modal import solve_modes


def _bird(**structure):
    data = tomllib.loads((CASES / "flexible-bird-wing.toml").read_text())
    data["structure"].update(structure)
    return parse_case(data, CASES / "flexible-bird-wing.toml")


def _film_rigid_mass(lattice, density):
    """6 x 6 rigid-body mass matrix about the origin of a uniform film on the (flat) lattice's panels, each split into
    the triangles (a, b, c) and (a, c, d), whose area, first moment A c and second moment (A / 12)(sum p p^T + s s^T)
    (s the sum of the corners) are exact: [[m I, -[S]x], [[S]x, tr(J) I - J]]."""
    a, b, c, d = lattice[:-1, :-1], lattice[:-1, 1:], lattice[1:, 1:], lattice[1:, :-1]
    m, S, J = 0.0, np.zeros(3), np.zeros((3, 3))
    for p1, p2, p3 in ((a, b, c), (a, c, d)):
        area = 0.5 * np.linalg.norm(np.cross(p2 - p1, p3 - p1), axis=-1)
        corners = np.stack([p1, p2, p3], axis=-2)
        total = corners.sum(axis=-2)
        m += density * area.sum()
        S += density * np.einsum("ij,ijk->k", area, total / 3.0)
        J += density * np.einsum("ij,ijkl->kl", area / 12.0, np.einsum("ijnk,ijnl->ijkl", corners, corners)
                                 + np.einsum("ijk,ijl->ijkl", total, total))
    return np.block([[m * np.eye(3), -skew(S)], [skew(S), np.trace(J) * np.eye(3) - J]])


def test_the_interpolated_skin_has_the_mass_centre_and_inertia_of_its_panels():
    """Moved with the lattice, the skin moves rigidly under a rigid motion of the skeleton (the transfer reproduces
    rigid motions exactly), so the model's rigid-body mass matrix gains the film's exact mass, first moment and
    inertia, integrated independently over its panels' triangles (to 1e-12 of the largest entry: round-off; the
    clamped root takes its share; with one mass at each panel's mean corner, before a review, the pitch inertia was
    0.84 % low); on the nodes the total mass is kept but not the rest (measured: 2.9e-3 of the largest entry off). The skin also changes the
    modes above the third (measured on this wing: the lumped model's 9th and 10th modes, a batten's ends carrying
    little mass, at 199 and 201 Hz against 79 and 83 Hz), not the first two, which bend and twist the spar."""
    case, nodes_case, bare_case = _bird(), _bird(skin_mass="nodes"), _bird(skin_areal_density=0.0)
    lattice = wing_lattice(case)
    sk = case_skeleton(case, lattice)
    model, lumped, bare = (build_beam_model(c, sk if c is not bare_case else case_skeleton(c, wing_lattice(c)))
                           for c in (case, nodes_case, bare_case))
    assert bare.mapped_mass.size == 0 and lumped.mapped_mass.size == 0 and model.mapped_mass.size == 4 * 72
    expected = _film_rigid_mass(lattice, case.structure.skin_areal_density)
    R = bare.rigid_body_vectors()
    added = R.T @ (model.M @ R) - R.T @ (bare.M @ R)
    np.testing.assert_allclose(added, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    on_nodes = R.T @ (lumped.M @ R) - R.T @ (bare.M @ R)
    assert on_nodes[0, 0] == pytest.approx(expected[0, 0], rel=1e-13)
    assert np.abs(on_nodes - expected).max() > 1e-3 * np.abs(expected).max()
    assert model.total_mass() == pytest.approx(lumped.total_mass(), rel=1e-13)
    f = solve_modes(model.K_free, model.M_free, 10).frequencies_hz
    f_nodes = solve_modes(lumped.K_free, lumped.M_free, 10).frequencies_hz
    np.testing.assert_allclose(f[:2], f_nodes[:2], rtol=0.02)
    assert f_nodes[8] > 2.0 * f[8]


def test_a_support_that_leaves_skin_panels_unmoved_is_refused_with_the_keys():
    """A compact RBF whose support leaves some of the skin's mass points beyond every node cannot move the skin: the
    model is refused naming coupling.rbf_radius and structure.skin_mass (the other remedy), before any run."""
    data = tomllib.loads((CASES / "flexible-bird-wing.toml").read_text())
    data["coupling"]["rbf_radius"] = 0.005
    case = parse_case(data, CASES / "flexible-bird-wing.toml")
    with pytest.raises(UserError, match=r"coupling.rbf_radius = 0.005 m: \d+ of 288 skin mass points.*skin_mass"):
        build_beam_model(case, case_skeleton(case, wing_lattice(case)))


def test_projected_links_keep_the_skins_rigid_body_mass_and_load_no_rotation():
    """With [coupling] links = "projected" the flat film follows the skeleton's translations alone: it still moves
    rigidly under a rigid motion of the planar skeleton, so the model gains the film's exact mass, first moment and
    inertia (1e-12, as with nodal links), but its mass reaches the nodes' translations only: the rods' rotations
    carry none of it (their rows of the added mass matrix vanish to round-off), where nodal links give the skin's
    rotary inertia to every rod it lies beside."""
    data = tomllib.loads((CASES / "flexible-bird-wing.toml").read_text())
    data["coupling"]["links"] = "projected"
    case, nodal_case = parse_case(data, CASES / "flexible-bird-wing.toml"), _bird()
    bare_case = _bird(skin_areal_density=0.0)
    sk = case_skeleton(case, wing_lattice(case))
    model, nodal = (build_beam_model(c, sk) for c in (case, nodal_case))
    bare = build_beam_model(bare_case, case_skeleton(bare_case, wing_lattice(bare_case)))
    expected = _film_rigid_mass(wing_lattice(case), case.structure.skin_areal_density)
    R = bare.rigid_body_vectors()
    np.testing.assert_allclose(R.T @ (model.M @ R) - R.T @ (bare.M @ R), expected, rtol=0,
                               atol=1e-12 * np.abs(expected).max())
    rotations = np.zeros(model.M.shape[0], bool)
    rotations[np.arange(model.M.shape[0]) % 6 >= 3] = True
    added, added_nodal = (np.abs((m.M - bare.M).toarray()) for m in (model, nodal))
    assert added[rotations].max() < 1e-12 * added.max()
    assert added_nodal[rotations].max() > 1e-3 * added_nodal.max()
