"""Coupled runs of a case (fsi/fsi_runs.py): the limits and balances an aeroelastic solver must satisfy."""

import pickle
import re

import numpy as np
import pytest

from casedata import spar_wing_case
from fsi.aero_runs import run_aero
from fsi.builders import build_beam_model, case_skeleton, wing_kinematics, wing_lattice
from fsi.case import parse_case
from fsi.errors import UserError
from fsi.fsi_runs import CouplingFailed, run_fsi
from structure.frame import PrescribedFrame, frame_operators

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def _fsi(**kw):
    case = parse_case(spar_wing_case(**kw))
    lattice = wing_lattice(case)
    return case, run_fsi(case, case_skeleton(case, lattice), lattice=lattice)


def _amplitude(forces):
    return 0.5 * np.ptp(forces, axis=0)


def test_the_three_schemes_agree_on_the_periodic_solution():
    """loose, strong (IQN-ILS) and periodic (IQN-ILS) reach the same periodic state of the heavy spar wing: the
    last cycle's forces within 1 % of the force amplitude (the issue's bound; measured: loose 0.72 %, its
    one-step load lag at 20 steps per cycle), and the same tip deflection within 3 % (loose 2.4 %). The periodic
    scheme has no lag: its forces within 2e-3 of the amplitude and its nodal displacements within 3e-3 of their
    largest (measured 1.2e-3 and 1.0e-3 on X and Z, 1.0e-3 on the displacements: the strong run's own vibration
    left after 5 cycles, and the 0.8 % by which Newmark's velocity of the strong run exceeds the time derivative the
    periodic scheme flies (coupling.periodic.periodic_derivative; 4.3e-4 and 8.0e-4 with the structure's velocity,
    before 2026-12-24); a review put the periodic scheme's loads one step late and measured 6.0e-3 on X and
    6.8e-3 on the displacements, which the 1 % bound let through)."""
    runs = {s: _fsi(scheme=s)[1] for s in ("loose", "strong", "periodic")}
    ref = runs["strong"]
    amp = _amplitude(ref.forces)
    u_ref = np.asarray(ref.nodal_displacement)
    for s, r in runs.items():
        assert r.periodic, s
        for k in (0, 2):
            assert np.abs(r.forces[:, k] - ref.forces[:, k]).max() < 0.01 * amp[k], (s, k)
        assert r.tip_deflection_amplitude == pytest.approx(ref.tip_deflection_amplitude, rel=0.03)
    periodic = runs["periodic"]
    for k in (0, 2):
        assert np.abs(periodic.forces[:, k] - ref.forces[:, k]).max() < 2e-3 * amp[k], k
    assert np.abs(np.asarray(periodic.nodal_displacement) - u_ref).max() < 3e-3 * np.abs(u_ref).max()
    assert ref.tip_deflection_amplitude > 1e-3  # the wing does deflect (3.4 mm at the tip)
    assert runs["periodic"].iterations.kind == "cycle" and ref.iterations.kind == "step"
    # the periodic scheme's coupling iterations are its cycle iterations (not the structure's cycles)
    periodic = runs["periodic"]
    assert periodic.coupling_iterations == len(periodic.iterations.windows) == periodic.cycles
    assert min(periodic.iterations.structure_cycles) >= 2


def test_the_bird_wings_strong_coupling_with_the_apparent_mass():
    """The bundled flexible bird wing (its skeleton and skin as heavy as the air its apparent mass carries in heave:
    2.54 g and 2.48 g), two cycles: with [coupling] added_mass = "apparent" (the default; coupling.beam) the plain
    fixed point, which diverges in the first step without it, converges, IQN-ILS takes fewer sub-iterations per step
    (measured: 2.63 against 3.13 over these two cycles, 2.44 against 2.94 over the case's three; the plain fixed
    point 3.24), and the cycle means are the same within the
    coupling tolerance's reach: the case's 1e-3 on each step's deflection moves them by a few 1e-3 (measured over
    two cycles: lift 0.6443 (plain) and 0.6474 against 0.6472 N, thrust -0.0736 and -0.0732 against -0.0733 N;
    asserted within 1 % and 2 mN)."""
    import tomllib

    from casedata import CASES

    def run(added_mass, acceleration):
        data = tomllib.loads((CASES / "flexible-bird-wing.toml").read_text())
        data["coupling"].update(added_mass=added_mass, acceleration=acceleration, relaxation=0.5 if acceleration ==
                                "iqn-ils" else 1.0)
        data["aero"].update(max_cycles=2)
        case = parse_case(data, CASES / "flexible-bird-wing.toml")
        lattice = wing_lattice(case)
        return run_fsi(case, case_skeleton(case, lattice), lattice=lattice)

    with pytest.raises(CouplingFailed, match="step 1"):
        run("none", "none")
    plain = run("apparent", "none")
    with_mass, alone = run("apparent", "iqn-ils"), run("none", "iqn-ils")
    assert with_mass.iterations.mean_iterations() < 0.92 * alone.iterations.mean_iterations()
    for r in (plain, with_mass):
        assert r.lift == pytest.approx(alone.lift, rel=1e-2) and r.thrust == pytest.approx(alone.thrust, abs=2e-3)


