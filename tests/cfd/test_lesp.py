"""Leading-edge suction parameter and leading-edge vortex shedding (cfd.leading_edge, cfd.uvlm).

References: thin-airfoil theory (a flat plate has A0 = Cl / (2 pi)); Ramesh, Gopalarathnam, Granlund, Ol & Edwards,
J. Fluid Mech. 751 (2014), the LDVM, case 1 (SD7003, Re 3e4, pitch ramp-return to 25 deg about the leading edge,
LESP_crit 0.18): the LDVM's own history and the paper's CFD (tests/data/ldvm_case1_*.csv, with their sources). The
2-D limit is the mid-span strip (the root strip of the mirrored half) of a wing of aspect ratio 60 whose strips
widen away from mid-span, 12 chordwise panels, steps of 0.04 chord of travel, the vortex core 0.04 chord (about a
step's travel; with 0.02 the lift is 0.36 RMS from the CFD), the sheet kept 0.05 chord off the surface and its
vortex lines reconnected after a chord of travel (the case default; without, the lift is 0.259 RMS from the CFD
instead of 0.260: in 2-D the lines close at the tips, 30 chords away).
Sensitivity of the lift history (measured when this test was written, RMS over the run): doubling the aspect ratio
0.04, doubling the chordwise panels 0.19, halving the step 0.21. A discrete vortex sheet's shedding depends on its
discretisation, as the LDVM's does on its own, so the force tolerances below are set from the LDVM's own distance
from the CFD (the lift's; the drag's at about 2.5 times it).
"""

from pathlib import Path

import numpy as np
import pytest

from cfd.biot_savart import aged_regularisation, lattice_strengths, lattice_velocity, regularised_velocity
from cfd.geometry import build_wing_lattice
from cfd.kinematics import WingKinematics, freestream
from cfd.leading_edge import compact_sheet, lesp_weights, strip_geometry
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
        far_field_theta=0.5, symmetry=True, lesp_critical=lesp_critical,
        lesp_reconnection_chords=None if lesp_critical is None else 1.0,
        wake_clearance=0.05))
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


def _lumped_plate(stations):
    """The 2-D lumped-vortex influence A (U = c = 1: downwash at the collocation points per unit circulation) and the
    collocation points of a strip's chordwise ``stations``."""
    dx = np.diff(stations)
    vortex, colloc = stations[:-1] + 0.25 * dx, stations[:-1] + 0.75 * dx
    return 1.0 / (2.0 * np.pi * (colloc[:, None] - vortex[None, :])), colloc


@pytest.mark.parametrize("nc", [1, 2, 4, 6, 12])
@pytest.mark.parametrize("spacing", ["uniform", "cosine", "random"])
def test_the_strips_lesp_is_thin_airfoil_theorys_a0_of_its_downwash(nc, spacing):
    """Thin-airfoil theory: A0 = (1/pi) int_0^pi w/U dtheta (Ramesh et al. 2014 eq. 2.8). A 2-D lumped-vortex strip
    answering a downwash w at its collocation points (Gamma = A^-1 w) reads, through cfd.leading_edge.lesp_weights,
    exactly that A0 for a flat plate (w = alpha: A0 = alpha), a pitch rate about the leading edge (w linear in x:
    A0 = alpha + K, K = q c / 2U) and a parabolic camber line z = 4 h x (1 - x) (A0 = 0), on any stations
    (round-off: 1e-12) with two panels or more (one: the flat plate). The first panel's circulation alone (the
    estimator before 2026-12-24) reads the pitch rate 8.4 % high on 6 uniform panels. By construction p = A^T q, so
    p . A^-1 w = q . w whatever A is: this checks the quadrature q of linear downwash, and lesp_weights' use of the
    lattice's own influence A (an audit); the convergence for a downwash that is not linear is the point-vortex test
    below."""
    rng = np.random.default_rng(nc)
    stations = {"uniform": np.linspace(0.0, 1.0, nc + 1),
                "cosine": 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi, nc + 1))),
                "random": np.sort(np.concatenate([[0.0, 1.0], rng.random(nc - 1)]))}[spacing]
    A, colloc = _lumped_plate(stations)
    p = lesp_weights(stations)
    alpha, K, h = 0.1, 0.05, 0.01
    downwash = {"flat plate": (np.full(nc, alpha), alpha), "pitch rate": (alpha + 2.0 * K * colloc, alpha + K),
                "parabolic camber": (4.0 * h * (1.0 - 2.0 * colloc), 0.0)}
    for name, (w, a0) in downwash.items():
        if name != "flat plate" and nc < 2:
            continue
        assert p @ np.linalg.solve(A, w) == pytest.approx(a0, abs=1e-12), name
    if spacing == "uniform" and nc == 6:  # the first panel's estimator: Gamma_1 / g1, g1 the flat plate's
        gamma = np.linalg.solve(A, alpha * 0.0 + 2.0 * K * colloc)
        g1 = np.linalg.solve(A, np.ones(nc))[0]
        assert gamma[0] / g1 == pytest.approx(1.084 * K, rel=1e-3)


