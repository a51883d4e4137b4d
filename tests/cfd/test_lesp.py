"""Leading-edge suction parameter and leading-edge vortex shedding (cfd.leading_edge, cfd.uvlm).

References: thin-airfoil theory (a flat plate has A0 = Cl / (2 pi)); Ramesh, Gopalarathnam, Granlund, Ol & Edwards,
J. Fluid Mech. 751 (2014), the LDVM, case 1 (SD7003, Re 3e4, pitch ramp-return to 25 deg about the leading edge,
LESP_crit 0.18): the LDVM's own history and the paper's CFD (tests/data/ldvm_case1_*.csv, with their sources). The
2-D limit is the mid-span strip (the root strip of the mirrored half) of a wing of aspect ratio 60 whose strips
widen away from mid-span, 12 chordwise panels, steps of 0.04 chord of travel, the vortex core 0.04 chord (about a
step's travel; with 0.02 the lift is 0.36 RMS from the CFD) and the sheet kept 0.05 chord off the surface.
Sensitivity of the lift history (measured when this test was written, RMS over the run): doubling the aspect ratio
0.04, doubling the chordwise panels 0.19, halving the step 0.21. A discrete vortex sheet's shedding depends on its
discretisation, as the LDVM's does on its own, so the force tolerances below are set from the LDVM's own distance
from the CFD (the lift's; the drag's at about 2.5 times it).
"""

from pathlib import Path

import numpy as np
import pytest

from cfd.leading_edge import compact_sheet, first_panel_circulation
from cfd.uvlm import UVLMOptions, UVLMSolver

DATA = Path(__file__).resolve().parents[1] / "data"


def _csv(name):
    """Columns by name of a tests/data table (comment lines, a header, comma-separated numbers)."""
    lines = [line for line in (DATA / name).read_text().splitlines() if not line.startswith("#")]
    values = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    return dict(zip(lines[0].split(","), values.T))


def _ramp_return(t, amplitude=np.radians(25.0), k=0.11, a=11.0):
    """Eldredge's smoothed pitch ramp-return as the LDVM defines it (t* from 1, normalised to its maximum)."""
    fr = k / (np.pi * amplitude)
    t1 = 1.0
    t2 = t1 + 1.0 / (2.0 * np.pi * fr)
    t3 = t2 + 1.0 / (4.0 * fr) - 1.0 / (2.0 * np.pi * fr)
    t4 = t3 + 1.0 / (2.0 * np.pi * fr)

    def g(s):
        return np.log(np.cosh(a * (s - t1)) * np.cosh(a * (s - t4)) / (np.cosh(a * (s - t2)) * np.cosh(a * (s - t3))))
    return amplitude * g(t) / g(np.arange(0.0, t4 + 1.0, 0.015)).max()


def _strip_widths(semi_span=30.0):
    w = 0.5 * 1.6 ** np.arange(12)
    w = w[np.cumsum(w) < semi_span]
    return np.r_[w, semi_span - w.sum()]


def _pitching_plate(alpha, alpha_rate, xi, camber, y):
    """Vertices and velocities of a unit-chord section pitched nose up by alpha about its leading edge (body axes: x
    forward, z down; the air comes from +x at 1 m/s)."""
    x0, z0 = -xi, -camber
    ca, sa = np.cos(alpha), np.sin(alpha)
    v = np.zeros((xi.size, y.size, 3))
    vd = np.zeros_like(v)
    v[..., 0] = (x0 * ca + z0 * sa)[:, None]
    v[..., 1] = y[None, :]
    v[..., 2] = (-x0 * sa + z0 * ca)[:, None]
    vd[..., 0] = ((-x0 * sa + z0 * ca) * alpha_rate)[:, None]
    vd[..., 2] = ((-x0 * ca - z0 * sa) * alpha_rate)[:, None]
    return v, vd