def test_a_stiff_wing_gives_the_rigid_forces():
    """A wing 1e4 times stiffer deflects 1e4 times less: its coupled forces are the rigid wing's (run_aero on
    the same case) within 0.1 % of the force amplitude (measured: 3.2e-4 at worst over the cycle, 5e-6 on
    the cycle means; a hundred times stiffer again, 4.8e-6: the difference is the stiff wing's own deflection),
    and its tip deflection is below 1e-4 of the flexible wing's plus round-off."""
    case, stiff = _fsi(E=1.2e15)
    rigid = run_aero(case, wing_vertices=wing_lattice(case))
    amp = _amplitude(rigid.forces)
    assert stiff.cycles == rigid.cycles
    for k in (0, 2):
        assert np.abs(stiff.forces[:, k] - rigid.forces[:, k]).max() < 1e-3 * amp[k]
        assert abs(stiff.mean["XYZ"[k]] - rigid.mean["XYZ"[k]]) < 1e-3 * amp[k]
    _, soft = _fsi()
    assert stiff.tip_deflection_amplitude < 2e-4 * soft.tip_deflection_amplitude


def test_the_periodic_scheme_converges_on_a_stiff_bird_wing():
    """The bundled flexible bird wing 1000 times stiffer (E and G of every rod; first mode 870 Hz, omega dt = 14 at
    its 40 steps per cycle) with the periodic scheme: the fluid flies each deformation history with its own time
    derivative (coupling.periodic.periodic_derivative), so the stiff modes the step does not resolve, whose
    oscillation Newmark's average acceleration leaves undamped in the structure's velocity, do not enter it. A
    user's trial found the iteration, then on the displacement and that velocity, not converged in 30 cycle
    iterations (deformation change 1.0-1.2 for 6, then 1e-3 to 5e-3); now 8 (measured, residuals falling 1, 0.51,
    0.16, 0.072, 0.031, 0.017, 0.010, 3.2e-4), asserted within 12; the cycle means are the rigid wing's within 2e-3
    of the force amplitude (measured 3.2e-4 on X, 2.1e-4 on Z: the stiff wing's own deflection)."""
    import tomllib

    from casedata import CASES

    data = tomllib.loads((CASES / "flexible-bird-wing.toml").read_text())
    for rod in data["structure"]["rods"]:
        rod["material"].update(E=1000.0 * rod["material"]["E"], G=1000.0 * rod["material"]["G"])
    data["coupling"].update(scheme="periodic", max_iterations=12)
    case = parse_case(data, CASES / "flexible-bird-wing.toml")
    lattice = wing_lattice(case)
    run = run_fsi(case, case_skeleton(case, lattice), lattice=lattice)
    assert run.periodic and run.iterations.kind == "cycle" and run.cycles <= 12
    residuals = run.iterations.residuals
    assert residuals[-1] <= case.coupling.tolerance and residuals[2] < 0.5 * residuals[1]
    rigid = run_aero(case, wing_vertices=lattice)
    amp = _amplitude(rigid.forces)
    for k in (0, 2):
        assert abs(run.mean["XYZ"[k]] - rigid.mean["XYZ"[k]]) < 2e-3 * amp[k]