@pytest.mark.parametrize("vortex", [(0.3, 0.1), (0.1, 0.2), (0.6, 0.1), (1.1, 0.0), (1.3, 0.05)])
def test_the_strips_lesp_converges_to_a0_for_any_downwash(vortex):
    """The downwash of a point vortex near the strip (above it, or in the wake behind it) is no polynomial: the A0 its
    lattice strip reads converges to thin-airfoil theory's (1/pi) int w dtheta as the panels are refined, its error
    at 96 uniform panels below 1e-3 per unit circulation and below a quarter of the error at 12 (the least-squares
    quadratic used before did not converge: 0.067 at 96 panels for the vortex 0.1 c above 0.3 c, a review)."""
    xv, zv = vortex

    def w(x):
        return (x - xv) / ((x - xv) ** 2 + zv**2) / (2.0 * np.pi)

    theta = np.linspace(0.0, np.pi, 400_001)
    exact = np.trapezoid(w(0.5 * (1.0 - np.cos(theta))), theta) / np.pi
    errors = {}
    for nc in (12, 96):
        A, colloc = _lumped_plate(np.linspace(0.0, 1.0, nc + 1))
        errors[nc] = abs(lesp_weights(np.linspace(0.0, 1.0, nc + 1)) @ np.linalg.solve(A, w(colloc)) - exact)
    assert errors[96] < 1e-3 and errors[96] < 0.25 * max(errors[12], 1e-6), errors


