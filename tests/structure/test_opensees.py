"""The bundled skeleton against an independent finite-element engine: OpenSeesPy 3.7.1's ElasticTimoshenkoBeam (3-D,
consistent mass: -cMass), meshed independently from cases/flexible-bird-wing.toml by a cross-checking session
(docs/verification.md): the same 47 nodes and 46 elements, rigid joints, the spar's root and the root batten's nodes
clamped, the skin's mass left out ([structure] skin_areal_density = 0), Cowper's shear coefficients computed
independently. That element takes Przemieniecki's stiffness and the closed-form consistent mass, the same element as
structure/timoshenko.py's, so the two agree to the eigen-solvers' round-off (measured: within 3e-9 in frequency, every
mode shape's MAC 1.000000, the static deflections within 1.2e-10 of the largest): this checks the assembly, the
frames of the rods, their joints and the clamping, not the element's theory (tests/structure/test_timoshenko.py
checks that against the exact Timoshenko cantilever). Tolerance 1e-7."""

import tomllib

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from casedata import CASES
from fsi.builders import build_beam_model, case_skeleton, wing_lattice
from fsi.case import parse_case
from structure.modal import solve_modes

# OpenSees's first ten natural frequencies [Hz] of the bare skeleton (57.61 Hz twice: the inner batten, a cantilever
# of its own from the clamped root, bending in its two planes), and its spar tip's displacement and rotations under
# a unit force along +z there [m, rad] (ux, uy, uz, rx, ry, rz; ry is round-off: 1.3e-12)
OPENSEES_HZ = [35.379513, 35.62547186, 53.77813582, 57.61326436, 57.61326452, 63.68829664, 107.46812751,
               130.15323536, 231.00313354, 233.71108398]
OPENSEES_TIP = [0.0, 0.0, 5.52800890e-02, 3.31572798e-01, 0.0, 0.0]


@pytest.fixture(scope="module")
def bare_model():
    data = tomllib.loads((CASES / "flexible-bird-wing.toml").read_text())
    data["structure"]["skin_areal_density"] = 0.0
    case = parse_case(data, CASES / "flexible-bird-wing.toml")
    return build_beam_model(case, case_skeleton(case, wing_lattice(case)))


def test_the_bare_skeletons_frequencies_are_opensees(bare_model):
    assert bare_model.nodes.shape[0] == 47 and bare_model.elements.shape[0] == 46
    modes = solve_modes(bare_model.K_free, bare_model.M_free, 10)
    np.testing.assert_allclose(modes.frequencies_hz, OPENSEES_HZ, rtol=1e-7)


def test_the_spar_tips_static_deflection_is_opensees(bare_model):
    tip = int(np.argmin(np.linalg.norm(bare_model.nodes - [0.0, 0.25, 0.0], axis=1)))
    load = np.zeros(bare_model.n_dof)
    load[6 * tip + 2] = 1.0
    u = bare_model.expand(spla.spsolve(bare_model.K_free.tocsc(), bare_model.restrict(load)))
    np.testing.assert_allclose(u[tip], OPENSEES_TIP, rtol=1e-7, atol=1e-10)