def test_periodic_energy_balance():
    """In the periodic state the work of the aerodynamic loads on the elastic motion plus the work of the
    flapping frame's inertial terms (the loads -M a_frame and the time-varying centrifugal, Euler, Coriolis and
    geometric terms) equals the structural damping's dissipation over a cycle: the trapezoidal sums of
    v . f, the discrete energy identity of Newmark's average acceleration, within 1e-3 of the dissipation (the
    issue asks 2 %); the aerodynamic work is a large part of it (the check is not frame work against damping
    alone). The run makes 12 cycles: one called periodic on its load means (5 cycles) still vibrates by 1e-3 of
    its deflection, which leaves 1 % in this balance (a review: -2.4e-4 after 12 cycles; loads one step late
    give -33 %)."""
    case, r = _fsi(periodic_tolerance=1e-12)  # never periodic: the case's 12 cycles
    assert r.cycles == 12
    model = r.model
    dt = r.t[1] - r.t[0]
    a, b = r.damping
    C = a * model.M_free + b * model.K_free
    kin = wing_kinematics(case)
    g = case.flight.gravity
    alpha = r.angle_of_attack
    frame = PrescribedFrame(kin.pose, gravity=(-g * np.sin(alpha), 0.0, g * np.cos(alpha)))
    ops = frame_operators(model)
    n = len(r.t)
    v = np.array([model.restrict(x) for x in r.nodal_velocity])
    u = np.array([model.restrict(x) for x in r.nodal_displacement])
    f_aero = np.array([model.restrict(x) for x in r.nodal_loads])
    f_frame = []
    for k in range(n):
        state = frame(r.t[k])
        dK, dC = ops.step_data(state)
        f_frame.append(ops.load(state) - ops.pattern.matrix(dK) @ u[k] - ops.pattern.matrix(dC) @ v[k])
    f_frame = np.array(f_frame)

    def cycle_work(force, velocity):  # trapezoid over the cycle's n intervals (periodic: wraps around)
        nxt = np.roll(np.arange(n), -1)
        return dt * np.sum(0.25 * (velocity + velocity[nxt]) * (force + force[nxt]))

    w_aero = cycle_work(f_aero, v)
    w_frame = cycle_work(f_frame, v)
    w_damp = cycle_work(v @ C.T, v)
    assert w_damp > 0
    assert abs(w_aero + w_frame - w_damp) < 1e-3 * w_damp, (w_aero, w_frame, w_damp)
    assert abs(w_aero) > 0.1 * w_damp
    # the run's own balance (structure.energy, the fsi summary's energy_per_cycle) is these sums
    np.testing.assert_allclose([r.energy["external"], r.energy["frame"], r.energy["damping"]],
                               [w_aero, w_frame, w_damp], rtol=1e-9)
    assert abs(r.energy["imbalance"]) < 1e-3


def test_a_diverging_coupling_stops_with_a_message():
    """The loose scheme on a light spar (the added-mass instability) ends with CouplingFailed (exit 1) naming
    the step and a remedy, and the iteration log up to there."""
    case = parse_case(spar_wing_case(scheme="loose", diameter=2e-3, density=200.0))
    lattice = wing_lattice(case)
    with pytest.raises(CouplingFailed) as error:
        run_fsi(case, case_skeleton(case, lattice), lattice=lattice)
    message = str(error.value)
    assert "step" in message and ("strong" in message or "core" in message)
    assert "small-rotation" not in message  # a runaway of the explicit scheme, not the geometry's (below)
    assert error.value.exit_status == 1
    log = error.value.iterations
    assert len(log.windows) > 1
    # the failing step is the log's last window; the error survives pickling (parallel trim and derivatives)
    assert f"step {log.windows[-1]}" in message
    copy = pickle.loads(pickle.dumps(error.value))
    assert type(copy) is CouplingFailed and str(copy) == message and copy.iterations.windows == log.windows


def test_a_coupling_that_fails_beyond_the_linear_range_says_so():
    """The bundled flexible bird wing at 20 m/s: its strong coupling fails in the first cycle after the accepted steps
    had turned the tip batten by far more than a linear beam's rotations and creased the lattice (measured
    2026-12-25 with one BLAS thread, as the stages run and this test does: diverging at step 37 after 190 degrees,
    neighbouring panels 142 degrees apart; with the default BLAS threads a review found it failing at step 27 after
    141 and 123 degrees: the summation order moves a borderline step). The message says so after the coupling's own
    remedy, with the remedy that applies: stiffer rods."""
    import tomllib

    from casedata import CASES
    from fsi.executor import single_blas_thread

    data = tomllib.loads((CASES / "flexible-bird-wing.toml").read_text())
    data["flight"]["velocity"] = 20.0
    case = parse_case(data, CASES / "flexible-bird-wing.toml")
    lattice = wing_lattice(case)
    limiter = single_blas_thread()
    try:
        with pytest.raises(CouplingFailed, match="strong coupling") as error:
            run_fsi(case, case_skeleton(case, lattice), lattice=lattice)
    finally:
        limiter.restore_original_limits()
    message = str(error.value)
    assert "beyond the linear beam's small-rotation range" in message and "stiffen the rods" in message
    turned = float(re.search(r"turned by up to ([0-9.e+]+) deg", message).group(1))
    crease = float(re.search(r"neighbouring panels up to ([0-9.e+]+) deg apart", message).group(1))
    assert 15.0 < turned <= 360.0 and 0.0 < crease <= 180.0


