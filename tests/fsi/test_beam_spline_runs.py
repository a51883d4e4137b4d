"""Coupled runs with [coupling] mapping = "beam-spline" (coupling/beam_spline.py) on the small spar wing of the
coupled tests: a straight spar whose nodes lie on the lattice's stations gives the RBF's run, a cranked spar is
refused with the RBF (which would lose its twist) and flies with the beam spline, its tip chord turning with the
tip node."""

import numpy as np
import pytest

from casedata import spar_wing_case
from fsi.builders import build_beam_model, case_skeleton, wing_lattice
from fsi.case import parse_case
from fsi.errors import UserError
from fsi.fsi_runs import run_fsi

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def _cranked(mapping: str, links: str = "nodal", root_batten: bool = False):
    """The spar wing's spar straight over its inner half and cranked 2 cm aft over its outer half (two rods), with a
    rod along the root chord if asked."""
    data = spar_wing_case(max_iterations=40)
    spar = data["structure"]["rods"][0]
    data["structure"]["rods"] = [dict(spar, name="inner spar", points=[[0.0, 0.0, 0.0], [0.0, 0.075, 0.0]], elements=4),
                                 dict(spar, name="outer spar", points=[[0.0, 0.075, 0.0], [-0.02, 0.15, 0.0]],
                                      elements=4)]
    if root_batten:
        data["structure"]["rods"].append(dict(spar, name="root batten", points=[[0.0, 0.0, 0.0], [-0.06, 0.0, 0.0]],
                                              elements=3))
    data["coupling"].update(mapping=mapping, links=links)
    data["aero"]["max_cycles"] = 3
    return parse_case(data)


def _run(case):
    lattice = wing_lattice(case)
    return run_fsi(case, case_skeleton(case, lattice), lattice=lattice)


@pytest.mark.parametrize("links", ["nodal", "projected"])
def test_a_cranked_spar_is_refused_with_the_rbf(links):
    """The RBF spans the cranked spar's plane and would not carry its twist to the chords: refused (exit 2)
    naming coupling.mapping and the remedy."""
    with pytest.raises(UserError, match='coupling.mapping = "rbf": .* set \\[coupling\\] mapping = "beam-spline"') as e:
        _run(_cranked("rbf", links))
    assert e.value.exit_status == 2


_Y = np.linspace(0.0, 1.0, 11)
_SPARS = {  # 1 m spars (11 nodes) under a 0.3 m chord
    "straight": np.column_stack([0 * _Y, _Y, 0 * _Y]),
    "swept": np.column_stack([-0.3 * _Y, _Y, 0 * _Y]),
    "cranked": np.column_stack([np.where(_Y > 0.5, -0.3 * (_Y - 0.5), 0.0), _Y, 0 * _Y]),
    "gull": np.column_stack([0 * _Y, _Y, np.where(_Y > 0.4, 0.25 * (_Y - 0.4), 0.1 * np.sin(np.pi * _Y / 0.8))]),
    "curved up": np.column_stack([0 * _Y, _Y, 0.1 * _Y ** 2]),
}


KERNELS = (("wendland-c2", 0.5), ("wendland-c2", 1.0), ("thin-plate", 0.5), ("gaussian", 0.5))


def _twist_kept(nodes, links, kernel, radius):
    """The share of a spar's twist theta_y = 0.01 y that the RBF carries to the tip chord's trailing edge 0.3 m behind
    the spar's tip, against the rigid link's 3e-3 m."""
    from coupling.transfer import Transfer

    tip = nodes[10]
    state = np.zeros((len(nodes), 6))
    state[:11, 4] = 0.01 * nodes[:11, 1]
    lattice = np.vstack([tip + np.array([-0.3, 0.0, 0.0]), tip, nodes[:11] + np.array([-0.15, 0.0, 0.0]),
                         [[-0.3, 0.0, 0.0]]])
    t = Transfer(nodes, lattice, kernel, radius, fixed=lattice[:, 1] <= 1e-9, links=links)
    return t.displacements(state)[0, 2] / 3e-3


