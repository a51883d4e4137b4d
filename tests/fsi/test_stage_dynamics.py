"""The `dynamics` stage: case -> multi-body and single-body trajectories, plots, summary."""

import shutil
import tomllib
import numpy as np
import pytest

from casedata import CASES
from fsi.case import load_case, parse_case
from fsi.errors import UserError
from fsi.pipeline import run_pipeline



def _short_case(tmp_path, name="multibody-forward-flight.toml", **dyn):
    """The bundled case, shortened to 3 flap cycles, copied with its data next to tmp files."""
    data = tomllib.loads((CASES / name).read_text(encoding="utf-8"))
    data["dynamics"].update({"duration": 0.3, **dyn})
    shutil.copytree(CASES / "data", tmp_path / "data", dirs_exist_ok=True)
    return parse_case(data, tmp_path / "case.toml")


@pytest.mark.parametrize("name", ["multibody-forward-flight.toml", "multibody-forward-flight-quasi-steady.toml"])
def test_bundled_cases_validate(name):
    case = load_case(CASES / name)
    assert case.dynamics is not None
    assert case.dynamics.body_mass + 2 * case.dynamics.wing_mass == pytest.approx(case.vehicle.mass, rel=1e-12)
    # [vehicle] describes the same vehicle as [dynamics]' tensors, lumped (a user's trial found the "composite Iyy"
    # 12 % above the tensors' 4.11e-4 kg m^2): the pitch inertia to its 3 digits, the CG to 0.1 mm
    from fsi.stages.dynamics import build_model
    from stability.multibody import composite_body

    model, _ = build_model(case)
    lumped = composite_body(model)
    assert case.vehicle.pitch_inertia == pytest.approx(lumped.inertia[1, 1], rel=1e-3)
    body_cg = -np.asarray(case.dynamics.hinge) * [1.0, 0.0, 1.0]  # from the wing-root leading edge (the hinge)
    np.testing.assert_allclose(case.vehicle.cg, body_cg + lumped.cg, atol=1e-4)