def test_the_failure_note_names_the_geometry_only_where_it_applies():
    """fsi.fsi_runs.failure_note on prepared histories of a three-node rod under a flat 2 x 2 lattice whose last
    chordwise row is folded up by 40 degrees: a strong coupling's failure after accepted steps turned by 40 degrees
    gets the note, with the rotation, its node and the crease; none for 10 degrees (the linear range), 400 (a run
    that turned round), non-finite steps, no kept steps, a run that grew without bound (_Runaway) or the loose
    scheme."""
    from types import SimpleNamespace

    from coupling.interfaces import CouplingError
    from fsi.fsi_runs import _Runaway, failure_note

    model = SimpleNamespace(nodes=np.array([[0.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.2, 0.0]]),
                            elements=np.array([[0, 1], [1, 2]]))
    lattice = np.zeros((3, 3, 3))
    lattice[..., 0], lattice[..., 1] = -0.05 * np.arange(3)[:, None], 0.1 * np.arange(3)[None, :]
    fold = np.zeros_like(lattice)
    a = np.radians(40.0)
    fold[2, :, 0], fold[2, :, 2] = 0.05 * (1.0 - np.cos(a)), -0.05 * np.sin(a)  # row 2 turned about row 1

    def history(degrees, steps=3):
        u = np.zeros((3, 6))
        u[2, 4] = np.radians(degrees)  # the tip node's twist about the rod (y)
        return SimpleNamespace(entries=[(u, u, u, fold)] * steps)

    note = failure_note(CouplingError("the strong coupling did not converge"), "strong", lattice, history(40.0), model)
    assert "turned by up to 40 deg (node 2)" in note and "neighbouring panels up to 40 deg apart" in note
    assert "last 3 accepted steps" in note and "stiffen the rods" in note
    error = CouplingError("x")
    assert failure_note(error, "strong", lattice, history(10.0), model) == ""
    assert failure_note(error, "strong", lattice, history(400.0), model) == ""
    assert failure_note(error, "strong", lattice, history(float("nan")), model) == ""
    assert failure_note(error, "strong", lattice, history(40.0, steps=0), model) == ""
    assert failure_note(_Runaway("grew"), "strong", lattice, history(40.0), model) == ""
    assert failure_note(error, "loose", lattice, history(40.0), model) == ""


def test_a_failed_strong_step_is_logged_with_its_iterations():
    """A strong step that does not converge in max_iterations is the log's last window, with those iterations."""
    case = parse_case(spar_wing_case(acceleration="constant", relaxation=0.05, max_iterations=3))
    lattice = wing_lattice(case)
    with pytest.raises(CouplingFailed, match="did not converge at step 1") as error:
        run_fsi(case, case_skeleton(case, lattice), lattice=lattice)
    log = error.value.iterations
    assert log.windows == [0, 1] and log.iterations[-1] == 3 and log.residuals[-1] > 1e-5
    assert "max_iterations" in str(error.value)


