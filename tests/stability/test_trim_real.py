"""A real rigid-wing trim with the parasite-drag model (fsi.aero_runs.run_aero, UVLM).

Small mesh (2 x 4 panels per wing, 16 steps per cycle, 2 cycles, prescribed
wake: ~40 ms a run) so the whole trim takes about a second. Checks: the trim
residuals are below the [trim] tolerances (what the issue asks), and an
independent run at the trimmed state gives a wind-axis thrust (the aero
helper's own resolution, AeroRun.thrust) of zero within the force tolerance
and a lift equal to the trimmed weight.
"""

import math

import pytest

from fsi.aero_runs import run_aero
from fsi.case import parse_case
from fsi.jobs import FlightJob, mean_forces
from fsi.stages.trim import settings_from_case
from stability.trim import TrimError, trim


pytestmark = pytest.mark.usefixtures("one_numba_thread")


def tiny_case_dict(**trim_overrides) -> dict:
    """A quick rigid flapping wing pair (rectangle 0.15 m x 0.08 m, 10 Hz, +-30 deg)
    with a body drag area large enough for thrust = drag near 11-12 m/s."""
    return {
        "case": {"name": "tiny-trim"},
        "flight": {"velocity": 8.0, "angle_of_attack_deg": 4.0},
        "vehicle": {"mass": 0.04, "pitch_inertia": 2.0e-5, "cg": [-0.03, 0.0, 0.0]},
        "wing": {"planform": "rectangle", "semi_span": 0.15, "root_chord": 0.08, "chordwise_panels": 2,
                 "spanwise_panels": 4, "spacing": "uniform", "root_position": [0.0, 0.0, 0.0]},
        "kinematics": {"frequency_hz": 10.0, "flap_amplitude_deg": 30.0},
        "aero": {"steps_per_cycle": 16, "cycles": 2, "wake": "prescribed", "wake_length_cycles": 1.0},
        "drag": {"enabled": True, "body_drag_area": 1.0e-3, "wing_friction": "laminar"},
        "trim": {"unknowns": ["velocity"], "velocity_bounds": [4.0, 16.0], "force_tolerance": 1e-5,
                 "moment_tolerance": 1e-8, "max_evaluations": 20, **trim_overrides},
        "derivatives": {"velocity_steps": [-0.2, 0.2], "alpha_steps_deg": [-0.5, 0.5]},
        "stability": {"cg_sweep": {"start": -0.08, "stop": 0.0, "count": 200}},
    }


def _forces(case):
    return lambda U, a: mean_forces(FlightJob(case, U, a))


def test_real_rigid_wing_trim_residuals_below_tolerance():
    case = parse_case(tiny_case_dict())
    s = settings_from_case(case)
    r = trim(_forces(case), case.flight.velocity, case.flight.angle_of_attack, s)
    assert r.converged
    assert abs(r.residual["X"]) <= s.force_tolerance
    assert abs(r.residual["M"]) <= s.moment_tolerance
    assert 8.0 < r.velocity < 15.0 and len(r.evaluations) <= s.max_evaluations
    check = run_aero(case, velocity=r.velocity, angle_of_attack=r.angle_of_attack)
    assert abs(check.thrust) <= s.force_tolerance  # wind-axis thrust - drag, resolved by the aero code
    assert check.lift == pytest.approx(r.mass * case.flight.gravity, rel=1e-9)


def test_real_trim_without_equilibrium_in_bounds():
    # below ~11 m/s the flapping thrust exceeds the drag at every speed
    case = parse_case(tiny_case_dict(velocity_bounds=[3.0, 8.0], scan_points=3))
    with pytest.raises(TrimError, match="no equilibrium") as err:
        trim(_forces(case), 5.0, math.radians(4.0), settings_from_case(case))
    assert "thrust exceeds drag" in str(err.value) and len(err.value.evaluations) == 4