def _case1(lesp_critical, t_end=7.0, dt=0.04, nc=12, results=None):
    """The LDVM's case 1 on the mid-span strip: rows (t, alpha [deg], LESP, Cl, Cd, shed strength); every step's
    StepResult appended to ``results`` when given."""
    profile = _csv("sd7003_camber.csv")
    xi = np.linspace(0.0, 1.0, nc + 1)
    camber = np.interp(xi, profile["x"], profile["z"])
    widths = _strip_widths()
    y = np.r_[0.0, np.cumsum(widths)]
    solver = UVLMSolver([(nc, widths.size)], UVLMOptions(
        freestream=np.array([-1.0, 0.0, 0.0]), density=1.0, core_radius=0.04, wake="free", shed_fraction=0.25,
        far_field_theta=0.5, symmetry=True, lesp_critical=lesp_critical, wake_clearance=0.05))
    rows = []
    for i in range(int(round(t_end / dt)) + 1):
        t = i * dt
        rate = (_ramp_return(t + 1e-6) - _ramp_return(t - 1e-6)) / 2e-6
        v, vd = _pitching_plate(_ramp_return(t), rate, xi, camber, y)
        r = solver.step([v], [vd], dt)
        if results is not None:
            results.append(r)
        f = r.panel_forces[0][:, 0].sum(axis=0) / (0.5 * widths[0])  # per unit span, q c = 1/2
        rows.append((t, np.degrees(_ramp_return(t)), r.lesp[0][0], -f[2], -f[0], r.leading_edge_shed[0][0]))
        assert np.all(np.isfinite(r.force))
    return np.array(rows)


def test_first_panel_factor_tends_to_root_pi_over_two():
    """The lumped-vortex flat plate carries 0.898 (4 uniform panels) to 0.887 (48) of thin-airfoil theory's
    leading-edge panel circulation theta1 + sin theta1, tending to sqrt(pi)/2 (cfd.leading_edge)."""
    for nc, lo, hi in ((4, 0.897, 0.899), (12, 0.889, 0.891), (48, 0.886, 0.888)):
        xi = np.linspace(0.0, 1.0, nc + 1)
        theta1 = np.arccos(1.0 - 2.0 / nc)
        ratio = first_panel_circulation(xi) / (theta1 + np.sin(theta1))
        assert lo < ratio < hi
    # total lift of the lumped-vortex plate is exact (pi alpha for U = c = 1): the same solve, all panels
    assert first_panel_circulation(np.linspace(0.0, 1.0, 2)) == pytest.approx(np.pi)


def test_steady_flat_plate_lesp_is_cl_over_two_pi():
    """Thin-airfoil theory: a flat plate at incidence has A0 = Cl / (2 pi). The mid-span strip of the aspect-ratio-60
    plate at 5 deg after 10 chords of travel: within 1 % (measured 0.1 %: the strip's residual unsteadiness and
    downwash variation); its lift below 2 pi alpha by under 10 % (measured 6.6 %: the finite wake and aspect ratio)."""
    nc = 8
    xi = np.linspace(0.0, 1.0, nc + 1)
    widths = _strip_widths()
    y = np.r_[0.0, np.cumsum(widths)]
    solver = UVLMSolver([(nc, widths.size)], UVLMOptions(
        freestream=np.array([-1.0, 0.0, 0.0]), density=1.0, core_radius=0.02, wake="prescribed", shed_fraction=0.25,
        far_field_theta=0.0, symmetry=True))
    v, vd = _pitching_plate(np.radians(5.0), 0.0, xi, 0.0 * xi, y)
    for _ in range(100):
        r = solver.step([v], [vd], 0.1)
    cl = -r.panel_forces[0][:, 0, 2].sum() / (0.5 * widths[0])  # lift per unit span / (q c), q c = 1/2
    assert r.lesp[0][0] == pytest.approx(cl / (2.0 * np.pi), rel=0.01)
    assert 0.9 < cl / (2.0 * np.pi * np.radians(5.0)) < 1.0


