"""The horizontal tail ([tail], issue 11): a second lifting surface of the UVLM in the wing's wake.

Checks:
- placement: the tail's lattice lies where [tail] puts it, leading edge up for a positive incidence;
- the neutral point of a wing + tail in steady flight moves aft by the classical tail-volume
  estimate (Etkin & Reid, Dynamics of Flight, 3rd ed., sec. 2.3, eq. 2.3,24):

      h_n - h_n,wb = (a_t / a) V_H (1 - d eps / d alpha),   a = a_wb (1 + (a_t / a_wb) (S_t / S) (1 - d eps / d alpha)),

  with V_H = S_t l_t / (S c) (l_t from the wing's aerodynamic centre to the tail's), the
  isolated wing's and tail's lift slopes a_wb, a_t from the UVLM itself (both referred to
  their own areas), and the downwash gradient at the tail from Prandtl's lifting line of the
  elliptic wing (tests/liftingline.py, itself checked against the UVLM's downwash in
  tests/cfd/test_downwash.py) averaged over the tail's span. The estimate ignores the tail's
  upwash on the wing, the spanwise variation of the downwash across the tail and the wake's
  offset from the tail; tolerance 10 % of the shift (as the issue states). Measured: the
  UVLM moves the neutral point 45.9 mm aft, the estimate 44.0 mm (+4.3 %), with a_wb = 5.12,
  a_t = 4.19 per radian and d eps / d alpha = 0.365;
- the tail makes dM/dalpha about the CG more negative (stabilising): the moment that the
  derivatives' runs turn into Mw.
"""

import json
import math

import numpy as np
import pytest

from cfd.geometry import quarter_chord_centre
from fsi.aero_runs import run_aero
from fsi.builders import tail_lattice, wing_lattice
from fsi.case import CaseError, parse_case
from liftingline import lifting_line_downwash

pytestmark = pytest.mark.usefixtures("one_numba_thread")

U, RHO = 10.0, 1.225
SEMI_SPAN, ROOT_CHORD = 0.4, 0.1  # elliptic wing, AR 10.2
TAIL = {"span": 0.3, "chord": 0.06, "position": [-0.35, 0.0, 0.0], "chordwise_panels": 3, "spanwise_panels": 5}


def steady_case(wing=None, tail=None, **flight) -> dict:
    """A wing held still (no flapping) in steady flight: the flapping frequency only sets the time step
    (U dt = a quarter of the root chord) and the run's length (3 'cycles', 30 root chords of prescribed wake)."""
    data = {
        "case": {"name": "steady-tail"},
        "flight": {"velocity": U, "angle_of_attack_deg": 4.0, "air_density": RHO, **flight},
        "vehicle": {"mass": 0.1, "pitch_inertia": 1e-3, "cg": [0.0, 0.0, 0.0]},
        "wing": wing or {"planform": "ellipse", "semi_span": SEMI_SPAN, "root_chord": ROOT_CHORD,
                         "chordwise_panels": 4, "spanwise_panels": 12, "spacing": "cosine"},
        "kinematics": {"frequency_hz": 10.0, "flap_amplitude_deg": 0.0},
        "aero": {"steps_per_cycle": 40, "cycles": 3, "wake": "prescribed", "wake_length_cycles": 3.0},
        "drag": {"enabled": False},
    }
    if tail is not None:
        data["tail"] = tail
    return data


def slopes(data: dict, alphas=(3.0, 5.0)):
    """(dL/dalpha [N/rad], dM/dalpha [N m/rad]) about the CG (the wing-root leading edge), central differences."""
    case = parse_case(data)
    runs = [run_aero(case, angle_of_attack=math.radians(a)) for a in alphas]
    da = math.radians(alphas[1] - alphas[0])
    return (runs[1].lift - runs[0].lift) / da, (runs[1].mean["M"] - runs[0].mean["M"]) / da


def test_tail_lattice_placement_and_incidence():
    data = steady_case(tail={**TAIL, "position": [-0.35, 0.0, 0.02], "incidence_deg": 5.0})
    case = parse_case(data)
    tail = tail_lattice(case)
    assert tail.shape == (4, 6, 3)
    np.testing.assert_allclose(tail[0, 0], [-0.35, 0.0, 0.02], atol=1e-15)  # root leading edge
    np.testing.assert_allclose(tail[0, -1, 1], 0.15)  # half span
    te = tail[-1, 0]
    assert te[2] - 0.02 == pytest.approx(0.06 * math.sin(math.radians(5.0)))  # trailing edge down: leading edge up
    assert te[0] + 0.35 == pytest.approx(-0.06 * math.cos(math.radians(5.0)))


