"""Slow flight and high incidence with the free wake (issue 11): the bundled bird wing, whose wake cores grow
with their age ([aero] vortex_core_growth = "lamb-oseen"), runs at 2 m/s (4 and 25 degrees) and at 1 m/s, where
the fixed 1 mm core of the earlier case blew up in the first cycle, and ends with finite loads, reporting whether
it became periodic. At 2 m/s the cycle means scatter from cycle to cycle by 1.3e-3 to 1e-2 of their amplitude from
the third cycle on, at both incidences (the same with the direct wake sum, a shorter wake, 80 steps per cycle or a
larger core: the near wake's own scatter at a Strouhal number of 1.4, docs/fidelity.md), so whether one cycle falls
below the 2e-3 tolerance within 10 cycles is luck: the 4-degree run was asserted periodic (its third cycle's change
was 1.3e-3) until the Kutta-tied ring's cores were made one per vortex, which moved its lucky cycle (measured: the
twelfth, then the fifth). At 1 m/s (measured: not within 10 cycles, changes of 9e-3 to 4e-2); with the wake kept
2 mm off the wing ([aero] wake_clearance, cfd/wake_wing.py) it ends finite too (measured: not periodic either,
change 3.8e-2: the clearance does not make slow flight periodic, docs/fidelity.md)."""

import math
import tomllib

import numpy as np
import pytest

from casedata import CASES
from fsi.aero_runs import run_aero
from fsi.case import parse_case


def _scatter_reported(run, case):
    """A run that ended unperiodic says how its last cycles scattered (coupling.periodic.CycleScatter): the window
    ends at its last cycle, the averages are finite, and the warning and the summary carry them."""
    if run.periodic:
        assert run.scatter is None and run.summary()["cycle_scatter"] is None
        return
    scatter, summary = run.scatter, run.summary()["cycle_scatter"]
    assert scatter.last_cycle == run.cycles == summary["last_cycle"]
    assert np.all(np.isfinite(scatter.means)) and np.all(np.isfinite(scatter.standard_errors))
    assert f"cycles {scatter.first_cycle}-{scatter.last_cycle}" in run.unperiodic_message(case.aero)
    assert summary["trend"] == scatter.trend in ("falling", "growing", "drifting", "none")
    assert scatter.last_cycle - scatter.first_cycle + 1 == max(3, (run.cycles - 1) // 2)  # the last half, >= 3
    if scatter.trend == "none":  # the average is given only without a trend
        assert summary["mean"]["Z"] == scatter.means[1]
    else:
        assert summary["mean"] is None


def _bird(velocity: float, alpha_deg: float, **aero):
    data = tomllib.loads((CASES / "bird-wing.toml").read_text())
    data["flight"].update(velocity=velocity, angle_of_attack_deg=alpha_deg)
    data["aero"].update(aero)
    return parse_case(data, CASES / "bird-wing.toml")


@pytest.mark.parametrize("alpha_deg", [4.0, 25.0])
def test_bird_wing_at_two_metres_per_second_ends_finite_with_its_periodicity_reported(alpha_deg):
    case = _bird(2.0, alpha_deg)
    run = run_aero(case)
    assert np.all(np.isfinite(run.all_forces)) and math.isfinite(run.cycle_change) and run.lift > 0.0
    assert run.periodic or run.cycles == 10
    _scatter_reported(run, case)


def test_very_slow_flight_ends_finite_with_its_periodicity_reported():
    case = _bird(1.0, 4.0, max_cycles=6)
    run = run_aero(case)
    assert np.all(np.isfinite(run.all_forces)) and math.isfinite(run.cycle_change)
    assert run.periodic or run.cycles == 6
    _scatter_reported(run, case)


def test_very_slow_flight_with_the_wake_kept_off_the_wing_ends_finite():
    run = run_aero(_bird(1.0, 4.0, wake_clearance=2e-3, max_cycles=4))
    assert np.all(np.isfinite(run.all_forces)) and math.isfinite(run.cycle_change)
    assert run.periodic or run.cycles == 4


def test_slow_flight_with_leading_edge_shedding_stops_with_the_divergence_message():
    """With leading_edge = "lesp" the bird wing at 2 m/s and 25 degrees (10 mm core) still blows up (measured: step
    267, cycle 7). docs/fidelity.md "A wake that survives slow flight" rules out the time step and the convection
    inside the cores: it is the sheet's vorticity near the root of the slow wing, in a free field that is chaotic in
    every flight; a lag of the shedding calms it, but only where it leaves the LDVM's validated case, and dropping
    the sheet's old vorticity moves it (step 183 to 372 for 20 to 120 rows kept). The run stops with the solver's
    divergence message (exit 1), which names the core radius and no longer suggests the prescribed wake that
    leading-edge shedding refuses (it blew up at step 319 on 2026-12-25, seventh session)."""
    from fsi.errors import StageError

    with pytest.raises(StageError, match="diverged at .* aero.vortex_core_radius") as error:
        run_aero(_bird(2.0, 25.0, leading_edge="lesp", vortex_core_radius=0.01))
    assert error.value.exit_status == 1 and "prescribed" not in str(error.value)
    assert "A wake that survives slow flight" in str(error.value)  # the step is no cure there
