"""The beam spline (coupling/beam_spline.py): a lattice on a single chain of rods along the span (a cranked, curved
or gull spar with no rods across the chord), attached to it station by station. Checked: rigid motions of the chain
move the lattice rigidly (1e-12, both links), a twist of a cranked spar turns its chords as the rigid link of a
straight spar does (the RBF lost it: 7e-6 to 8e-4 m against 3e-3 m, docs/verification.md), the transpose conserves
force, moment and virtual work (1e-12), the interpolation error between nodes is the linear interpolant's
(3 / (8 N^2) of a cantilever's tip deflection), a straight spar whose nodes lie on the lattice's stations gives the
RBF's own operator, and skeletons it cannot follow are refused with the node."""

import numpy as np
import pytest

from coupling.beam_spline import beam_spline_weights, chain_nodes
from coupling.transfer import LINKS, Transfer

Y = np.linspace(0.0, 1.0, 11)
# a 1 m spar cranked aft by 0.15 m over its outer half, and the same spar as a gull wing (dihedral break)
CRANKED = np.column_stack([np.where(Y > 0.5, -0.3 * (Y - 0.5), 0.0), Y, np.zeros(11)])
GULL = np.column_stack([np.zeros(11), Y, np.where(Y > 0.4, 0.25 * (Y - 0.4), 0.1 * np.sin(np.pi * Y / 0.8))])
ELEMENTS = np.column_stack([np.arange(10), np.arange(1, 11)])
CHORD = 0.3
STATIONS = np.linspace(0.0, 1.0, 13)


def _lattice(spar):
    """A 0.3 m chord behind the spar at 13 stations, 7 chordwise points each (the chord at the spar's height)."""
    x0 = np.interp(STATIONS, spar[:, 1], spar[:, 0])
    z0 = np.interp(STATIONS, spar[:, 1], spar[:, 2])
    return np.array([[x + a, y, z] for x in np.linspace(0.0, -CHORD, 7) for y, a, z in zip(STATIONS, x0, z0)])


def _rigid(nodes, U, Theta, origin):
    out = np.zeros((len(nodes), 6))
    out[:, :3] = U + np.cross(Theta, nodes - origin)
    out[:, 3:] = Theta
    return out


def _transfer(spar, points, links):
    return Transfer(spar, points, "wendland-c2", 0.3, links=links, mapping="beam-spline", elements=ELEMENTS)