def test_tail_refuses_the_tunable_tail_moment():
    data = steady_case(tail=TAIL)
    data["trim"] = {"unknowns": ["velocity"], "tail": True}
    with pytest.raises(CaseError, match="trim.tail: the case has a") as error:
        parse_case(data)
    assert "(top level)" not in str(error.value)  # the case's own check names the key it is about


def test_a_case_with_a_tail_has_no_tunable_tail_moment_by_default():
    """DESIGN.md's fixed keys alone make a case that runs: a [tail] and [trim] unknowns = ["velocity"] without
    [trim] tail (a review found them refused, the tunable moment being on by default); given, true is still refused
    above, and without a [tail] the tunable moment stays the default."""
    with_tail = steady_case(tail=TAIL)
    with_tail["trim"] = {"unknowns": ["velocity"]}
    assert parse_case(with_tail).trim.tail is False
    with_tail["trim"] = {"unknowns": ["velocity", "tail_incidence"]}
    assert parse_case(with_tail).trim.tail is False
    without = steady_case()
    without["trim"] = {"unknowns": ["velocity"]}
    assert parse_case(without).trim.tail is True


def test_neutral_point_moves_aft_by_the_tail_volume_estimate():
    q = 0.5 * RHO * U**2
    wing_data = steady_case()
    with_tail = steady_case(tail=TAIL)
    tail_alone = steady_case(wing={"planform": "rectangle", "semi_span": 0.15, "root_chord": 0.06,
                                   "chordwise_panels": 3, "spanwise_panels": 5, "spacing": "uniform"})
    case = parse_case(with_tail)
    wing, tail = wing_lattice(case), tail_lattice(case)
    area = 2.0 * np.pi * SEMI_SPAN * ROOT_CHORD / 4.0
    tail_area = TAIL["span"] * TAIL["chord"]
    mac = 8.0 / (3.0 * np.pi) * ROOT_CHORD  # of the ellipse

    dL_w, dM_w = slopes(wing_data)
    dL_wt, dM_wt = slopes(with_tail)
    dL_t, _ = slopes(tail_alone)
    x_np_wing = dM_w / dL_w  # x_np = x_ref + dM/dL, the reference at x = 0 (module docstring of this test)
    x_np_both = dM_wt / dL_wt
    shift = x_np_wing - x_np_both  # aft positive [m]

    a_wb, a_t = dL_w / (q * area), dL_t / (q * tail_area)
    # downwash gradient at the tail's quarter chord (its own plane: the wing's sheet passes 2.4 cm above it)
    x_quarter = -0.25 * ROOT_CHORD
    arm_to_tail = x_quarter - quarter_chord_centre(tail)[0]
    y = np.linspace(0.0, 0.15, 40)
    gamma0_per_lift = 2.0 / (RHO * U * np.pi * SEMI_SPAN)  # L = rho U Gamma_0 pi s / 2
    eps_alpha = float(np.mean(lifting_line_downwash(arm_to_tail, y, gamma0_per_lift * dL_w, SEMI_SPAN))) / U
    l_t = quarter_chord_centre(wing)[0] - quarter_chord_centre(tail)[0]
    v_h = tail_area * l_t / (area * mac)
    a = a_wb * (1.0 + a_t / a_wb * tail_area / area * (1.0 - eps_alpha))
    classical = a_t / a * v_h * (1.0 - eps_alpha) * mac

    # far behind 2 a_wb / (pi AR) = 0.32; at the tail the bound vortex adds to the sheet's downwash (0.365)
    assert 0.25 < eps_alpha < 0.45
    assert shift > 0.0
    assert shift == pytest.approx(classical, rel=0.10), (shift, classical, eps_alpha, a_wb, a_t)
    assert dM_wt < dM_w < 0.0  # the tail makes the moment slope more negative: stabilising