def test_trimmed_mass_carries_its_pitch_inertia_through_the_radius_of_gyration(tmp_path):
    """[vehicle] pitch_radius_of_gyration k: the trim stage's pitch inertia is the trimmed mass times k^2 (issue
    11: with mass = 'from-lift' a held Iy would not follow a weight many times the case's), and the summary
    says which key gave it; with pitch_inertia given it is held."""
    from fsi.pipeline import run_pipeline

    data = tiny_case_dict()
    data["vehicle"].pop("pitch_inertia")
    data["vehicle"].update(pitch_radius_of_gyration=0.05, mass=0.4)  # the trim's weight is near 42 g
    (_, outcome) = run_pipeline(parse_case(data), tmp_path / "k", stages=["geometry", "trim"], quiet=True)
    t = outcome.result.summary
    assert t["mass"] < 0.2  # the weight is the lift, not the case's 400 g
    assert t["pitch_inertia"] == pytest.approx(t["mass"] * 0.05**2, rel=1e-12)
    assert t["pitch_inertia_from"] == "pitch_radius_of_gyration"
    held = run_pipeline(parse_case(tiny_case_dict()), tmp_path / "held", stages=["geometry", "trim"], quiet=True)
    assert held[1].result.summary["pitch_inertia"] == 2.0e-5
    assert held[1].result.summary["pitch_inertia_from"] == "pitch_inertia"
    warnings = t.get("warnings", []) + held[1].result.summary.get("warnings", [])
    assert not any("pitch inertia is held" in w for w in warnings)
    # the same 400 g case with its inertia held: the trim's ~42 g flies the 400 g vehicle's inertia, and says so
    far = tiny_case_dict()
    far["vehicle"]["mass"] = 0.4
    (_, outcome) = run_pipeline(parse_case(far), tmp_path / "far", stages=["geometry", "trim"], quiet=True)
    warned = [w for w in outcome.result.summary["warnings"] if "pitch inertia is held" in w]
    assert len(warned) == 1 and "times [vehicle] mass (400 g)" in warned[0] and "pitch_radius_of_gyration" in warned[0]


def test_a_force_equation_left_unsolved_is_said_so_and_carried_to_the_eigen_analysis(tmp_path):
    """A given mass with the velocity the only unknown solves thrust = drag alone (stability.trim): the summary's
    force_trimmed is false with lift = weight's residual, the stage warns, and the stability stage, which linearises
    about that state, warns too (a user's trial: the trim read "converged" with Z = 0.29 N against 0.0001 N of lift,
    and the eigenvalues came without a word). A full trim of the same case is an equilibrium: no such warning."""
    from fsi.pipeline import run_pipeline

    given = {"Xu": -0.02, "Xw": 0.01, "Zu": -0.05, "Zw": -1.0, "Mu": 0.001, "Mw": -0.02}
    data = tiny_case_dict(mass="given")
    data["derivatives"] = given
    _, trimmed = run_pipeline(parse_case(data), tmp_path / "one", stages=["geometry", "trim"], quiet=True)
    t = trimmed.result.summary
    assert t["converged"] and t["solved"] == ["X"] and not t["force_trimmed"]
    lift_short = t["residual"]["Z"]
    assert t["unbalanced_forces"] == {"Z": lift_short} and abs(lift_short) > 1e-3
    assert "lift = weight is not" in t["message"]
    assert any(w.startswith("lift = weight not trimmed: residual Z") for w in t["warnings"])
    outcomes = run_pipeline(parse_case(data), tmp_path / "one", stages=["derivatives", "stability"], quiet=True)
    warnings = outcomes[-1].result.summary["warnings"]
    assert any(w.startswith("the trim state is not an equilibrium: lift = weight is not (Z = ") for w in warnings)
    both = tiny_case_dict(unknowns=["velocity", "angle_of_attack"], mass="given", force_tolerance=1e-4)
    both["vehicle"]["mass"] = 0.01
    both["derivatives"] = given
    stages = ["geometry", "trim", "derivatives", "stability"]
    outcomes = run_pipeline(parse_case(both), tmp_path / "both", stages=stages, quiet=True)
    summaries = {o.name: o.result.summary for o in outcomes}
    assert summaries["trim"]["force_trimmed"] and summaries["trim"]["unbalanced_forces"] == {}
    assert not any("not an equilibrium" in w for w in summaries["stability"].get("warnings", []))