def test_stage_writes_trajectories_plots_and_summary(tmp_path):
    case = _short_case(tmp_path)
    (outcome,) = run_pipeline(case, tmp_path / "out", stages=["dynamics"], quiet=True)
    folder = outcome.result.dir
    for f in ("trajectory.npz", "rates.png", "position.png", "velocity.png", "summary.json"):
        assert (folder / f).is_file(), f
    tr = np.load(folder / "trajectory.npz")
    n = tr["t"].size
    assert n == 3 * 50 + 1
    for model in ("multibody", "single"):
        for key in ("position", "euler", "velocity", "rates", "quaternion"):
            assert tr[f"{model}_{key}"].shape[0] == n
    np.testing.assert_array_equal(tr["position"], tr["multibody_position"])
    np.testing.assert_array_equal(tr["attitude"], tr["multibody_euler"])  # DESIGN.md §6's name
    assert tr["multibody_flap_torque"].shape == (n, 2)
    # Mirror symmetry below: both wings need the same flap torque, and nothing moves sideways.
    # Exact up to round-off (measured 3e-17 N m, 1e-16 m, 1e-14 rad/s); 1e-9 is the
    # integrator's error scale (rtol 1e-8 of the case), where an asymmetric model error
    # (of the order of the loads, 0.1 N m) would show at once.
    np.testing.assert_allclose(tr["multibody_flap_torque"][:, 0], tr["multibody_flap_torque"][:, 1], rtol=1e-9, atol=1e-12)
    s = outcome.result.summary
    # initial state of the case: 10 m altitude, 10 deg pitch, 8 m/s horizontal
    np.testing.assert_allclose(tr["single_position"][0], [0.0, 0.0, -10.0])
    np.testing.assert_allclose(np.degrees(tr["single_euler"][0]), [0.0, 10.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(tr["single_velocity"][0], [8 * np.cos(np.radians(10)), 0, 8 * np.sin(np.radians(10))])
    assert set(s["final_state"]) == {"multibody", "single"}
    # the wing inertia shows in the rates: not a reference value, a guard that the two models do
    # differ (measured 26.6 deg/s peak pitch-rate difference; 0.1 is far above the integrators' 1e-6)
    assert s["differences"]["max_rates_deg"] > 0.1
    assert s["loads"]["source"] == "table" and s["loads"]["rows"] == 72
    # symmetric vehicle, symmetric loads: no lateral motion in either model
    assert np.abs(tr["multibody_position"][:, 1]).max() < 1e-9
    assert np.abs(tr["multibody_rates"][:, [0, 2]]).max() < 1e-9


def test_trajectory_has_the_system_balances_and_a_tables_hinge_power_is_no_actuator_power(tmp_path):
    """trajectory.npz carries what a run's balances are checked by (a verification trial rebuilt the wings'
    kinematics outside the tool for them): in a vacuum, with gravity alone, the wings flapping, swept and feathering
    and the body rolling and yawing, the system's linear momentum grows by m g t and its CG falls by g t^2 / 2 (free
    fall, whatever the wings do), the angular momentum about the CG stays put in inertial axes while the body turns
    (measured within 2e-13, 1.3e-13 m and 5e-11 of their scales), and the kinetic energy follows the hinges' work and
    gravity's (Simpson's rule on 200 samples per cycle: measured within 3e-7 of the hinges' work's 0.028 J swing; the
    hinge power scaled by 0.99 is 1e-2 off). With the bundled
    table's loads the summary gives no mean hinge power (the table acts on the body: the trial read -0.24 W, the
    quasi-steady loads' +2.5 W)."""
    from scipy.integrate import cumulative_simpson

    case = _short_case(tmp_path, loads="none", rtol=1e-11, atol=1e-13, sweep_deg=20.0, samples_per_cycle=200,
                       initial_rates_deg=[40.0, 0.0, 30.0])
    case.kinematics.pitch_amplitude_deg = 20.0
    case.kinematics.pitch_axis_chord_fraction = 0.25
    (outcome,) = run_pipeline(case, tmp_path / "out", stages=["dynamics"], quiet=True, force=True)
    tr = np.load(outcome.result.dir / "trajectory.npz")
    t, g, m = tr["t"], case.flight.gravity, case.vehicle.mass
    np.testing.assert_allclose(tr["sweep_angle"], np.radians(20.0))
    assert np.ptp(tr["feathering_angle"]) == pytest.approx(np.radians(40.0), rel=1e-3)
    assert np.ptp(np.unwrap(tr["multibody_euler"][:, 0])) > np.radians(5.0)  # the body turns: H's frame shows
    P, H, cg = tr["multibody_momentum"], tr["multibody_angular_momentum"], tr["multibody_system_cg"]
    np.testing.assert_allclose(P - P[0], np.outer(t, [0.0, 0.0, m * g]), rtol=0.0, atol=1e-11 * np.abs(P).max())
    free_fall = cg[0] + np.outer(t, P[0] / m) + np.outer(0.5 * t ** 2, [0.0, 0.0, g])
    np.testing.assert_allclose(cg, free_fall, rtol=0.0, atol=1e-10)
    assert np.linalg.norm(H[0]) > 1e-6
    np.testing.assert_allclose(H, np.broadcast_to(H[0], H.shape), rtol=0.0, atol=1e-9 * np.linalg.norm(H[0]))
    T, power = tr["multibody_kinetic_energy"], tr["multibody_hinge_power"]
    work = cumulative_simpson(power, x=t, initial=0.0)
    gravity_work = m * g * (cg[:, 2] - cg[0, 2])
    assert np.abs(T - T[0] - gravity_work - work).max() < 1e-3 * np.ptp(work)
    assert outcome.result.summary["hinge"]["mean_power_last_cycle"] is not None  # no table: the hinges' own work

    table = _short_case(tmp_path)
    (outcome,) = run_pipeline(table, tmp_path / "table", stages=["dynamics"], quiet=True)
    hinge = outcome.result.summary["hinge"]
    assert hinge["mean_power_last_cycle"] is None and "load table acts on the body" in hinge["mean_power_note"]


def test_stage_massless_wings_make_both_models_agree(tmp_path):
    """With wing_mass = 0 the two models are the same rigid body (issue 5): the stage must report
    (near) zero differences, here with the quasi-steady loads. The models integrate different
    state vectors with the same tolerance (rtol 1e-11): the bound is that tolerance over the
    0.3 s, 2.4 m flight path (about 1e-8 m, 1e-6 deg/s of the 27 deg/s rates); measured
    7e-15 m and 1e-12 deg/s."""
    case = _short_case(tmp_path, "multibody-forward-flight-quasi-steady.toml", wing_mass=0.0,
                       wing_inertia=[0.0, 0.0, 0.0], body_mass=0.13, rtol=1e-11, atol=1e-12)
    (outcome,) = run_pipeline(case, tmp_path / "out", stages=["dynamics"], quiet=True)
    d = outcome.result.summary["differences"]
    assert d["max_position"] < 1e-8
    assert d["max_rates_deg"] < 1e-6


@pytest.mark.parametrize("text, message", [
    ("phase,Fx,Lift\n0,1,2\n0.5,1,2\n0.7,1,2\n", "unknown columns"),
    # a repeated column: the last one was taken silently (a review)
    ("phase_deg,Fz,Fz\n0,-1,5\n120,-2,5\n240,-3,5\n", r"names the column\(s\) \['Fz'\] more than once"),
    # a closed cycle: phase 1 is phase 0 (it read "needs at least 3 distinct phases" with five given)
    ("phase,Fz\n0,-1\n0.25,-2\n0.5,-3\n0.75,-2\n1.0,-1\n", "a whole cycle apart"),
    # the same a cycle apart without rounding to the same phase (the spline's coefficients reached 2.9e32)
    ("phase,Fz\n0.1,-1\n0.4,-2\n0.7,-3\n1.1,-1\n", "a whole cycle apart"),
    ("phase_deg,Fz\n30,-1\n120,-2\n240,-3\n390,-1\n", "a whole cycle apart"),
])
def test_bad_load_table_is_a_user_error(tmp_path, text, message):
    case = _short_case(tmp_path)
    (tmp_path / "data" / "multibody_example_loads.csv").write_text(text)
    with pytest.raises(UserError, match=message):
        run_pipeline(case, tmp_path / "out", stages=["dynamics"], quiet=True)


def test_an_integration_that_grinds_stops_with_a_message(tmp_path, monkeypatch):
    """Every integration has a bound (issue 12: a case ran for 18 minutes without end): past its budget of
    evaluations the stage fails (exit 1) naming the model and why, instead of running on."""
    import fsi.stages.dynamics as stage
    from fsi.errors import StageError

    monkeypatch.setattr(stage, "EVALUATIONS_PER_CYCLE", 50)
    case = _short_case(tmp_path, "multibody-forward-flight-quasi-steady.toml")
    with pytest.raises(StageError, match="integration stopped at .* after .* evaluations"):
        run_pipeline(case, tmp_path / "out", stages=["dynamics"], quiet=True)


@pytest.mark.parametrize("sweep_deg", [0.0, 20.0, -35.0])
def test_the_model_wing_moves_as_the_kinematics_put_it(sweep_deg):
    """The model's wing frame turns about its origin, where the flap axis meets the swept feathering axis
    (fsi.stages.dynamics.build_model): every wing point, the CG and the strips' quarter-chord points, lies where
    the case's kinematics put it, h + R_x(-phi) R_z(Lambda) [a + R_y(theta) (X_w - a)] (a: the feathering axis
    behind the root leading edge, X_w from it), at every flap and feathering angle (to round-off); without
    feathering the root leading edge stays on the hinge. An origin moved along x alone holds only without sweep
    (a 20 deg sweep put the root leading edge 10 mm off the hinge)."""
    from fsi.stages.dynamics import build_model, quasi_steady_strips
    from dataclasses import replace

    from stability.wing_motion import Constant, wing_pose

    data = tomllib.loads((CASES / "multibody-forward-flight-quasi-steady.toml").read_text(encoding="utf-8"))
    data["kinematics"].update(pitch_amplitude_deg=15.0, pitch_axis_chord_fraction=0.3)
    data["dynamics"].update(sweep_deg=sweep_deg)
    case = parse_case(data, CASES / "multibody-forward-flight-quasi-steady.toml")
    model, offset = build_model(case)
    right = model.wings[0]
    h = np.asarray(case.dynamics.hinge, float)
    a = np.array([-0.3 * case.wing.root_chord, 0.0, 0.0])
    lam = np.radians(sweep_deg)

    def rx(t):
        return np.array([[1, 0, 0], [0, np.cos(t), -np.sin(t)], [0, np.sin(t), np.cos(t)]])

    def ry(t):
        return np.array([[np.cos(t), 0, np.sin(t)], [0, 1, 0], [-np.sin(t), 0, np.cos(t)]])

    def rz(t):
        return np.array([[np.cos(t), -np.sin(t), 0], [np.sin(t), np.cos(t), 0], [0, 0, 1]])

    from cfd.geometry import planform_strips

    strips = quasi_steady_strips(case, offset)
    n = case.dynamics.strips
    eta = (np.arange(n) + 0.5) / n
    _, x_quarter = planform_strips(case.wing.planform, np.linspace(0.0, 1.0, n + 1), case.wing.root_chord)
    quarter = np.column_stack([x_quarter, eta * case.wing.semi_span, np.zeros(n)])  # from the root LE
    x_w = np.vstack([np.zeros(3), np.asarray(case.dynamics.wing_cg, float), [0.02, 0.15, -0.01], quarter])
    for t in np.linspace(0.0, 0.1, 7):
        phi = right.motion.flap.evaluate(t)[0]
        theta = right.motion.pitch.evaluate(t)[0]
        expected = h + (rx(-phi) @ rz(lam) @ (a[:, None] + ry(theta) @ (x_w - a).T)).T
        R, _, _ = wing_pose(right.motion, t)
        model_points = right.hinge + (R @ (x_w - offset).T).T
        np.testing.assert_allclose(model_points, expected, rtol=0, atol=1e-15)
        np.testing.assert_allclose(right.hinge + R @ (right.cg), expected[1], rtol=0, atol=1e-15)
        np.testing.assert_allclose((right.hinge[:, None] + R @ strips.points(1)).T, expected[3:], rtol=0, atol=1e-15)
        R0 = wing_pose(replace(right.motion, pitch=Constant(0.0)), t)[0]  # no feathering: the root LE on the hinge
        np.testing.assert_allclose(right.hinge - R0 @ offset, h, rtol=0, atol=1e-15)


def test_the_hinge_moment_is_about_the_hinge_whatever_the_feathering_axis(tmp_path):
    """Without feathering, where the feathering axis lies (pitch_axis_chord_fraction) changes only the point the
    model's wing frame turns about, not the motion: the hinge force and the moment about the case's hinge (the
    root leading edge) are the same for a feathering axis at the leading edge and at 30 % of the chord. Before,
    the moment was the one about the model's origin, 0.036 m behind the hinge here, and its y and z components
    moved by that arm times the hinge force."""
    results = []
    for fraction in (0.0, 0.3):
        data = tomllib.loads((CASES / "multibody-forward-flight-quasi-steady.toml").read_text(encoding="utf-8"))
        data["dynamics"].update({"duration": 0.1, "models": ["multibody"]})
        data["kinematics"].update({"pitch_amplitude_deg": 0.0, "pitch_axis_chord_fraction": fraction})
        case = parse_case(data, tmp_path / f"case{fraction}.toml")
        (outcome,) = run_pipeline(case, tmp_path / f"out{fraction}", stages=["dynamics"], quiet=True)
        results.append(np.load(outcome.result.dir / "trajectory.npz"))
    (a, b) = results
    scale = np.abs(a["multibody_hinge_moment"]).max()
    np.testing.assert_allclose(b["multibody_hinge_force"], a["multibody_hinge_force"], rtol=0,
                               atol=1e-7 * np.abs(a["multibody_hinge_force"]).max())
    np.testing.assert_allclose(b["multibody_hinge_moment"], a["multibody_hinge_moment"], rtol=0, atol=1e-7 * scale)
    assert np.abs(a["multibody_hinge_moment"][:, :, 1:]).max() > 0.1 * scale  # the components the arm moved


@pytest.mark.parametrize("planform", ["quarter-ellipse", "ellipse", "rectangle"])
def test_the_blade_element_strips_have_the_planforms_area_and_quarter_chord(planform):
    """The quasi-steady strips (fsi.stages.dynamics.quasi_steady_strips) take each strip's mean chord and its
    area-weighted quarter chord, so their areas sum to the planform's exactly and their first moment is the
    planform's (a strip's middle chord overstated the bundled quarter-ellipse by 0.12 % on 20 strips, a review)."""
    from cfd.geometry import exact_planform_area, planform_edges
    from fsi.stages.dynamics import quasi_steady_strips

    data = tomllib.loads((CASES / "multibody-forward-flight-quasi-steady.toml").read_text(encoding="utf-8"))
    data["wing"]["planform"] = planform
    case = parse_case(data, CASES / "multibody-forward-flight-quasi-steady.toml")
    strips = quasi_steady_strips(case, np.zeros(3))
    s, c = case.wing.semi_span, case.wing.root_chord
    area = strips.chord * strips.width
    assert area.sum() == pytest.approx(exact_planform_area(planform, s, c), rel=1e-13)
    eta = np.linspace(0.0, 1.0, 400_001)
    le, te = planform_edges(planform, eta, c)
    first = np.trapezoid((le - te) * (le - 0.25 * (le - te)), eta) * s  # int c x_quarter dy
    assert (area * strips.x_quarter).sum() == pytest.approx(first, rel=1e-6)


def test_the_stage_hash_follows_the_flight_keys_it_reads_and_no_other():
    """The body starts at [dynamics] pitch_deg with the flight speed along the horizontal: [flight]
    angle_of_attack_deg is the aero runs' and does not re-run the stage (a user's trial), the speed and the air do."""
    from fsi.pipeline import stage_hash
    from fsi.stages.dynamics import STAGE

    data = tomllib.loads((CASES / "multibody-forward-flight-quasi-steady.toml").read_text())

    def digest(**flight):
        changed = {**data, "flight": {**data["flight"], **flight}}
        return stage_hash(STAGE, parse_case(changed, CASES / "case.toml"), {})

    base = digest()
    assert digest(angle_of_attack_deg=data["flight"].get("angle_of_attack_deg", 0.0) + 3.0) == base
    for key, value in (("velocity", 7.5), ("air_density", 1.0), ("gravity", 9.0)):
        assert digest(**{key: value}) != base, key


def test_a_flight_shorter_than_a_flap_cycle_says_it_has_no_cycle_means(tmp_path):
    """Half a cycle (0.05 s at 10 Hz): cycle_means is empty, and a warning says why (a user's trial found {} alone)."""
    (outcome,) = run_pipeline(_short_case(tmp_path, duration=0.05), tmp_path / "out", stages=["dynamics"], quiet=True)
    s = outcome.result.summary
    assert s["cycle_means"] == {}
    assert any("shorter than a flap cycle (0.1 s at 10 Hz)" in w for w in s["warnings"])
