"""The derivatives stage sets the periodicity its steps need (issue 11).

A cycle mean is uncertain by about its last cycle's change; a derivative's response over its series is
|slope| x the largest step. When the uncertainty exceeds 1/20 of the response (the slope then off by more
than 5 %), the stage flies the runs again at a tighter periodicity tolerance (the trim point too) and
reports it. The tiny prescribed-wake wing of test_trim_real.py with a loose tolerance (0.2: its runs stop
after two cycles, still in the starting transient) and small steps: the first runs' means move by up to
39 times the response; the stage tightens to 0.02 and then meets the 1/20, and its derivatives agree with
those of runs at a tolerance of 1e-4 within 3 % (what the 1/20 allows for two-sided steps, with margin).
"""

import pytest

from fsi.case import parse_case
from fsi.pipeline import run_pipeline
from fsi.stages.derivatives import RESPONSE_TO_SCATTER
from test_trim_real import tiny_case_dict

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def _case(tolerance: float):
    data = tiny_case_dict()
    data["aero"].pop("cycles")
    data["aero"].update(periodic_tolerance=tolerance, max_cycles=12)
    data["derivatives"] = {"velocity_steps": [-0.05, 0.05], "alpha_steps_deg": [-0.2, 0.2]}
    return parse_case(data)


def test_scattered_runs_are_flown_again_at_the_tolerance_they_need(tmp_path):
    *_, loose = run_pipeline(_case(0.2), tmp_path / "loose", stages=["geometry", "trim", "derivatives"], quiet=True)
    s = loose.result.summary
    assert [r["periodic_tolerance"] for r in s["refinements"]] == [0.2]
    assert max(s["refinements"][0]["scatter_to_response"].values()) > 10.0
    assert s["periodic_tolerance"] == pytest.approx(0.02)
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
