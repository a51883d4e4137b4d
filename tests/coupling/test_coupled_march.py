"""The coupled time step (coupling/schemes.py) on a small flapping spar wing (tests/coupling/wings.py):
the structure-only limit, and the added-mass instability that separates the loose from the strong scheme."""

import numpy as np
import pytest

from coupling.acceleration import make_acceleration
from coupling.beam import BeamStructure
from coupling.interfaces import CouplingError, IterationLog
from coupling.periodic import PeriodicityTest, periodic_scheme
from coupling.schemes import CoupledMarch
from structure.newmark import Newmark
from wings import SPAN, FlappingSparWing, spar_model

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def _march(wing, scheme, steps, acceleration=None, tolerance=1e-6, max_iterations=200):
    """Impulsive start on the undeformed wing, then coupled steps (coupling.schemes.CoupledMarch); returns the
    nodal displacements after every step from 1 on and the iterations of each."""
    log = IterationLog("step")
    march = CoupledMarch(wing.fluid, wing.structure, scheme, acceleration, tolerance, max_iterations, log)
    history = []
    for k in range(steps):
        march.step(k)
        u = wing.structure.nodal[0]
        if not np.all(np.isfinite(u)) or np.abs(u).max() > 1.0:  # a 15 cm wing deflecting by metres: diverged
            raise CouplingError(f"diverged at step {k}")
        if k:
            history.append(u.copy())
    return np.array(history), log.iterations[1:]


@pytest.mark.parametrize("scheme", ["loose", "strong"])
def test_zero_air_density_gives_the_structure_only_response_exactly(scheme):
    """With rho = 0 the fluid's loads vanish identically, so the coupled march must be the structure-only
    flapping response of structure.newmark (same frame motion, damping and steps) bit for bit."""
    wing = FlappingSparWing(spar_model(), rho=0.0)
    alone = wing.structure_only()
    coupled, _ = _march(wing, scheme, 30, make_acceleration("iqn-ils", 0.5))
    for k in range(29):
        u, _, _ = alone.step()
        np.testing.assert_array_equal(coupled[k], u)
    assert np.abs(coupled).max() > 1e-4  # the flapping inertia does bend the spar


def test_no_scheme_loads_the_structure_with_the_impulsive_start():
    """Step 0's loads hold the impulsive start's added-mass spike (dGamma/dt = Gamma/dt, an artefact of starting
    the flow from rest): the loose scheme's first step, which takes the step before's loads, starts the structure
    under its frame loads alone, as the strong scheme does (its first step takes step 1's loads). So the loose
    march's first step is the structure-only response, bit for bit, in air too."""
    wing = FlappingSparWing(spar_model())
    alone = wing.structure_only()
    coupled, _ = _march(wing, "loose", 3)  # steps 1 and 2
    np.testing.assert_array_equal(coupled[0], alone.step()[0])
    assert not np.array_equal(coupled[1], alone.step()[0])  # from the second step on the air loads it


def test_added_mass_loose_diverges_strong_converges_and_the_accelerations_rank():
    """A very light spar (density 200 kg/m^3: 0.09 g against about 0.5 g of air that the plate carries along,
    rho pi c^2 / 4 per span) is the added-mass problem of partitioned coupling (Causin, Gerbeau & Nobile 2005):
    the loose scheme diverges; the strong scheme converges with constant relaxation (w = 0.1, below 2 / (1 +
    the largest gain)), Aitken and IQN-ILS alike to the same motion (1e-4 of its size: the tolerance 1e-5 on
    each step), and IQN-ILS needs fewer iterations per step than Aitken, Aitken fewer than constant
    relaxation (measured 4.5, 6.7, 90)."""
    model = spar_model(density=200.0)
    with pytest.raises(CouplingError):
        _march(FlappingSparWing(model), "loose", 40)
    counts, motions = {}, {}
    for name in ("constant", "aitken", "iqn-ils"):
        motion, iterations = _march(FlappingSparWing(model), "strong", 25, make_acceleration(name, 0.1),
                                    tolerance=1e-5)
        counts[name] = float(np.mean(iterations))
        motions[name] = motion
    assert counts["iqn-ils"] < counts["aitken"] < counts["constant"], counts
    scale = np.abs(motions["iqn-ils"]).max()
    for name in ("constant", "aitken"):
        np.testing.assert_allclose(motions[name], motions["iqn-ils"], rtol=0, atol=1e-4 * scale)