def test_below_critical_nothing_changes():
    """Where no strip exceeds the critical LESP the shedding model adds nothing, bit for bit: case 1's motion up to
    t* = 1.6 (its LESP reaches 0.11), every step's total force and moment, ring strengths and vertex loads with the
    model on (critical LESP 0.18) and off. (That the attached solver itself is unchanged is what its own
    verification tests check: Wagner, Theodorsen, Garrick, Yeo 2011.)"""
    attached, shedding = [], []
    _case1(None, t_end=1.6, results=attached)
    lesp = _case1(0.18, t_end=1.6, results=shedding)
    assert 0.1 < np.abs(lesp[:, 2]).max() < 0.18 and not lesp[:, 5].any()
    for a, b in zip(attached, shedding):
        np.testing.assert_array_equal(a.force, b.force)
        np.testing.assert_array_equal(a.moment, b.moment)
        np.testing.assert_array_equal(a.gamma[0], b.gamma[0])
        np.testing.assert_array_equal(a.vertex_forces[0], b.vertex_forces[0])


def test_sheet_compaction_keeps_what_carries_vorticity():
    """cfd.leading_edge.compact_sheet: leading all-zero rings go with their rows, two equal newest rings become one
    (the row between them carries no vorticity), anything else stays; nothing shed: the newest row only."""
    rows, rings = compact_sheet(np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 2.0], [3.0, 2.0]]))
    np.testing.assert_array_equal(rows, [1, 2, 4])
    np.testing.assert_array_equal(rings, [1, 2])
    rows, rings = compact_sheet(np.array([[1.0, 0.0], [2.0, 0.0]]))
    np.testing.assert_array_equal(rows, [0, 1, 2])
    np.testing.assert_array_equal(rings, [0, 1])
    rows, rings = compact_sheet(np.zeros((3, 2)))
    np.testing.assert_array_equal(rows, [3])
    assert rings.size == 0


def test_ldvm_case1_onset_lesp_and_forces():
    """The LDVM's case 1, with the tolerances set by the LDVM's own distance from the paper's CFD (RMS over t* 0.5-7:
    0.29 in Cl, 0.07 in Cd): the LESP before shedding (the attached flow's A0) within 0.008 of the LDVM's wherever it
    exceeds 0.05 (measured 0.0066, 4 % of the critical value); shedding starts within one step (0.04) of the LDVM's
    t* = 2.025 and holds the LESP at the critical value; it ends by t* = 5 (the LDVM's at 4.16, measured 4.68), and
    the LESP then follows the LDVM's within 0.02 (measured 0.011); the lift within the LDVM's 0.29 of the CFD
    (measured 0.26) and the drag within 0.18 (measured 0.15, about 2.5 times the LDVM's distance: docs/fidelity.md)."""
    run = _case1(0.18)
    t = run[:, 0]
    ldvm = _csv("ldvm_case1_ldvm.csv")
    cfd = _csv("ldvm_case1_cfd.csv")
    ldvm_lesp = np.interp(t, ldvm["t"], ldvm["lesp"])
    shedding = run[:, 5] != 0.0
    onset, end = t[np.argmax(shedding)], t[np.flatnonzero(shedding)[-1]]
    assert abs(onset - ldvm["t"][np.argmax(ldvm["lesp"] >= 0.18 - 1e-4)]) <= 0.04 + 1e-9
    assert end <= 5.0
    before = (t < onset) & (ldvm_lesp > 0.05)
    np.testing.assert_allclose(run[before, 2], ldvm_lesp[before], rtol=0.0, atol=0.008)
    after = (t >= 5.0) & (t <= 6.5)
    np.testing.assert_allclose(run[after, 2], ldvm_lesp[after], rtol=0.0, atol=0.02)
    assert np.abs(run[:, 2]).max() <= 0.18 * (1.0 + 1e-6)
    np.testing.assert_allclose(np.abs(run[shedding, 2]), 0.18, rtol=1e-6)
    window = (t >= 0.5) & (t <= 7.0)
    for column, name, tolerance in ((3, "cl", 0.29), (4, "cd", 0.18)):
        rms = np.sqrt(np.mean((run[window, column] - np.interp(t[window], cfd["t"], cfd[name])) ** 2))
        assert rms < tolerance, name
