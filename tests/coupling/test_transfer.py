"""Load and displacement transfer (coupling/transfer.py): rigid motions exact (also for a single spar and a
planar skeleton), rotations carried (a spar-only wing twists), and the transpose conservative: total force,
total moment about any point and virtual work, each to round-off; for both links, the nodal rigid links and
the links from the projection on the skeleton (a beam spline)."""

import numpy as np
import pytest

from cfd.geometry import build_wing_lattice
from coupling.rbf import KERNELS
from coupling.transfer import LINKS, Transfer

RNG = np.random.default_rng(7)
LATTICE = build_wing_lattice("quarter-ellipse", 0.25, 0.12, 6, 12, "cosine").reshape(-1, 3)
SPAR = np.column_stack([np.zeros(11), np.linspace(0.0, 0.25, 11), np.zeros(11)])
# a planar skeleton: spar, root batten and two diagonal battens (the bundled wing's kind)
SKELETON = np.vstack([SPAR, [[-0.04, 0.0, 0.0], [-0.08, 0.0, 0.0], [-0.12, 0.0, 0.0]],
                      np.column_stack([np.linspace(-0.02, -0.09, 4), np.linspace(0.025, 0.15, 4), np.zeros(4)]),
                      np.column_stack([np.linspace(-0.015, -0.045, 3), np.linspace(0.17, 0.225, 3), np.zeros(3)])])
RADIUS = {"wendland-c2": 0.08, "thin-plate": 0.1, "gaussian": 0.05}
# the skeleton with a kinked dihedral of 1e-4 outboard of y = 0.1 m: thinner than the RBF keeps as a direction
# (coupling.rbf.spanned_directions), so its nodes lie off the plane the RBF spans
KINKED = SKELETON.copy()
KINKED[:, 2] = 1e-4 * np.maximum(SKELETON[:, 1] - 0.1, 0.0)
# the lattice with a camber of 4 % of the root chord: its points lie off the planar skeleton's plane
_x, _y = LATTICE[:, 0], LATTICE[:, 1]
CAMBERED = LATTICE + np.column_stack([0 * _x, 0 * _x, 0.0048 * np.sin(np.pi * _x / -0.12) * (1 - (_y / 0.25) ** 2)])


def _rigid(nodes, U, Theta, origin):
    """Nodal (n, 6) of a small rigid motion: u = U + Theta x (x - o), theta = Theta."""
    out = np.zeros((len(nodes), 6))
    out[:, :3] = U + np.cross(Theta, nodes - origin)
    out[:, 3:] = Theta
    return out