def test_an_unconverged_periodic_scheme_says_what_its_trend_asks_for():
    """The periodic scheme that runs out of cycle iterations reads the trend of its last deformation changes: falling
    (more iterations, about how many), stalled (the loads' own scatter: a user's trial's stiff wing sat at 7e-4 for
    13 iterations with a free wake and was told a light wing needed the strong scheme) or growing (a light wing)."""
    from coupling.periodic import _unconverged_remedy

    with pytest.raises(CouplingFailed, match="did not converge in 3 cycle iterations") as error:
        _fsi(scheme="periodic", tolerance=1e-5, max_iterations=3)
    assert "per iteration: raise coupling.max_iterations (about" in str(error.value)
    assert "more)" in _unconverged_remedy([1e-2, 1e-3, 1e-4], 1e-6)  # a factor 0.1: about 2 more
    assert "about 2 more" in _unconverged_remedy([1e-2, 1e-3, 1e-4], 1e-6)
    assert "no longer fall" in _unconverged_remedy([7.2e-4, 6.9e-4, 7.4e-4, 7.0e-4], 1e-4)
    assert "grow: a light wing" in _unconverged_remedy([1e-3, 3e-3, 9e-3], 1e-4)
    # changes near 1 that do not fall are no scatter floor (a user's trial was told to loosen a tolerance that cannot
    # exceed 1), and a slow steady fall is a fall (Aitken's 0.018 to 0.014 by 0.935: IQN-ILS converged in 11)
    from coupling.acceleration import IQNILS, Aitken

    stalled = _unconverged_remedy([1.1, 1.3, 1.2, 1.25], 1e-3)
    assert "stay far from zero" in stalled and "loosen" not in stalled and "iqn-ils" in stalled
    slow = _unconverged_remedy([0.018, 0.0168, 0.0157, 0.0147], 1e-3, Aitken(0.5))
    assert "fall by 0.93 per iteration" in slow and "acceleration = \"iqn-ils\"" in slow
    assert "iqn-ils" not in _unconverged_remedy([0.018, 0.0168, 0.0157, 0.0147], 1e-3, IQNILS(0.5))


def test_a_failed_plain_fixed_point_says_it_takes_no_relaxation():
    """acceleration = "none" is the plain fixed point: its failure message no longer suggests a smaller relaxation,
    which it does not use (a user's trial lowered it to no effect), and with the air's apparent mass left out of the
    structure's steps it names that too; the relaxed scheme's message keeps suggesting the relaxation."""
    data = spar_wing_case(acceleration="none", max_iterations=2, density=1600.0)
    data["coupling"]["added_mass"] = "none"
    case = parse_case(data)
    lattice = wing_lattice(case)
    with pytest.raises(CouplingFailed, match="at step 1") as error:
        run_fsi(case, case_skeleton(case, lattice), lattice=lattice)
    message = str(error.value)
    assert "takes no coupling.relaxation" in message and "smaller coupling.relaxation" not in message
    assert 'coupling.added_mass = "apparent"' in message
    data["coupling"].update(acceleration="constant", relaxation=0.5)
    case = parse_case(data)
    with pytest.raises(CouplingFailed, match="at step 1") as error:
        run_fsi(case, case_skeleton(case, lattice), lattice=lattice)
    assert "smaller coupling.relaxation" in str(error.value) and "takes no" not in str(error.value)


def test_a_rod_not_joined_to_the_root_is_refused():
    """A rod that no chain of elements joins to the clamped root floats free: refused (exit 2) naming it."""
    data = spar_wing_case()
    rod = dict(data["structure"]["rods"][0], name="floating", points=[[-0.03, 0.05, 0.0], [-0.03, 0.12, 0.0]])
    data["structure"]["rods"].append(rod)
    case = parse_case(data)
    with pytest.raises(UserError, match=r"structure.rods\[1\] \('floating'\): not connected") as error:
        build_beam_model(case, case_skeleton(case, wing_lattice(case)))
    assert error.value.exit_status == 2


def test_lattice_points_beyond_the_rbf_support_are_refused():
    """A Wendland radius shorter than the distance from a lattice station to the spar's nearest node (measured along
    the collinear spar: coupling.rbf) would leave lattice points that do not follow the deformation: refused (exit
    2) naming coupling.rbf_radius (stations 25 mm apart, nodes 18.75 mm: 6.25 mm from the nearest node)."""
    data = spar_wing_case()
    data["coupling"].update(rbf_kernel="wendland-c2", rbf_radius=0.005)
    case = parse_case(data)
    lattice = wing_lattice(case)
    with pytest.raises(UserError, match="coupling.rbf_radius = 0.005 m: .* lattice points") as error:
        run_fsi(case, case_skeleton(case, lattice), lattice=lattice)
    assert "largest such distance, 0.00625 m here" in str(error.value)  # the radius that would do (a user's trial)