@pytest.mark.parametrize("links", LINKS)
@pytest.mark.parametrize("spar", [CRANKED, GULL], ids=["cranked", "gull"])
def test_rigid_motion_of_the_chain_moves_the_lattice_rigidly(spar, links):
    """U + Theta x (x - o) at every lattice point, those beyond the chain's stations too (the end's rigid link):
    the nodes' displacements are linear along each straight element and the crank lies on a node (1e-12)."""
    points = np.vstack([_lattice(spar), [[-0.1, 1.2, 0.05], [0.05, -0.1, 0.0]]])
    t = _transfer(spar, points, links)
    U, Theta, o = np.array([1e-3, -2e-3, 5e-3]), np.array([0.01, -0.02, 0.015]), np.array([0.05, -0.1, 0.02])
    np.testing.assert_allclose(t.displacements(_rigid(spar, U, Theta, o)), U + np.cross(Theta, points - o),
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("spar", [CRANKED, GULL], ids=["cranked", "gull"])
def test_a_cranked_spar_turns_its_chords_as_a_straight_one_does(spar):
    """The spar twisted by theta_y = 0.01 y rad (a rotation about the span axis, linear in the station): with
    projected links every lattice point moves by theta x (x - p), p the spar's point at its station, so each chord
    turns rigidly about the spar: the tip trailing edge, 0.3 m behind it, by 0.01 x 0.3 = 3e-3 m, as behind a
    straight spar (1e-15). Nodal links put each of the two nodes' rotations on its own arm: off by
    xi (1 - xi) k dy dx between two nodes dy and dx apart along and across the span (at most 7.5e-6 m here)."""
    points = _lattice(spar)
    nodal = np.zeros((11, 6))
    nodal[:, 4] = 0.01 * spar[:, 1]
    p_x = np.interp(points[:, 1], spar[:, 1], spar[:, 0])
    p_z = np.interp(points[:, 1], spar[:, 1], spar[:, 2])
    theta = 0.01 * points[:, 1]
    expected = np.column_stack([theta * (points[:, 2] - p_z), np.zeros(len(points)), -theta * (points[:, 0] - p_x)])
    np.testing.assert_allclose(_transfer(spar, points, "projected").displacements(nodal), expected, rtol=0,
                               atol=1e-15)
    step = np.abs(np.diff(spar, axis=0)).max(axis=0)
    bound = 0.25 * 0.01 * step[1] * max(step[0], step[2])
    np.testing.assert_allclose(_transfer(spar, points, "nodal").displacements(nodal), expected, rtol=0,
                               atol=bound + 1e-15)
    tip_te = np.argmin(np.abs(points[:, 1] - 1.0) + np.abs(points[:, 0] - (spar[-1, 0] - CHORD)))
    assert expected[tip_te, 2] == pytest.approx(3e-3, rel=1e-12)


@pytest.mark.parametrize("links", LINKS)
def test_the_transpose_conserves_force_moment_and_virtual_work(links):
    """Random forces on the cranked spar's lattice: the nodal loads T^T F have the same total force and moment
    about an arbitrary point, and F . u_a = F_s . q for a random nodal state (1e-12 relative)."""
    rng = np.random.default_rng(3)
    points = _lattice(CRANKED)
    t = _transfer(CRANKED, points, links)
    forces = rng.normal(size=points.shape)
    loads = t.loads(forces)
    o = np.array([0.3, -0.2, 0.1])
    np.testing.assert_allclose(loads[:, :3].sum(axis=0), forces.sum(axis=0), rtol=0, atol=1e-12)
    moment = np.cross(CRANKED - o, loads[:, :3]).sum(axis=0) + loads[:, 3:].sum(axis=0)
    np.testing.assert_allclose(moment, np.cross(points - o, forces).sum(axis=0), rtol=0, atol=1e-12)
    q = rng.normal(size=(11, 6))
    assert np.sum(forces * t.displacements(q)) == pytest.approx(np.sum(loads * q), rel=1e-12)


@pytest.mark.parametrize("n", [10, 20])
def test_the_deflection_between_nodes_is_the_linear_interpolants(n):
    """A cantilever's deflection under a tip load, w = P (3 L x^2 - x^3) / (6 EI), given at N + 1 nodes: at the
    elements' midpoints the spline is off by at most h^2 / 8 max w'' = 3 / (8 N^2) of the tip deflection (0.375 %
    at N = 10), and by more than 0.9 of it (the first element's midpoint, where the curvature is largest)."""
    y = np.linspace(0.0, 1.0, n + 1)
    spar = np.column_stack([np.zeros(n + 1), y, np.zeros(n + 1)])
    w = (3.0 * y ** 2 - y ** 3) / 2.0  # tip deflection 1
    mid = 0.5 * (y[1:] + y[:-1])
    H = beam_spline_weights(spar, np.column_stack([np.arange(n), np.arange(1, n + 1)]),
                            np.column_stack([np.zeros(n), mid, np.zeros(n)]))
    error = np.abs(H @ w - (3.0 * mid ** 2 - mid ** 3) / 2.0).max()
    assert 0.9 * 3.0 / (8.0 * n * n) < error <= 3.0 / (8.0 * n * n)


@pytest.mark.parametrize("links", LINKS)
def test_a_straight_spar_on_the_lattice_stations_is_the_rbfs_operator(links):
    """Where every lattice station lies on a node of a straight spar, the RBF (collinear: weights from the station
    alone, coupling.rbf) interpolates each node's own value, and the beam spline takes it too: the same operator
    (1e-12)."""
    spar = np.column_stack([np.zeros(13), STATIONS, np.zeros(13)])
    points = _lattice(spar)
    elements = np.column_stack([np.arange(12), np.arange(1, 13)])
    spline = Transfer(spar, points, "wendland-c2", 0.3, links=links, mapping="beam-spline", elements=elements)
    rbf = Transfer(spar, points, "wendland-c2", 0.3, links=links)
    np.testing.assert_allclose(spline.operator, rbf.operator, rtol=0, atol=1e-12)


def test_the_weights_are_linear_in_the_station_and_the_ends_own_beyond_the_chain():
    """A point at station 0.75 m (between nodes 7 and 8 of the cranked spar, 0.7 and 0.8 m) takes them half and half
    whatever its chordwise and vertical offset, one at a node's station takes that node alone, and points beyond the
    tip and inboard of the root take the end node alone (its rigid link), not an extrapolation."""
    points = np.array([[-0.3, 0.75, 0.02], [0.1, 0.725, 0.0], [-0.2, 0.3, 0.0], [-0.1, 1.2, 0.0], [0.0, -0.1, 0.0]])
    H = beam_spline_weights(CRANKED, ELEMENTS[::-1, ::-1], points)  # the elements in any order and direction
    expected = np.zeros((5, 11))
    expected[0, [7, 8]] = 0.5
    expected[1, [7, 8]] = 0.75, 0.25
    expected[2, 3] = 1.0
    expected[3, 10] = 1.0
    expected[4, 0] = 1.0
    np.testing.assert_allclose(H, expected, rtol=0, atol=1e-12)


def test_skeletons_the_spline_cannot_follow_are_refused_with_the_node():
    """A branch (a batten from a spar node), a chain turning back along the span or keeping its station, a gap, a
    loop beside the chain, a repeated element, an element outside the nodes, non-finite points and an unknown
    mapping: each a ValueError saying which."""
    nodes = np.vstack([CRANKED, [[-0.1, 0.5, 0.0]]])
    with pytest.raises(ValueError, match=r"branches at node 5, \(0, 0.5, 0\) m"):
        chain_nodes(nodes, np.vstack([ELEMENTS, [[5, 11]]]))
    hook = np.vstack([CRANKED, [[-0.3, 0.9, 0.0]]])  # the tip bent back inboard
    with pytest.raises(ValueError, match="does not advance along the span at node 11"):
        chain_nodes(hook, np.vstack([ELEMENTS, [[10, 11]]]))
    tip_batten = np.vstack([CRANKED, [[-0.3, 1.0, 0.0]]])
    with pytest.raises(ValueError, match="does not advance along the span at node 11"):
        chain_nodes(tip_batten, np.vstack([ELEMENTS, [[10, 11]]]))
    with pytest.raises(ValueError, match="node 5, .* is not on the chain from node 0"):
        chain_nodes(CRANKED, np.delete(ELEMENTS, 4, axis=0))
    triangle = np.vstack([CRANKED, [[0.5, 0.2, 0.0], [0.5, 0.3, 0.0], [0.6, 0.25, 0.0]]])
    with pytest.raises(ValueError, match="node 11, .* is not on the chain"):
        chain_nodes(triangle, np.vstack([ELEMENTS, [[11, 12], [12, 13], [13, 11]]]))
    with pytest.raises(ValueError, match="elements 3 and 10 join the same nodes 3 and 4"):
        chain_nodes(CRANKED, np.vstack([ELEMENTS, [[4, 3]]]))
    with pytest.raises(ValueError, match="outside the 11 nodes"):
        chain_nodes(CRANKED, np.vstack([ELEMENTS, [[10, 11]]]))
    with pytest.raises(ValueError, match="must be finite"):
        beam_spline_weights(CRANKED, ELEMENTS, np.array([[0.0, np.nan, 0.0]]))
    with pytest.raises(ValueError, match="unknown mapping"):
        Transfer(CRANKED, _lattice(CRANKED), "wendland-c2", 0.3, mapping="nearest")