@pytest.mark.parametrize("links", ["nodal", "projected"])
@pytest.mark.parametrize("root_batten", [False, True], ids=["alone", "root batten"])
@pytest.mark.parametrize("shape", list(_SPARS))
def test_the_rbf_is_refused_for_the_chains_whose_twist_it_loses(shape, root_batten, links):
    """fsi.builders refuses mapping = "rbf" exactly where the RBF loses more than 10 % of a single chain's twist at
    the tip trailing edge with any of four kernels and radii (measured: a cranked spar keeps 0.2 to 26 % of it, 64 to
    97 % beside a clamped root batten with nodal links, a swept straight spar beside one 89 to 101 %, any spar
    beside one with projected links nothing), and elsewhere the RBF keeps all of it within 1 % (the swept spar alone
    up to 8.5 % more with nodal links: its chords take the twist of the station their perpendicular meets)."""
    from fsi.builders import _single_bent_chain

    nodes, elements, root = _SPARS[shape], np.column_stack([np.arange(10), np.arange(1, 11)]), [0]
    if root_batten:
        nodes = np.vstack([nodes, np.column_stack([-np.linspace(0.06, 0.3, 5), np.zeros(5), np.zeros(5)])])
        elements = np.vstack([elements, [[0, 11]], np.column_stack([np.arange(11, 15), np.arange(12, 16)])])
        root = [0, 11, 12, 13, 14, 15]
    kept = np.array([_twist_kept(nodes, links, kernel, radius) for kernel, radius in KERNELS])
    refused = _single_bent_chain(nodes, elements, root, links)
    assert refused == bool(kept.min() < 0.9)
    if not refused:
        assert np.all(kept > 0.99) and np.all(kept < 1.09)


def test_a_cranked_spar_beside_a_root_batten_flies_with_the_beam_spline():
    """The root batten on the root chord is clamped whole: the spline follows the spar alone (fsi.builders.
    off_root_elements), and the run ends periodic or at its cycles with finite loads."""
    case = _cranked("beam-spline", "projected", root_batten=True)
    run = _run(case)
    assert np.all(np.isfinite(run.forces)) and run.cycles == 3 and run.tip_deflection_amplitude > 1e-3


def test_the_beam_spline_flies_a_straight_spar_as_the_rbf_does_where_its_nodes_lie_on_the_stations():
    """6 elements under 6 spanwise panels: every lattice station on a node, where the collinear RBF interpolates
    the node's own value, so both mappings give one operator and one coupled run (forces to 1e-9 of their
    amplitude)."""
    runs = []
    for mapping in ("rbf", "beam-spline"):
        data = spar_wing_case()
        data["structure"]["rods"][0]["elements"] = 6
        data["coupling"]["mapping"] = mapping
        data["aero"]["max_cycles"] = 3
        runs.append(_run(parse_case(data)))
    rbf, spline = runs
    amplitude = np.ptp(rbf.forces, axis=0).max()
    np.testing.assert_allclose(spline.forces, rbf.forces, rtol=0, atol=1e-9 * amplitude)
    assert rbf.tip_deflection_amplitude > 1e-3  # a wing that deflects


def test_a_cranked_spars_tip_chord_turns_with_its_tip_node():
    """With the beam spline and projected links the tip chord (station 0.15 m, the tip node's) follows the tip
    node's rigid link at every step of the last cycle, u_tip + theta_tip x (x - x_tip), to round-off, and the
    twist it carries is no round-off (the trailing edge moves by more than a tenth of a millimetre through it)."""
    case = _cranked("beam-spline", "projected")
    run = _run(case)
    assert np.all(np.isfinite(run.forces)) and run.cycles == 3
    lattice = wing_lattice(case)
    tip = run.tip_node
    u, theta = run.nodal_displacement[:, tip, :3], run.nodal_displacement[:, tip, 3:]
    arm = lattice[:, -1] - run.nodes[tip]  # (nc + 1, 3): the tip chord's points from the tip node
    expected = u[:, None, :] + np.cross(theta[:, None, :], arm[None, :, :])
    scale = np.abs(run.lattice_deflection).max()
    np.testing.assert_allclose(run.lattice_deflection[:, :, -1], expected, rtol=0, atol=1e-12 * scale)
    twist_motion = np.abs(np.cross(theta[:, None, :], arm[None, -1:, :])).max()
    assert twist_motion > 1e-4


def test_a_skin_moved_by_the_beam_spline_has_its_panels_rigid_mass():
    """structure.skin_mass = "interpolated" moves the film's mass with the transfer (fsi.builders.skin_masses): with
    the beam spline, which reproduces rigid motions too, the model's rigid-body mass matrix gains the film's exact
    mass, first moment and inertia (tests/fsi/test_skin_mass.py's independent integration; 1e-12 of the largest
    entry)."""
    from test_skin_mass import _film_rigid_mass

    case = _cranked("beam-spline")
    data = case.model_dump()
    bare = parse_case(data)
    data["structure"]["skin_areal_density"] = 0.05
    skinned = parse_case(data)
    lattice = wing_lattice(case)
    bare_model, model = (build_beam_model(c, case_skeleton(c, lattice)) for c in (bare, skinned))
    assert model.mapped_mass.size > 0
    R = bare_model.rigid_body_vectors()
    added = R.T @ (model.M @ R) - R.T @ (bare_model.M @ R)
    expected = _film_rigid_mass(lattice, 0.05)
    np.testing.assert_allclose(added, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