def test_geometry_and_aero_stages_with_a_tail(tmp_path):
    """The geometry stage reports the tail's area and volume coefficient; the aero stage's ParaView frames hold
    the wing pair and both tail halves."""
    from fsi.pipeline import run_pipeline

    data = steady_case(tail=TAIL)
    data["aero"].update(cycles=1, vtk=True)
    geometry, aero = run_pipeline(parse_case(data), tmp_path, stages=["geometry", "aero"], quiet=True)
    g = geometry.result.summary
    area = 2.0 * np.pi * SEMI_SPAN * ROOT_CHORD / 4.0
    assert g["tail_area"] == pytest.approx(TAIL["span"] * TAIL["chord"], rel=1e-12)
    assert g["tail_volume"] == pytest.approx(g["tail_area"] * g["tail_arm"] / (g["wing_area"] * g["mean_aerodynamic_chord"]))
    assert g["wing_area"] == pytest.approx(area, rel=0.02) and 0.3 < g["tail_arm"] < 0.36
    frames = sorted((tmp_path / "steady-tail" / "aero" / "vtk").glob("aero_*.vtu"))
    assert len(frames) == 40
    text = frames[-1].read_text()
    wing_cells, tail_cells = 2 * 4 * 12, 2 * 3 * 5
    assert f'NumberOfCells="{wing_cells + tail_cells + 2 * 12 * 39 + 2 * 5 * 39}"' in text  # + both wakes, 39 rows


def test_trim_finds_the_tail_incidence_that_cancels_the_moment(tmp_path):
    """[trim] unknowns = ["velocity", "tail_incidence"] with a real tail (issue 11): thrust = drag and M = 0 by
    the flight speed and the tail's incidence (Newton, scaled residuals); an independent run at the trimmed
    speed with the tail at the trimmed incidence has |M| within the moment tolerance. The derivatives' runs fly
    at that incidence (the trim summary carries it)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "stability"))
    from test_trim_real import tiny_case_dict

    from fsi.pipeline import run_pipeline
    from fsi.stages.trim import with_tail_incidence

    data = tiny_case_dict(unknowns=["velocity", "tail_incidence"], tail=False, moment_tolerance=1e-6,
                          force_tolerance=1e-5, max_evaluations=40)
    data["flight"]["velocity"] = 10.0  # near the trim speed
    data["tail"] = {"span": 0.12, "chord": 0.04, "position": [-0.2, 0.0, 0.0], "incidence_deg": 0.0,
                    "chordwise_panels": 2, "spanwise_panels": 3}
    case = parse_case(data)
    _, trimmed = run_pipeline(case, tmp_path, stages=["geometry", "trim"], quiet=True)
    t = trimmed.result.summary
    assert t["converged"] and t["solved"] == ["X", "M"]
    assert abs(t["residual"]["M"]) <= 1e-6 and abs(t["residual"]["X"]) <= 1e-5 and t["tail_moment"] == 0.0
    # the reference chord and area, computed from the lattice the trim's hash covers, are the geometry summary's
    geo = json.loads((tmp_path / case.case.name / "geometry" / "summary.json").read_text())
    assert t["reference"]["chord"] == geo["mean_aerodynamic_chord"] and t["reference"]["area"] == geo["wing_area"]
    incidence = math.radians(t["tail_incidence_deg"])
    assert abs(incidence) > math.radians(0.1)  # the untrimmed tail (at 0 deg) does not cancel the moment
    check = run_aero(with_tail_incidence(case, t["tail_incidence_deg"]), velocity=t["velocity"],
                     angle_of_attack=math.radians(t["angle_of_attack_deg"]))
    assert abs(check.mean["M"]) <= 1e-6
    untrimmed = run_aero(case, velocity=t["velocity"], angle_of_attack=math.radians(t["angle_of_attack_deg"]))
    assert abs(untrimmed.mean["M"]) > 1e-4
    assert t["moment_trimmed"] and t["message"] == "trimmed"
    # the tail's incidence not a trim unknown: the summary says the moment is not trimmed (its message read "trimmed"
    # and the stages after it analysed a state out of pitch equilibrium without a word there; a user's trial)
    data["trim"].update(unknowns=["velocity"])
    _, speed_only = run_pipeline(parse_case(data), tmp_path, stages=["geometry", "trim"], quiet=True)
    t = speed_only.result.summary
    assert not t["moment_trimmed"] and "the pitching moment is not (M = " in t["message"]
    assert any("mean pitching moment not trimmed" in w for w in t["warnings"])


def test_tail_incidence_unknown_needs_a_tail():
    data = steady_case()
    data["trim"] = {"unknowns": ["velocity", "tail_incidence"], "tail": False}
    with pytest.raises(CaseError, match="'tail_incidence' needs a \\[tail\\]"):
        parse_case(data)
