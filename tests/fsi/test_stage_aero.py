"""Stage `aero` and fsi.aero_runs.run_aero: summary keys (DESIGN.md §6), files, overrides, drag switch.

Physical checks: the mirrored pair has Y = L = N = 0 (symmetry); moving the CG from c to
c' changes the moment by (c - c') x F (rigid-body moment transfer; the loads themselves do
not depend on the CG), to round-off; switching parasite drag off changes X by exactly the
parasite part the run reports.
"""

import pickle
import tomllib

import h5py
import numpy as np
import pytest

from casedata import CASES
from fsi.aero_runs import run_aero
from fsi.case import load_case, parse_case
from fsi.pipeline import run_pipeline

CASE = {
    "case": {"name": "aero-small"},
    "flight": {"velocity": 5.0, "angle_of_attack_deg": 4.0},
    "vehicle": {"mass": 0.02, "pitch_inertia": 2e-5, "cg": [-0.03, 0.0, 0.0]},
    "wing": {"planform": "rectangle", "semi_span": 0.15, "root_chord": 0.08, "chordwise_panels": 3,
             "spanwise_panels": 6, "spacing": "uniform"},
    "kinematics": {"frequency_hz": 10.0, "flap_amplitude_deg": 30.0},
    "aero": {"steps_per_cycle": 16, "cycles": 2, "vortex_core_radius": 5e-3, "vtk": True},
    "drag": {"body_drag_area": 1e-4},
}


def test_aero_stage_writes_summary_and_files(tmp_path):
    case = parse_case(CASE)
    outcomes = run_pipeline(case, tmp_path, stages=["aero"], quiet=True)
    aero = {o.name: o for o in outcomes}["aero"].result
    s = aero.summary
    for key in ("mean", "lift", "thrust", "periodic", "cycle_change", "cycles", "steps_per_cycle", "panels", "wake_panels"):
        assert key in s
    assert set(s["mean"]) == {"X", "Y", "Z", "L", "M", "N"}
    assert s["cycles"] == 2 and s["steps_per_cycle"] == 16 and s["panels"] == 36
    assert abs(s["mean"]["Y"]) < 1e-12 and abs(s["mean"]["L"]) < 1e-12 and abs(s["mean"]["N"]) < 1e-12
    alpha = np.radians(4.0)
    assert np.isclose(s["lift"], s["mean"]["X"] * np.sin(alpha) - s["mean"]["Z"] * np.cos(alpha))
    with h5py.File(aero.dir / "history.h5") as f:
        assert f["forces"].shape == (16, 3) and f["delta_p"].shape == (16, 3, 6)
        np.testing.assert_allclose(np.asarray(f["forces"]).mean(axis=0)[[0, 2]], [s["mean"]["X"], s["mean"]["Z"]])
    assert (aero.dir / "forces.png").stat().st_size > 0
    pvd = (aero.dir / "vtk" / "aero.pvd").read_text()
    assert pvd.count("<DataSet") == 16 and (aero.dir / "vtk" / "aero_0015.vtu").is_file()


def test_run_aero_overrides_drag_and_pickling():
    case = parse_case({**CASE, "aero": {**CASE["aero"], "vtk": False}})
    base = run_aero(case)
    # the body drag acts at the CG and moves with it: transfer the other loads only
    no_body = parse_case({**CASE, "aero": {**CASE["aero"], "vtk": False}, "drag": {"body_drag_area": 0.0}})
    base_nb, moved = run_aero(no_body), run_aero(no_body, cg=[-0.01, 0.0, 0.0])
    # moment transfer: M' = M + ((c - c') x F)_y = M - (c_x - c'_x) Z, c_x - c'_x = -0.02 m
    np.testing.assert_allclose(moved.mean["M"], base_nb.mean["M"] + 0.02 * base_nb.mean["Z"], rtol=1e-9, atol=1e-12)
    faster = run_aero(case, velocity=6.0, angle_of_attack=0.0)  # overrides reach the run (not a physics check)
    assert faster.velocity == 6.0 and faster.angle_of_attack == 0.0 and faster.lift != base.lift
    no_drag = run_aero(parse_case({**CASE, "aero": {**CASE["aero"], "vtk": False}, "drag": {"enabled": False}}))
    np.testing.assert_allclose(no_drag.mean["X"], base.mean["X"] - base.parasite_mean["X"], rtol=1e-10, atol=1e-12)
    assert base.parasite_mean["X"] < 0.0  # drag opposes the flight direction
    assert pickle.loads(pickle.dumps(run_aero)) is run_aero


def test_example_case_runs_quickly(tmp_path):
    case = load_case(CASES / "rigid-flapping-wing.toml")
    outcomes = run_pipeline(case, tmp_path, stages=["geometry", "aero"], quiet=True)
    s = {o.name: o for o in outcomes}["aero"].result.summary
    # a smoke check of the bundled case (the physics is checked in tests/cfd)
    assert s["periodic"] and s["lift"] > 0.0 and s["wake_panels"] > 0


