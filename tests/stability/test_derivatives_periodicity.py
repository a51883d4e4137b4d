"""The derivatives stage sets the periodicity its steps need (issue 11).

A cycle mean is uncertain by about its last cycle's change; a derivative's response over its series is
|slope| x the largest step. When the uncertainty exceeds 1/20 of the response (the slope then off by more
than 5 %), the stage flies the runs again at a tighter periodicity tolerance (the trim point too) and
reports it. The tiny prescribed-wake wing of test_trim_real.py with a loose tolerance (0.2: its runs stop
after two cycles, still in the starting transient) and small steps: the first runs' means move by up to
39 times the response; the stage tightens by its largest factor (MAX_TIGHTENING) and then meets the 1/20, and
its derivatives agree with those of runs at a tolerance of 1e-4 within 3 % (what the 1/20 allows for two-sided
steps, with margin). The alpha steps are 0.25 degrees: with 0.2, since the unsteady term took each panel's own
potential jump (cfd.panel_loads.panel_jump_rate), Xw's ratio after the tightening was 0.0505, on the 1/20 itself, and
the stage flew a third round (as it should: the 1/20 is its rule); with 0.25 it is 0.041.
"""

import math

import pytest

from fsi.case import parse_case
from fsi.pipeline import run_pipeline
from fsi.stages.derivatives import MAX_TIGHTENING, RESPONSE_TO_SCATTER
from test_trim_real import tiny_case_dict

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def _case(tolerance: float):
    data = tiny_case_dict()
    data["aero"].pop("cycles")
    data["aero"].update(periodic_tolerance=tolerance, max_cycles=12)
    data["derivatives"] = {"velocity_steps": [-0.05, 0.05], "alpha_steps_deg": [-0.25, 0.25]}
    return parse_case(data)


def test_scattered_runs_are_flown_again_at_the_tolerance_they_need(tmp_path):
    *_, loose = run_pipeline(_case(0.2), tmp_path / "loose", stages=["geometry", "trim", "derivatives"], quiet=True)
    s = loose.result.summary
    assert [r["periodic_tolerance"] for r in s["refinements"]] == [0.2]
    assert max(s["refinements"][0]["scatter_to_response"].values()) > 10.0
    assert s["periodic_tolerance"] == pytest.approx(0.2 / MAX_TIGHTENING)
    assert max(s["scatter_to_response"].values()) * RESPONSE_TO_SCATTER <= 1.0
    *_, tight = run_pipeline(_case(1e-4), tmp_path / "tight", stages=["geometry", "trim", "derivatives"], quiet=True)
    t = tight.result.summary
    assert t["refinements"] == [] and t["periodic_tolerance"] == 1e-4
    for name in ("Xu", "Zu", "Mu", "Xw", "Zw", "Mw"):
        assert s[name] == pytest.approx(t[name], rel=0.03), name


def test_a_refinement_that_does_not_bring_the_scatter_down_is_the_last():
    """fsi.stages.derivatives.follows_tolerance: scatter set by the tolerance falls in proportion with it, and the
    stage refines again; scatter that falls by less than the square root of the tolerance's factor is mostly the
    free wake's own, and the stage stops (the flexible dove's second round: 0.18 to 0.09 for 7.4 times tighter)."""
    from fsi.stages.derivatives import follows_tolerance

    assert follows_tolerance(0.18, 0.18 / 7.4, 2e-3, 2e-3 / 7.4)  # in proportion
    assert follows_tolerance(0.18, 0.18 / 2.8, 2e-3, 2e-3 / 7.4)  # by more than the square root (2.72)
    assert not follows_tolerance(0.18, 0.09, 2e-3, 2e-3 / 7.4)
    assert not follows_tolerance(0.1, 0.1, 1e-3, 1e-4)  # not at all


def _scattered_round(job):
    """A perturbed run's (X, Z, M, dX, dZ, dM) for test_the_least_scattered_round_is_kept: smooth forces of the flight
    point plus the tolerance itself on X (which marks the round a sample came from), and a scatter that falls a
    hundredfold below 1e-3 and rises fivefold again below 2e-5 (the free wake's floor)."""
    U, a, tol = job.velocity, job.angle_of_attack, job.case.aero.periodic_tolerance
    scatter = 1e-2 if tol >= 1e-3 else (1e-4 if tol >= 2e-5 else 5e-4)
    return (-0.1 * U + 0.3 * a + tol, -1.0 * a * U - 0.06 * U, 0.002 * U - 0.03 * a * U) + (scatter,) * 3


def test_the_least_scattered_round_is_kept(tmp_path, monkeypatch):
    """Below the free wake's own scatter a tighter tolerance can leave the means more scattered (the flexible dove's
    third round: the worst ratio 0.076 at 2e-4, 0.27 at 6.6e-5): the stage keeps the derivatives, samples and
    scatter of the least scattered round and lists the others as refinements. Runs faked (_scattered_round): the
    stage flies 2e-3, 2e-3 / MAX_TIGHTENING (its scatter 100 times smaller) and a tighter one below 2e-5 (5 times
    larger again) and keeps the second."""
    import fsi.stages.derivatives as stage

    monkeypatch.setattr(stage, "mean_forces_and_scatter", _scattered_round)
    *_, out = run_pipeline(_case(2e-3), tmp_path, stages=["geometry", "trim", "derivatives"], quiet=True, workers=1)
    s = out.result.summary
    second = 2e-3 / MAX_TIGHTENING
    assert s["periodic_tolerance"] == pytest.approx(second)
    flown = [r["periodic_tolerance"] for r in s["refinements"]]
    assert len(flown) == 2 and flown[0] == 2e-3 and flown[1] < 2e-5
    kept_worst = max(s["scatter_to_response"].values())
    assert all(max(r["scatter_to_response"].values()) > kept_worst for r in s["refinements"])
    runs = [x for x in s["samples"] if x["series"] != "trim"]
    assert runs and all(abs(x["X"] - (-0.1 * x["velocity"] + 0.3 * math.radians(x["angle_of_attack_deg"])
                                     + second)) < 1e-9 for x in runs)