def test_strip_geometry_is_its_definition():
    """cfd.leading_edge.strip_geometry (a compiled loop) against its definition written with numpy on a cambered,
    twisted, non-uniform lattice with random vertex velocities: the chord between the mid-strip leading and trailing
    edges, the weights of lesp_weights on the mid-strip vertices projected on that chord line, and the airspeed at
    the leading edge's midpoint held at least at the flight speed (round-off: 1e-12)."""
    rng = np.random.default_rng(3)
    nc, ns = 5, 7
    xi = np.sort(np.concatenate([[0.0, 1.0], rng.random(nc - 1)]))
    eta = np.linspace(0.0, 0.3, ns + 1)
    chord = 0.1 * (1.0 - 0.5 * eta / 0.3)
    x = np.zeros((nc + 1, ns + 1, 3))
    x[..., 0] = -xi[:, None] * chord[None, :]
    x[..., 1] = eta[None, :]
    x[..., 2] = 0.02 * xi[:, None] * (1 - xi[:, None]) + 0.3 * x[..., 0] * eta[None, :] + 1e-3 * rng.random((nc + 1, ns + 1))
    v = 5.0 * rng.standard_normal((nc + 1, ns + 1, 3))
    air = np.array([-4.0, 0.0, 0.5])
    got = strip_geometry(x, v, air)
    mid = 0.5 * (x[:, :-1] + x[:, 1:])
    line = mid[-1] - mid[0]
    c = np.linalg.norm(line, axis=-1)
    stations = np.einsum("ijk,jk->ji", mid - mid[0], line) / (c * c)[:, None]
    v_le = 0.5 * (v[0, :-1] + v[0, 1:])
    speed = np.maximum(np.linalg.norm(air - v_le, axis=-1), np.linalg.norm(air))
    for value, expected in zip(got, (c, lesp_weights(stations), speed)):
        np.testing.assert_allclose(value, expected, rtol=1e-12)
    assert np.any(speed == np.linalg.norm(air)) and np.any(speed > np.linalg.norm(air))  # both branches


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
    0.29 in Cl, 0.07 in Cd). The LESP before shedding (the attached flow's A0) within 0.008 of the LDVM's wherever it
    exceeds 0.05: measured 0.0062 on these 12 panels and 0.0058 on 24, converged (cfd.leading_edge's quadrature), the
    AR-60 lattice strip reading about 3 % below the 2-D LDVM as its steady lift does (a review: LESP / alpha
    0.933-0.937 on the steady mid strip); the least-squares quadratic used before read 0.0015 here but moved with the
    panels (+0.0007 on 24) and did not converge for other downwash. So shedding starts within two steps (0.08) of the
    LDVM's t* = 2.025 (measured 2.08) and holds the LESP at the critical value; it ends by t* = 5 (the LDVM's at 4.16,
    measured 4.72), and the LESP then follows the LDVM's within 0.02 (measured 0.014). Over the shedding window t*
    2-4.6 the lift and drag are within 0.30 and 0.15 of the LDVM's (RMS; measured 0.244 and 0.083, the attached flow
    0.403 and 0.603: this is what tells the model from attached flow, which the CFD's lift bound over t* 0.5-7 does
    not, 0.247 attached); against the CFD the lift within the LDVM's 0.29 (measured 0.246) and the drag within 0.18
    (measured 0.135, about twice the LDVM's distance: docs/fidelity.md)."""
    run = _case1(0.18)
    t = run[:, 0]
    ldvm = _csv("ldvm_case1_ldvm.csv")
    cfd = _csv("ldvm_case1_cfd.csv")
    ldvm_lesp = np.interp(t, ldvm["t"], ldvm["lesp"])
    shedding = run[:, 5] != 0.0
    onset, end = t[np.argmax(shedding)], t[np.flatnonzero(shedding)[-1]]
    assert abs(onset - ldvm["t"][np.argmax(ldvm["lesp"] >= 0.18 - 1e-4)]) <= 0.08 + 1e-9
    assert end <= 5.0
    before = (t < onset) & (ldvm_lesp > 0.05)
    np.testing.assert_allclose(run[before, 2], ldvm_lesp[before], rtol=0.0, atol=0.008)
    after = (t >= 5.0) & (t <= 6.5)
    np.testing.assert_allclose(run[after, 2], ldvm_lesp[after], rtol=0.0, atol=0.02)
    assert np.abs(run[:, 2]).max() <= 0.18 * (1.0 + 1e-6)
    np.testing.assert_allclose(np.abs(run[shedding, 2]), 0.18, rtol=1e-6)

    def rms(rows, column, reference, name, window):
        return np.sqrt(np.mean((rows[window, column] - np.interp(t[window], reference["t"], reference[name])) ** 2))

    window = (t >= 0.5) & (t <= 7.0)
    assert rms(run, 3, cfd, "cl", window) < 0.29
    assert rms(run, 4, cfd, "cd", window) < 0.18
    window = (t >= 2.0) & (t <= 4.6)
    assert rms(run, 3, ldvm, "cl", window) < 0.30
    assert rms(run, 4, ldvm, "cd", window) < 0.15


@pytest.mark.parametrize("nc", [24, 48])
def test_a_finely_panelled_strip_sheds_too(nc):
    """The LDVM's case 1 on 24 and 48 chordwise panels: the strip sheds from the LDVM's onset (within two steps) and
    holds its LESP at the critical value. A strip's authority (its shed vorticity's LESP change over the first panel's
    weight) falls as the panels are refined, 0.36 on 24 and 0.20 on 48 here, and compared with a fixed 0.5 it kept
    these strips attached at every step, their LESP climbing to 0.29 (a review); it is now compared with the surface's
    median strip's (cfd.uvlm.MIN_SHED_AUTHORITY)."""
    run = _case1(0.18, t_end=2.6, nc=nc)
    t, shedding = run[:, 0], run[:, 5] != 0.0
    ldvm = _csv("ldvm_case1_ldvm.csv")
    assert shedding.any() and abs(t[np.argmax(shedding)] - 2.025) <= 0.08 + 1e-9
    assert np.all(shedding[t[np.argmax(shedding)] <= t])
    assert np.abs(run[:, 2]).max() <= 0.18 * (1.0 + 1e-6)
    assert ldvm["t"][np.argmax(ldvm["lesp"] >= 0.18 - 1e-4)] == pytest.approx(2.025, abs=0.01)


def _flapping_rectangle(steps, reconnection, max_wake_rows=None, step_results=None, before_commit=None, theta=0.5):
    """The benchmark's flapping rectangle (semi-span 0.15 m, chord 0.08 m, 5 m/s, 4 deg, 30 deg at 10 Hz) on 4 x 8
    panels, 40 steps per cycle, shedding from the leading edge above an LESP of 0.1, a 10 mm core (about a step's
    travel), the wake's treecode at ``theta``; ``before_commit(solver)`` after each solve."""
    wing = build_wing_lattice("rectangle", 0.15, 0.08, 4, 8, "uniform", "uniform")
    motion = WingKinematics.sinusoid(10.0, np.radians(30.0))
    solver = UVLMSolver([(4, 8)], UVLMOptions(
        freestream=freestream(5.0, np.radians(4.0)), density=1.225, core_radius=0.01, wake="free", symmetry=True,
        far_field_theta=theta, shed_fraction=0.25, lesp_critical=0.1, lesp_reconnection_chords=reconnection,
        max_wake_rows=max_wake_rows))
    dt = motion.period / 40
    for k in range(steps):
        x, v = motion.right_wing_state(wing, k * dt)
        r = solver.solve([x], [v], dt)
        if before_commit is not None:
            before_commit(solver)
        solver.commit()
        if step_results is not None:
            step_results.append(r)
    return solver


def _segments(points, g_span, g_chord, n_cols, into):
    """Adds a lattice's segment strengths to ``into``, keyed by kind and end points (in one direction)."""
    flat = np.round(points.reshape(-1, 3), 12)
    for v in range(flat.shape[0]):
        for kind, w, g in (("span", v + 1, g_span[v]), ("chord", v + n_cols, g_chord[v])):
            if w >= flat.shape[0] or (kind == "span" and w % n_cols == 0):
                continue
            a, b = tuple(flat[v]), tuple(flat[w])
            if a != b:
                key = (kind,) + ((a, b) if a < b else (b, a))
                into[key] = into.get(key, 0.0) + (g if a < b else -g)


@pytest.mark.parametrize("max_wake_rows", [None, 12])
def test_reconnection_moves_only_the_old_vortex_lines(max_wake_rows):
    """cfd.uvlm._Sheet.reconnect: with the lines of the sheet's old vorticity closed through rungs to the wake (half a
    chord of travel), every spanwise segment (the vorticity shed from both edges) keeps its strength to round-off,
    while chordwise ones move (the old loops leave the wing); each rung joins a sheet row to the wake row shed at the
    same step (or the wake's oldest, where the sheet's row is older); and the velocity the solver induces (direct
    sums) is that of the moved segments, rungs included, to round-off, the rungs' share being more than 5 % of it.
    Also with the sheet and the wake truncated at 12 rings."""
    seen = []

    def compare(solver):
        p = solver._pending
        (lat,), ((g_bound, g_s, g_c),), (sheet,) = p.lattices, p.strengths, p.sheets
        if sheet is None or sheet.rungs is None:
            return
        rung_points, rung_rings, rung_ages, _ = sheet.rungs
        young = np.stack([sheet.x, sheet.y, sheet.z], axis=1)
        moved, kept = {}, {}
        _segments(lat.points, g_s, g_c, lat.n_cols, moved)
        _segments(young, *sheet.strengths(), sheet.n_cols, moved)
        _segments(rung_points, *lattice_strengths(rung_rings, sheet.n_cols), sheet.n_cols, moved)
        stored = np.concatenate([g_bound + sheet.offset, g_bound[-1:] + sheet.offset, solver.surfaces[0].wake_gamma])
        _segments(lat.points, *lattice_strengths(stored, lat.n_cols), lat.n_cols, kept)
        _segments(sheet.points, *lattice_strengths(sheet.natural(), sheet.n_cols), sheet.n_cols, kept)
        change = {kind: max(abs(moved.get(k, 0.0) - kept.get(k, 0.0)) for k in set(moved) | set(kept) if k[0] == kind)
                  for kind in ("span", "chord")}
        largest = max(abs(g) for g in kept.values())
        # the wake row of the sheet row's age; the wake's oldest where the sheet's row is older (a sheet that paused
        # keeps fewer rings over a longer time, and both keep max_wake_rows rings)
        wake_ages, sheet_ages = rung_ages[0::2], rung_ages[1::2]
        oldest = solver.surfaces[0].wake_age.max()
        age_gap = np.where(sheet_ages > oldest, np.abs(wake_ages - oldest), np.abs(wake_ages - sheet_ages)).max()
        # the induced velocity at points above the wing and in the wake, against direct sums of the three lattices
        points = np.concatenate([lat.points[:6].reshape(-1, 3) + [0.0, 0.0, -0.02], lat.points[8:20:4].reshape(-1, 3)])
        parts = []
        for xyz, (g_span, g_chord) in ((lat.points, (g_s, g_c)), (young, sheet.strengths()),
                                       (rung_points, lattice_strengths(rung_rings, sheet.n_cols))):
            flat = xyz.reshape(-1, 3)
            parts.append(lattice_velocity(points, *(np.ascontiguousarray(flat[:, k]) for k in range(3)), g_span,
                                          g_chord, sheet.n_cols, 0, 0.01, 0.01, True))
        direct = sum(parts)
        error = np.abs(solver.induced_velocity(points) - direct).max() / np.abs(direct).max()
        rungs = np.abs(parts[2]).max() / np.abs(direct).max()
        seen.append((change["span"] / largest, change["chord"] / largest, np.abs(sheet.offset).max(), age_gap, error,
                     rungs))

    _flapping_rectangle(30, 0.5, max_wake_rows=max_wake_rows, before_commit=compare, theta=0.0)
    span, chord, offset, age_gap, error, rungs = np.array(seen).T
    assert len(seen) > 10 and offset.max() > 0.01
    assert span.max() < 1e-12 and chord.max() > 1e-2
    assert age_gap.max() < 0.5 * 0.1 / 40
    assert error.max() < 1e-12 and rungs.max() > 0.05


def _cycle_means(results, n=40):
    forces = np.array([r.force for r in results]).reshape(-1, n, 3)
    return forces.mean(axis=1), np.ptp(forces[-1], axis=0)


def test_reconnected_sheet_reaches_a_periodic_state():
    """Without reconnection the lines of all the vorticity ever shed run through the wing: the rings of the sheet, the
    wing and the wake accumulate the net circulation shed (measured: the trailing-edge ring of the root strip at the
    cycles' ends 0.45, 0.59, 0.62, 0.62, 0.63 m^2/s, growing every cycle, against -0.074 reconnected) and the flow
    settles more slowly (the cycle mean of X still moving by 2.8e-4 of its amplitude from cycle 4 to 5, against at
    most 3e-5 reconnected; 9.3e-3 with the least-squares LESP quadrature used before, cfd.leading_edge). Reconnected
    after one chord of travel, the cycle means of X and Z repeat within 1e-3 of their amplitudes from the third cycle
    on (measured 1.9e-4) and the rings repeat (4.6e-4)."""
    drifting, reconnected = [], []
    _flapping_rectangle(200, None, step_results=drifting)
    _flapping_rectangle(200, 1.0, step_results=reconnected)
    ends = np.array([r.gamma[0][-1, 0] for r in drifting[39::40]])
    ends_reconnected = np.array([r.gamma[0][-1, 0] for r in reconnected[39::40]])
    assert np.all(ends[1:] > 5.0 * np.abs(ends_reconnected[1:])) and np.all(np.diff(ends) > 0.0)
    means, amplitude = _cycle_means(drifting)
    drift = np.abs(means[-1, 0] - means[-2, 0]) / amplitude[0]
    means, amplitude = _cycle_means(reconnected)
    assert np.all(np.abs(np.diff(means[2:], axis=0))[:, [0, 2]] < 1e-3 * amplitude[[0, 2]])
    assert drift > 5.0 * np.abs(np.diff(means[2:, 0])).max() / amplitude[0]
    ends = np.array([r.gamma[0][-1] for r in reconnected[39::40]])
    assert np.abs(ends[-1] - ends[-2]).max() < 1e-3 * np.abs(ends[-1]).max()


def test_a_truncated_sheet_drops_the_lines_of_what_it_drops():
    """When the sheet's oldest ring is dropped (max_wake_rows), the circulation it carried (all shed before it) comes
    off every ring of the chain it closed, the sheet's, the wake's and the wing's stored ones, instead of staying
    behind lumped into the new oldest ring's far segment: at the first step that drops one, the stored rings are those
    the step would have stored untruncated less the dropped ring's strength."""
    rows = 6
    before = {}

    def capture(solver):
        sheet, surf = solver._pending.sheets[0], solver.surfaces[0]
        if before or sheet is None or sheet.natural().shape[0] <= rows or not np.any(sheet.shed != 0.0):
            return  # a step that sheds nothing merges its sheet's two newest rings (compact_sheet): nothing to drop
        g_bound = solver._pending.strengths[0][0] + sheet.offset
        before.update(sheet=sheet.natural(), wake=np.concatenate([g_bound[-1:], surf.wake_gamma])[:rows],
                      wing=g_bound, step=solver.steps)

    _flapping_rectangle(60, None, max_wake_rows=rows, before_commit=capture)
    assert before, "no step dropped a sheet ring"
    after = _flapping_rectangle(before["step"] + 1, None, max_wake_rows=rows).surfaces[0]  # just after that step
    dropped = before["sheet"][0]
    assert np.abs(dropped).max() > 1e-3
    np.testing.assert_allclose(after.lev_gamma, before["sheet"][1:] - dropped, rtol=0, atol=1e-12)
    np.testing.assert_allclose(after.wake_gamma, before["wake"] - dropped, rtol=0, atol=1e-12)
    np.testing.assert_allclose(after.gamma_history[-1], before["wing"] - dropped, rtol=0, atol=1e-12)


def test_a_rung_and_the_wake_segment_it_shares_grow_one_core():
    """With cores that grow with age and strength (Lamb-Oseen with Squire's eddy viscosity, cfd.biot_savart.
    aged_regularisation), a rung's spanwise segment on a wake row and the wake's own segment there are one vortex:
    both take the core of the stored (whole) segment's strength, not each its own part's, in the velocity the solver
    induces at free points too (the wake's convection)."""
    wing = build_wing_lattice("rectangle", 0.15, 0.08, 4, 8, "uniform", "uniform")
    motion = WingKinematics.sinusoid(10.0, np.radians(30.0))
    growth = dict(core_viscosity=1.5e-5, core_eddy_coefficient=6.5e-5)
    solver = UVLMSolver([(4, 8)], UVLMOptions(
        freestream=freestream(5.0, np.radians(4.0)), density=1.225, core_radius=0.002, wake="free", symmetry=True,
        far_field_theta=0.0, shed_fraction=0.25, lesp_critical=0.1, lesp_reconnection_chords=0.5, **growth))
    dt = motion.period / 40
    for k in range(40):
        x, v = motion.right_wing_state(wing, k * dt)
        solver.solve([x], [v], dt)
        if k < 39:
            solver.commit()
    lattice, sheet = solver._pending.lattices[0], solver._pending.sheets[0]
    points, rings, ages, core = sheet.rungs
    flat = points.reshape(-1, 3)
    rung_eps = aged_regularisation(*(np.ascontiguousarray(flat[:, i]) for i in range(3)), 9, 0.002, ages, core,
                                   lattice_strengths(rings, 9)[1], *growth.values())[0].reshape(-1, 9)[0::2, :8]
    wake_eps = aged_regularisation(lattice.x, lattice.y, lattice.z, 9, 0.002, lattice.age, lattice.core_span,
                                   solver._pending.strengths[0][2], *growth.values())[0].reshape(-1, 9)[:, :8]
    rows = [int(np.argmin(np.abs(solver.surfaces[0].wake_age - a))) + lattice.nc + 1 for a in ages[0::2]]
    assert len(rows) > 10
    np.testing.assert_allclose(rung_eps, wake_eps[rows], rtol=1e-12, atol=0.0)
    # their own parts' strengths would give other cores
    own = aged_regularisation(*(np.ascontiguousarray(flat[:, i]) for i in range(3)), 9, 0.002, ages,
                              *lattice_strengths(rings, 9), *growth.values())[0].reshape(-1, 9)[0::2, :8]
    assert np.abs(own / rung_eps - 1.0).max() > 1e-3
    # and the solver's velocity at the free points uses those cores: direct sums with the shared cores match it to
    # round-off, with each part's own cores they do not
    g_s, g_c = solver._pending.strengths[0][1:]
    sheet_g = sheet.strengths()
    rung_g = lattice_strengths(rings, 9)
    rung_xyz = tuple(np.ascontiguousarray(flat[:, i]) for i in range(3))
    targets = np.concatenate([lattice.points[lattice.nc + 2:lattice.nc + 30:3].reshape(-1, 3),
                              sheet.points[:-1].reshape(-1, 3)])

    def direct(shared):
        # the Kutta-tied rings' cores (the trailing edge's and the sheet's) as tests/cfd/test_core_growth.py checks
        # them; the rungs' shared or their own
        total = np.zeros_like(targets)
        for xyz, age, (span, chord), cores in (
                ((lattice.x, lattice.y, lattice.z), lattice.age, (g_s, g_c),
                 (lattice.core_span if shared else g_s, lattice.core_chord)),
                ((sheet.x, sheet.y, sheet.z), sheet.field_age, sheet_g, (sheet.core_span, sheet.core_chord)),
                (rung_xyz, ages, rung_g, (core if shared else rung_g[0], rung_g[1]))):
            eps = aged_regularisation(*xyz, 9, 0.002, age, *cores, *growth.values())
            total += regularised_velocity(targets, *xyz, span, chord, *eps, 9, True)
        return total

    induced = solver.induced_velocity(targets)
    scale = np.abs(induced).max()
    assert np.abs(induced - direct(True)).max() < 1e-12 * scale
    assert np.abs(induced - direct(False)).max() > 1e-6 * scale



def test_a_step_that_sheds_nothing_does_not_grow_the_reconnected_sheet():
    """cfd.uvlm._Sheet.natural: with reconnection the tied ring is stored as the last ring plus what the step shed, so a
    step that sheds nothing repeats the last ring bitwise and compact_sheet merges them: the sheet does not grow (as
    tied - offset + offset, 1e-17 off, it grew in 1 of 22 quiet steps of this run: found in a review)."""
    seen = []  # per step: (whether it shed nothing, the sheet's rings before its commit)

    def record(solver):
        sheet = solver._pending.sheets[0]
        quiet = sheet is not None and sheet.known_gamma.shape[0] > 0 and not np.any(sheet.shed != 0.0)
        seen.append((quiet, solver.surfaces[0].lev_gamma.shape[0]))

    _flapping_rectangle(120, 2.0, before_commit=record)
    quiet_steps = [k for k in range(len(seen) - 1) if seen[k][0]]
    assert len(quiet_steps) >= 10
    grew = [(k, seen[k][1], seen[k + 1][1]) for k in quiet_steps if seen[k + 1][1] > seen[k][1]]
    assert not grew, grew
