"""[aero] leading_edge = "suction-efficiency" in the flapping runs (fsi.aero_runs -> cfd.panel_loads).

A flapping wing's thrust is its leading-edge suction (Knoller-Betz; Garrick 1936): with the suction
efficiency eta_s the cycle-mean thrust falls as eta_s does, and the lost suction reappears as normal
force. The rigid tiny wing of tests/stability/test_trim_real.py at 8 m/s: the mean X (thrust minus the
inviscid drag) with eta_s = 0.5 lies between the attached flow's and eta_s = 0's.
"""

import sys
from pathlib import Path

import pytest

from fsi.aero_runs import run_aero
from fsi.case import CaseError, parse_case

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