def test_the_apparent_mass_in_the_structures_step_keeps_the_motion_and_speeds_the_fixed_point():
    """The same light spar with the lattice's apparent mass in the structure's step and its load at the iterate on
    the other side (coupling.beam, cfd.apparent_mass): the coupled motion is the one without it (1e-4 of its size,
    the tolerance 1e-5 on each step: the two cancel at the solution), and the plain fixed point (no relaxation)
    takes fewer iterations per step (measured: 5.9 against 10.3; IQN-ILS 4.75 and 4.5 on this wing: the flexible
    bird wing's counts are in tests/fsi/test_fsi_runs.py). The loose and periodic schemes, which have no iterate,
    are refused."""
    model = spar_model(density=200.0)
    reference, alone = _march(FlappingSparWing(model), "strong", 25, make_acceleration("none", 1.0), tolerance=1e-5)
    motion, iterations = _march(FlappingSparWing(model, added_mass=True), "strong", 25, make_acceleration("none", 1.0),
                                tolerance=1e-5)
    np.testing.assert_allclose(motion, reference, rtol=0, atol=1e-4 * np.abs(reference).max())
    assert np.mean(iterations) < 0.7 * np.mean(alone), (np.mean(iterations), np.mean(alone))
    wing = FlappingSparWing(model, added_mass=True)
    with pytest.raises(ValueError, match="iterate"):  # refused before any step
        CoupledMarch(wing.fluid, wing.structure, "loose", None, 1e-5, 10)
    with pytest.raises(ValueError, match="iterate"):
        periodic_scheme(wing.fluid, wing.structure, wing.steps_per_cycle, make_acceleration("iqn-ils", 0.5), 1e-3, 5,
                        lambda step, loads: (0.0,), PeriodicityTest(1e-3, groups=None), 1.0)
    with pytest.raises(ValueError, match="iterate"):  # and a structure stepped without one
        wing.structure.snapshot()
        wing.structure.advance(np.zeros((wing.lattice.shape[0] * wing.lattice.shape[1], 3)))


def test_the_fluids_apparent_mass_is_the_lattices_own_in_the_wing_frame():
    """FlappingWing.apparent_mass poses the lattice at t, computes M_a in the solver's axes and turns it into the
    wing frame, M_w = R^T M_b R per vertex pair: for a lone wing (no image, no other surface) a flap-and-pitch
    rotation must leave it the unrotated lattice's own, to round-off (the transposed turn is 74 % off)."""
    from cfd.apparent_mass import apparent_mass
    from cfd.uvlm import UVLMOptions, UVLMSolver
    from coupling.fluid import FlappingWing

    wing = FlappingSparWing(spar_model())
    c, s = np.cos(0.6), np.sin(0.6)
    R = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]) @ np.array([[np.cos(0.2), 0.0, np.sin(0.2)],
                                                                         [0.0, 1.0, 0.0],
                                                                         [-np.sin(0.2), 0.0, np.cos(0.2)]])
    origin = np.array([0.01, 0.03, -0.02])
    options = UVLMOptions(freestream=np.zeros(3), density=1.2, core_radius=1e-3, wake="prescribed", shed_fraction=0.25,
                          far_field_theta=0.0, symmetry=False)
    fluid = FlappingWing(UVLMSolver([(3, 6)], options), wing.lattice, wing.dt, lambda t: R,
                         lambda t, d, r: (origin + (wing.lattice + d) @ R.T, r @ R.T), lambda x, v: ([x], [v]))
    np.testing.assert_allclose(fluid.apparent_mass(), apparent_mass([wing.lattice], 1.2, False), rtol=0.0,
                               atol=1e-12 * np.abs(apparent_mass([wing.lattice], 1.2, False)).max())


def test_the_beam_structure_keeps_its_loads_and_predicts_from_its_snapshot():
    """BeamStructure keeps a copy of the interface loads it advanced under (its nodal loads are formed later, when
    asked for: a caller reusing its buffer must not change them), and its prediction starts from the step's
    snapshot whatever trial state it is in (the same bits as right after the snapshot)."""
    wing = FlappingSparWing(spar_model())
    structure = wing.structure
    loads = np.zeros((wing.lattice.shape[0] * wing.lattice.shape[1], 3))
    loads[:, 2] = 1e-3
    for _ in range(4):  # three accepted steps: the prediction extrapolates their loads
        structure.snapshot()
        structure.advance(loads)
    structure.snapshot()
    first = structure.predict()
    buffer = loads.copy()
    structure.advance(buffer)
    expected = structure.transfer.loads(loads)
    buffer[:] = 5.0  # the caller reuses its array before the nodal loads are first asked for
    free = np.setdiff1d(np.arange(expected.shape[0]), structure.integrator.model.clamped)
    np.testing.assert_array_equal(structure.last_loads[free], expected[free])
    np.testing.assert_array_equal(structure.predict(), first)  # from the snapshot, not from the trial step


