"""[aero] leading_edge = "suction-efficiency" and "lesp" in the flapping runs (fsi.aero_runs -> cfd.panel_loads,
cfd.leading_edge).

A flapping wing's thrust is its leading-edge suction (Knoller-Betz; Garrick 1936): with the suction
efficiency eta_s the cycle-mean thrust falls as eta_s does, and the lost suction reappears as normal
force. The rigid tiny wing of tests/stability/test_trim_real.py at 8 m/s: the mean X (thrust minus the
inviscid drag) with eta_s = 0.5 lies between the attached flow's and eta_s = 0's. With leading-edge shedding
(cfd.uvlm; the shedding model itself is verified in tests/cfd/test_lesp.py) the suction is held at the
critical LESP's, so the bundled bird wing's thrust falls: on its rectangular variant at 4 m/s (free wake, 5 mm core,
2 cycles) 0.18 N against the attached flow's 0.71 N when this test was last measured. Its lift is not asserted: two
cycles with a 5 mm core are not periodic, and the lift of such runs moves with the core (docs/fidelity.md).
"""

import sys
from pathlib import Path

import pytest

import tomllib

import numpy as np

from casedata import CASES
from fsi.aero_runs import run_aero, uvlm_options
from fsi.case import CaseError, parse_case
from fsi.case.aero import LESP_CRITICAL_DEFAULT, LESP_RECONNECTION_CHORDS_DEFAULT

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "stability"))
from test_trim_real import tiny_case_dict  # noqa: E402

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def _case(**aero):
    data = tiny_case_dict()
    data["drag"]["enabled"] = False
    data["aero"].update(aero)
    return parse_case(data)


def test_lost_suction_lowers_the_flapping_thrust():
    attached = run_aero(_case()).mean["X"]
    half = run_aero(_case(leading_edge="suction-efficiency", suction_efficiency=0.5)).mean["X"]
    none = run_aero(_case(leading_edge="suction-efficiency", suction_efficiency=0.0)).mean["X"]
    assert attached > 0.0  # flapping at this Strouhal number: net thrust in attached flow
    assert none < half < attached


@pytest.mark.parametrize("aero", [{"leading_edge": "suction-efficiency"}, {"suction_efficiency": 0.5}])
def test_suction_efficiency_goes_with_its_model(aero):
    with pytest.raises(CaseError, match="`suction_efficiency` goes with leading_edge"):
        _case(**aero)


def _rectangular_bird(**aero):
    data = tomllib.loads((CASES / "bird-wing.toml").read_text())
    data["wing"].update(planform="rectangle", spacing="uniform")
    data["aero"].update(vortex_core_radius=5e-3, cycles=2, **aero)
    return parse_case(data, CASES / "bird-wing.toml")


def test_leading_edge_shedding_lowers_the_flapping_thrust():
    attached = run_aero(_rectangular_bird())
    shedding = run_aero(_rectangular_bird(leading_edge="lesp"))
    assert np.all(np.isfinite(shedding.all_forces))
    assert attached.thrust > 0.0 and shedding.thrust < 0.5 * attached.thrust
    # the strips' leading-edge figures of the last cycle (a trial read them through the API): the shedding run's
    # held at the critical value where they shed, the attached run's reported and shedding nothing
    ns = shedding.lesp.shape[1]
    figures = shedding.leading_edge()
    assert shedding.lesp.shape == (shedding.steps_per_cycle, ns) == shedding.leading_edge_shed.shape
    assert 0.0 < figures["shedding_share"] <= 1.0 and len(figures["shedding_share_per_strip"]) == ns
    held = shedding.leading_edge_shed != 0.0
    critical = _rectangular_bird(leading_edge="lesp").aero.critical_lesp
    assert np.abs(shedding.lesp[held]) == pytest.approx(critical, rel=1e-6)
    assert attached.leading_edge()["shedding_share"] == 0.0 and max(attached.leading_edge()["lesp_max_per_strip"]) > 0


def test_lesp_critical_goes_with_its_model_and_has_its_default():
    with pytest.raises(CaseError, match="`lesp_critical` goes with leading_edge = 'lesp'"):
        _case(lesp_critical=0.2)
    with pytest.raises(CaseError, match="leading_edge = 'lesp' needs wake = 'free'"):
        _case(leading_edge="lesp")  # the tiny case's wake is prescribed
    assert uvlm_options(_case(leading_edge="lesp", wake="free"), np.array([-8.0, 0, 0]),
                        np.zeros(3)).lesp_critical == LESP_CRITICAL_DEFAULT
    assert uvlm_options(_case(leading_edge="lesp", lesp_critical=0.11, wake="free"), np.array([-8.0, 0, 0]),
                        np.zeros(3)).lesp_critical == 0.11
    assert uvlm_options(_case(), np.array([-8.0, 0, 0]), np.zeros(3)).lesp_critical is None


def test_lesp_reconnection_goes_with_its_model_and_has_its_default():
    with pytest.raises(CaseError, match="`lesp_reconnection_chords` goes with leading_edge = 'lesp'"):
        _case(lesp_reconnection_chords=1.0)
    for given, used in ((None, LESP_RECONNECTION_CHORDS_DEFAULT), (0.5, 0.5)):
        aero = {} if given is None else {"lesp_reconnection_chords": given}
        options = uvlm_options(_case(leading_edge="lesp", wake="free", **aero), np.array([-8.0, 0, 0]), np.zeros(3))
        assert options.lesp_reconnection_chords == used
    assert uvlm_options(_case(), np.array([-8.0, 0, 0]), np.zeros(3)).lesp_reconnection_chords is None