def test_divergence_is_reported_not_returned():
    """A pitching wing with a 1 mm core (a twentieth of a panel) lets the rolled-up free wake hit the lattice
    at step 55 (deterministic: each target is summed by one thread): a StageError names the key."""
    from fsi.errors import StageError

    bad = parse_case({**CASE, "kinematics": {"frequency_hz": 10.0, "flap_amplitude_deg": 30.0, "pitch_amplitude_deg": 10.0},
                      "wing": {**CASE["wing"], "chordwise_panels": 4, "spanwise_panels": 8},
                      "aero": {"steps_per_cycle": 40, "cycles": 3, "vortex_core_radius": 1e-3}})
    with pytest.raises(StageError, match="vortex_core_radius"):
        run_aero(bad)


def test_single_cycle_is_reported_not_periodic(tmp_path):
    """One fixed cycle: no previous cycle to compare with, so cycle_change is null and periodic is false, and the
    warning says so (it said "cycle change nan")."""
    case = parse_case({**CASE, "aero": {**CASE["aero"], "cycles": 1, "vtk": False}})
    s = {o.name: o for o in run_pipeline(case, tmp_path, stages=["aero"], quiet=True)}["aero"].result.summary
    assert s["cycle_change"] is None and s["periodic"] is False and s["cycles"] == 1
    assert any("periodicity unknown after 1 cycle (a cycle change needs two" in w for w in s["warnings"])
    assert not any("nan" in w for w in s["warnings"])
    # too few cycles for the scatter's window (a user's trial found cycle_scatter null after 3 with no word why)
    assert s["cycle_scatter"] is None
    assert any("too few cycles to tell a transient from a scatter (4 or more needed): raise aero.cycles" in w
               for w in s["warnings"])


def test_a_steady_wing_with_its_cg_at_its_quarter_chord_is_measured_by_its_forces():
    """A trial's wing that does not flap (an ellipse of 0.4 m semi-span, 0.1 m root chord, 5 degrees, prescribed wake)
    with its CG on the root's quarter chord: M's cycle mean is 1.3e-4 N m beside a lift of 0.34 N, and its change of
    4e-7 N m a cycle was measured against a tenth of that mean (a cycle change of 0.032, never periodic, with advice
    to run more cycles). Now against a tenth of the lift at the mean chord (coupling.periodic): the moment's change
    (its centre of pressure moving by 1e-5 chords a cycle) is about its forces'."""
    from coupling.periodic import PeriodicityTest

    data = {"case": {"name": "steady"}, "flight": {"velocity": 5.0, "angle_of_attack_deg": 5.0},
            "vehicle": {"mass": 0.05, "pitch_inertia": 2e-5, "cg": [-0.025, 0.0, 0.0]},
            "wing": {"planform": "ellipse", "semi_span": 0.4, "root_chord": 0.1, "chordwise_panels": 4,
                     "spanwise_panels": 12, "spacing": "cosine"},
            "kinematics": {"frequency_hz": 2.0, "flap_amplitude_deg": 0.0},
            "aero": {"steps_per_cycle": 20, "max_cycles": 4, "wake": "prescribed"}, "drag": {"enabled": False}}
    run = run_aero(parse_case(data))
    assert abs(run.mean["M"]) < 2e-4 < 0.3 < -run.mean["Z"]
    forces = np.asarray(run.all_forces)[:, [0, 2]]
    last, before = forces[-20:], forces[-40:-20]
    own = PeriodicityTest(1e-3, groups=((0, 1),)).change(before, last)
    assert run.cycle_change < 3.0 * own < 1e-3  # the wake's slow growth, not the moment, sets it


@pytest.mark.parametrize("core, expected", [
    (1e-3, "increase aero.vortex_core_radius (now 0.001 m; a quarter of a chordwise panel is 0.005 m)"),
    (0.006, "increase aero.vortex_core_radius (now 0.006 m, 0.3 of a chordwise panel: try half a panel, 0.01 m)"),
    (0.012, "aero.vortex_core_radius is already 0.012 m, 0.6 of a chordwise panel: increase aero.steps_per_cycle"),
])
def test_a_divergence_says_what_core_to_try(core, expected):
    """A trial's hover run with its core already a quarter of a panel was told to try a quarter of a panel: the
    advice now names the size to try, a quarter or half of the lattice's chordwise panel (0.02 m on the rigid
    flapping wing's 4 panels of 0.08 m), or more steps where the core is larger."""
    from fsi.aero_runs import AeroSetup

    data = tomllib.loads((CASES / "rigid-flapping-wing.toml").read_text())
    data["aero"]["vortex_core_radius"] = core
    assert expected in AeroSetup.from_case(parse_case(data, CASES / "rigid-flapping-wing.toml")).core_advice()
    if core == 1e-3:  # with leading-edge shedding: a step's travel, as the model asks (5 m/s x 1/240 s)
        data["aero"].update(leading_edge="lesp", wake="free")
        advice = AeroSetup.from_case(parse_case(data, CASES / "rigid-flapping-wing.toml")).core_advice()
        assert "with leading_edge = 'lesp' about a step's travel, 0.021 m here" in advice