def test_the_beam_structures_nodal_loads_carry_the_whole_aerodynamic_load():
    """The root chord's points are fixed (coupling.transfer: not transferred, their loads reacted at the hinge);
    the recorded nodal loads put them on the clamped root node, so the nodal loads' total force and moment about any
    point are the interface loads' to round-off (a review found the root chord's 3.6 % of the spar's lift missing)."""
    wing = FlappingSparWing(spar_model())
    structure = wing.structure
    points = structure.transfer.points
    assert structure.transfer.fixed.any()
    rng = np.random.default_rng(3)
    loads = rng.normal(size=points.shape)
    structure.snapshot()
    structure.advance(loads)
    nodal, nodes = structure.last_loads, structure.integrator.model.nodes
    reference = np.array([0.03, -0.1, 0.02])
    np.testing.assert_allclose(nodal[:, :3].sum(axis=0), loads.sum(axis=0), rtol=0.0, atol=1e-12)
    moment = nodal[:, 3:].sum(axis=0) + np.cross(nodes - reference, nodal[:, :3]).sum(axis=0)
    np.testing.assert_allclose(moment, np.cross(points - reference, loads).sum(axis=0), rtol=0.0, atol=1e-12)


def test_a_periodic_structures_prediction_corrects_its_extrapolation_by_the_last_cycles_error():
    """With a frame motion of period N steps (Newmark's period_steps), the prediction from the third cycle on adds
    to the extrapolated loads the error the extrapolation made at the same phase one cycle earlier
    (coupling/beam.py): under loads that repeat every N steps it is then the structure's step under the step's
    own loads, to round-off. Before that, the quadratic extrapolation of these (not polynomial) loads is not."""
    wing = FlappingSparWing(spar_model())
    n = wing.steps_per_cycle
    integrator = Newmark.for_model(wing.model, wing.dt, damping=wing.damping_matrix, motion=wing.frame,
                                   period_steps=n)
    structure = BeamStructure(integrator, wing.transfer)
    points = wing.lattice.reshape(-1, 3)

    def loads(k):  # repeat every n steps, spanwise growing, not a polynomial in k
        f = np.zeros_like(points)
        f[:, 2] = 1e-3 * points[:, 1] / SPAN * (1.0 + np.sin(2 * np.pi * k / n) ** 3)
        f[:, 0] = 2e-4 * np.cos(4 * np.pi * k / n)
        return f

    misses = {}
    for k in range(1, 3 * n + 6):
        structure.snapshot()
        predicted = structure.predict()
        exact = structure.advance(loads(k))
        misses[k] = np.abs(predicted - exact).max() / np.abs(exact).max()
    assert min(misses[k] for k in range(5, 2 * n)) > 1e-6  # the plain extrapolation is inexact
    assert max(misses[k] for k in range(2 * n + 5, 3 * n + 6)) < 1e-10


def _exact_images(structure):
    it = structure.integrator
    return [structure.transfer.displacements(it.model.expand(q)) for q in (it.u, it.v, it.a)]


def test_the_beam_structures_carried_interface_images_are_its_nodal_states():
    """BeamStructure carries the interface images (x, x', x'') from step to step by Newmark's relations, one
    matrix-vector product a step (coupling/beam.py): they are the transfer's images of the integrator's nodal state to
    round-off over a long strong-scheme-like march (snapshot, predict, repeated trial steps from the restored snapshot),
    formed again every EXACT_IMAGES_STEPS steps (carried, their error grows with the steps: a review measured 1.2e-11
    of the deflection after 8,000); a state the integrator takes without the structure (set from outside, its own
    restore or step) makes them from the nodal state again; and a caller cannot change them in place."""
    wing = FlappingSparWing(spar_model())
    structure, it = wing.structure, wing.integrator
    rng = np.random.default_rng(5)
    points = wing.lattice.reshape(-1, 3)
    errors, scales = [], []  # |image - exact| and |exact| of x and x' per step
    for k in range(1, 301):
        saved = structure.snapshot()
        structure.predict()
        for _ in range(2):
            structure.restore(saved)
            loads = np.zeros_like(points)
            loads[:, 2] = 2e-3 * np.sin(2 * np.pi * k / 20) + 1e-4 * rng.normal(size=len(points))
            x = structure.advance(loads)
        exact = _exact_images(structure)
        x_now, v_now = structure.interface()
        errors.append([np.abs(x - exact[0]).max(), np.abs(v_now - exact[1]).max()])
        scales.append([np.abs(exact[0]).max(), np.abs(exact[1]).max()])
        assert x_now is x
    # against the run's largest deflection and velocity (a deflection passing through zero has no relative error):
    # the relations' sums round off over a 40-step chain (measured 2.9e-13 in x, 3.9e-14 in x')
    assert np.all(np.max(errors, axis=0) < 1e-12 * np.max(scales, axis=0))
    with pytest.raises(ValueError):
        x[0, 0] = 1.0  # read-only: the structure's own state
    state = it.snapshot()
    it.u = it.u * 2.0  # from outside the structure
    np.testing.assert_allclose(structure.interface()[0], _exact_images(structure)[0], rtol=1e-13, atol=1e-18)
    it.restore(state)
    np.testing.assert_allclose(structure.interface()[0], _exact_images(structure)[0], rtol=1e-13, atol=1e-18)
    it.step_free(np.zeros(it.n))
    np.testing.assert_allclose(structure.interface()[1], _exact_images(structure)[1], rtol=1e-13, atol=1e-18)