@pytest.mark.parametrize("links", LINKS)
@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("nodes", [SPAR, SKELETON, KINKED], ids=["spar", "skeleton", "kinked"])
@pytest.mark.parametrize("lattice", [LATTICE, CAMBERED], ids=["flat", "cambered"])
def test_rigid_motion_moves_the_lattice_rigidly(kernel, nodes, links, lattice):
    """A rigid motion of the skeleton gives every lattice point U + Theta x (x - o), with a collinear spar, a
    planar skeleton and one with a dihedral too slight for the RBF's plane alike, a flat and a cambered lattice:
    1e-12. Nodal links: the predictions are all equal, and the RBF rows sum to one. Projected links: the RBF's
    image of the point, x^ = sum H x_n, moves by U + Theta x (x^ - o) (rows summing to one), and the link adds
    Theta x (x - x^); with the geometric projection onto the RBF's plane instead, the kinked skeleton's error was
    2e-6 to 3e-4 of the motion (a review)."""
    t = Transfer(nodes, lattice, kernel, RADIUS[kernel], links=links)
    U, Theta, o = np.array([1e-3, -2e-3, 5e-3]), np.array([0.01, -0.02, 0.015]), np.array([0.05, -0.1, 0.02])
    np.testing.assert_allclose(t.displacements(_rigid(nodes, U, Theta, o)), U + np.cross(Theta, lattice - o),
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("links", LINKS)
def test_a_spar_only_wing_twists_with_its_spar(links):
    """A leading-edge spar whose twist grows along the span, theta_y(y) = k y: each lattice point at chordwise
    x behind it moves by theta x (x, 0, 0) = (0, 0, -theta_y x) (the trailing edge down for nose-up twist)
    where the twist is linear between nodes; with the Wendland kernel and a radius of two node spacings the
    interpolated twist is exact for a linear field along the spar (1e-10)."""
    k = 0.2  # rad/m
    nodal = np.zeros((len(SPAR), 6))
    nodal[:, 4] = k * SPAR[:, 1]
    for kernel in KERNELS:
        u = Transfer(SPAR, LATTICE, kernel, RADIUS[kernel], links=links).displacements(nodal)
        np.testing.assert_allclose(u[:, 2], -k * LATTICE[:, 1] * LATTICE[:, 0], rtol=0, atol=1e-10)
        np.testing.assert_allclose(u[:, :2], 0.0, atol=1e-10)


@pytest.mark.parametrize("links", LINKS)
@pytest.mark.parametrize("kernel", KERNELS)
@pytest.mark.parametrize("lattice", [LATTICE, CAMBERED], ids=["flat", "cambered"])
@pytest.mark.parametrize("nodes", [SKELETON, KINKED], ids=["skeleton", "kinked"])
def test_loads_conserve_force_moment_and_virtual_work(kernel, links, lattice, nodes):
    """Random forces at the lattice points: the nodal loads (transpose) have the same total force and the same
    total moment about an arbitrary point (1e-12 of the load scale), and for a random nodal motion the work of
    the aerodynamic forces on the lattice displacements equals the work of the nodal forces and moments on
    the nodal displacements and rotations (1e-12)."""
    t = Transfer(nodes, lattice, kernel, RADIUS[kernel], links=links)
    F = RNG.normal(size=lattice.shape)
    loads = t.loads(F)
    o = np.array([0.3, -0.2, 0.1])
    scale = np.abs(F).sum()
    np.testing.assert_allclose(loads[:, :3].sum(axis=0), F.sum(axis=0), rtol=0, atol=1e-12 * scale)
    m_nodes = np.cross(nodes - o, loads[:, :3]).sum(axis=0) + loads[:, 3:].sum(axis=0)
    np.testing.assert_allclose(m_nodes, np.cross(lattice - o, F).sum(axis=0), rtol=0, atol=1e-12 * scale)
    nodal = RNG.normal(size=(len(nodes), 6)) * 1e-3
    work_aero = np.sum(F * t.displacements(nodal))
    work_struct = np.sum(loads * nodal)
    assert work_aero == pytest.approx(work_struct, rel=1e-12, abs=1e-15)



@pytest.mark.parametrize("kernel", KERNELS)
def test_coincident_points_move_as_one_bitwise(kernel):
    """The quarter ellipse's zero-length tip chord puts 7 lattice vertices on one point: they get one displacement,
    bitwise, from Transfer.displacements and from a coupled step's interface values (coupling.beam.BeamStructure),
    both computed from the distinct points' rows. Rounded apart (a blocked matrix product may round a block's rows
    and its remainder's differently: 1e-19 m was measured), the UVLM's kernel between them is singular."""
    from coupling.beam import BeamStructure
    from structure.model import ElementProperties, build_model
    from structure.newmark import Newmark
    from structure.sections import Material, circular

    t = Transfer(SKELETON, LATTICE, kernel, RADIUS[kernel], fixed=LATTICE[:, 1] <= 1e-12)
    _, first, inverse = np.unique(LATTICE, axis=0, return_index=True, return_inverse=True)
    same = first[inverse.ravel()]
    assert np.count_nonzero(same != np.arange(len(LATTICE))) >= 6  # the tip's vertices
    for _ in range(3):
        x = t.displacements(RNG.normal(size=(len(SKELETON), 6)) * 1e-2)
        np.testing.assert_array_equal(x, x[same])
    props = ElementProperties.uniform(10, circular(2e-3, 0.3), Material(E=1.2e11, G=5e9, density=1600.0))
    elements = np.column_stack([np.arange(10), np.arange(1, 11)])  # the spar of SKELETON, clamped at the root
    model = build_model(SPAR, elements, props, clamped=[0])
    structure = BeamStructure(Newmark.for_model(model, 1e-3), Transfer(SPAR, LATTICE, kernel, RADIUS[kernel]))
    structure.integrator.u = RNG.normal(size=model.free.size) * 1e-2
    x, _ = structure.interface()
    np.testing.assert_array_equal(x, x[same])

@pytest.mark.parametrize("links", LINKS)
@pytest.mark.parametrize("kernel", KERNELS)
def test_a_bending_spar_moves_its_chords_without_twisting_them(kernel, links):
    """A leading-edge spar bent to u_z = a y^2 (theta_x = 2 a y), no torsion: every chord of the lattice behind it
    moves as its station does, without twist, to round-off (the RBF's distances are measured along the spar:
    coupling.rbf). Measured in space, the weights varied along the chord, and the Goland wing's spar bent to 0.1 m
    at the tip twisted its chords by up to 3.3e-3 rad (a review, 2026-12-24)."""
    a = 0.01 / 0.25 ** 2
    nodal = np.zeros((len(SPAR), 6))
    nodal[:, 2], nodal[:, 3] = a * SPAR[:, 1] ** 2, 2.0 * a * SPAR[:, 1]
    u = Transfer(SPAR, LATTICE, kernel, RADIUS[kernel], links=links).displacements(nodal).reshape(7, 13, 3)
    np.testing.assert_allclose(u[..., 2] - u[:1, :, 2], 0.0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(u[..., :2], 0.0, atol=1e-15)


@pytest.mark.parametrize("kernel", KERNELS)
def test_projected_links_hold_a_flat_skin_to_the_rods_by_forces_alone(kernel):
    """Under the planar skeleton, the flat lattice with projected links follows the nodes' translations alone: the
    rods' rotations (a batten's torsion) move none of its points, and its loads reach the nodes as forces without
    moments (the skin spans the rods like a film). With nodal links the same rotations move it, and the loads
    carry the moments of their arms: the two differ exactly by the in-plane arms' terms."""
    projected = Transfer(SKELETON, LATTICE, kernel, RADIUS[kernel], links="projected")
    rotations = np.zeros((len(SKELETON), 6))
    rotations[:, 3:] = RNG.normal(size=(len(SKELETON), 3)) * 1e-2
    np.testing.assert_allclose(projected.displacements(rotations), 0.0, rtol=0, atol=1e-15)  # round-off arms
    F = RNG.normal(size=LATTICE.shape)
    np.testing.assert_allclose(projected.loads(F)[:, 3:], 0.0, rtol=0, atol=1e-14)
    translations = RNG.normal(size=(len(SKELETON), 6)) * 1e-3
    translations[:, 3:] = 0.0
    nodal = Transfer(SKELETON, LATTICE, kernel, RADIUS[kernel])
    np.testing.assert_allclose(projected.displacements(translations), nodal.displacements(translations), rtol=0,
                               atol=1e-15)
    assert np.abs(nodal.displacements(rotations)).max() > 1e-4