def test_gravity_on_the_wing_follows_the_attitude_not_the_incidence(monkeypatch):
    """The derivatives' w-series changes the angle of attack at the trim attitude: gravity in body axes,
    g (-sin theta, 0, cos theta), stays at the attitude theta (FlightJob.attitude through run_fsi), and without an
    attitude it is level flight's, theta = alpha. A rigid job carries no attitude (its aerodynamics has no
    gravity): its fingerprint, the job store's key, is that of a job without one."""
    import fsi.fsi_runs as fsi_runs
    from fsi.jobs import FlightJob, run_job

    seen = []

    class Stop(Exception):
        pass

    def frame(pose, gravity=None, body_accel=None):
        seen.append(np.array(gravity))
        raise Stop

    monkeypatch.setattr(fsi_runs, "PrescribedFrame", frame)
    case = parse_case(spar_wing_case())
    lattice = wing_lattice(case)
    skeleton = case_skeleton(case, lattice)
    g = case.flight.gravity
    alpha, theta = np.radians(6.0), np.radians(4.0)
    for attitude, expected in ((theta, theta), (None, alpha)):
        with pytest.raises(Stop):
            run_job(FlightJob(case, 5.0, alpha, 0.0, lattice, skeleton, attitude=attitude))
        np.testing.assert_allclose(seen[-1], [-g * np.sin(expected), 0.0, g * np.cos(expected)], rtol=1e-15)
    flexible = FlightJob(case, 5.0, alpha, 0.0, lattice, skeleton, attitude=theta).fingerprint()
    assert flexible != FlightJob(case, 5.0, alpha, 0.0, lattice, skeleton).fingerprint()
    rigid = parse_case({**spar_wing_case(), "structure": {"model": "rigid"}})
    assert FlightJob(rigid, 5.0, alpha, attitude=theta).fingerprint() == FlightJob(rigid, 5.0, alpha).fingerprint()


def test_a_pitch_rate_run_flies_the_skeleton_in_the_steady_pull_up():
    """The q-series on a flexible wing (run_fsi with pitch_rate): the skeleton's frame turns with the body at q about
    the CG, which flies at the run's speed, so the frame's angular velocity gains q about the body's y axis and the
    CG accelerates by q x V, a pull-up (upwards, -z, by q U cos alpha: 7 m/s^2 here); without a pitch rate neither
    (fsi_runs.skeleton_frame against the flapping pose itself, gravity held)."""
    from fsi.aero_runs import AeroSetup
    from fsi.fsi_runs import skeleton_frame

    case = parse_case(spar_wing_case())
    q, alpha = 0.7, np.radians(4.0)
    setup = AeroSetup.from_case(case, velocity=10.0, angle_of_attack=alpha, pitch_rate=q)
    frame, still = skeleton_frame(setup, 9.81, alpha), skeleton_frame(AeroSetup.from_case(
        case, velocity=10.0, angle_of_attack=alpha), 9.81, alpha)
    cg = setup.moment_reference
    for t in (0.0, 0.013, 0.031):
        pose = setup.kinematics.pose(t)
        R = pose.rotation
        turned, plain = frame(t), still(t)
        np.testing.assert_allclose(R @ (turned.omega - plain.omega), [0.0, q, 0.0], rtol=0, atol=1e-12)
        E, c = turned.field()
        E0, c0 = plain.field()
        x_cg = R.T @ (cg - pose.origin)  # the CG in wing components
        pull_up = R @ ((E - E0) @ x_cg + c - c0)  # the CG's added acceleration, body axes
        np.testing.assert_allclose(pull_up, q * 10.0 * np.array([np.sin(alpha), 0.0, -np.cos(alpha)]), rtol=0,
                                   atol=1e-9)


def test_the_rayleigh_warning_names_a_mode_among_those_it_counts():
    """Rayleigh damping fitted at a round spar's two bending planes (one frequency) damps the higher modes far more:
    the warning names the worst of the first max(pair) + 6 modes, also when its caller (the modes stage) solved for
    more (a trial read "mode 10 of the first 8"; on the spar alone 12 of 8 before)."""
    import tomllib

    from casedata import CASES
    from fsi.fsi_runs import rayleigh_warning
    from structure.modal import solve_modes

    data = tomllib.loads((CASES / "flexible-bird-wing.toml").read_text())
    data["structure"]["rods"] = data["structure"]["rods"][:1]  # the leading-edge spar alone: a round rod
    data["structure"]["skin_areal_density"] = 0.0
    case = parse_case(data, CASES / "flexible-bird-wing.toml")
    model = build_beam_model(case, case_skeleton(case, wing_lattice(case)))
    for omega in (None, solve_modes(model.K_free, model.M_free, 12).omega):
        warning = rayleigh_warning(model, case.structure, omega)
        assert "share a frequency" in warning and "(mode 8 of the first 8: 0.342)" in warning, warning
