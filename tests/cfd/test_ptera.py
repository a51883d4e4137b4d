"""Against an independent engine: Ptera Software 5.1.0 (camUrban/PteraSoftware, a validated Python UVLM for flapping
wings), run on the same wing by a cross-checking session (tests/data/ptera_flapping_rectangle.csv names the setup;
docs/verification.md gives the whole comparison).

Steady flow: both solve the same discrete problem (vortex rings on the quarter-chord lines, no penetration at the
three-quarter-chord points, the Kutta condition through the trailing-edge ring), so Ptera's steady ring solver and
this lattice, marched to its steady state, agree to the march's convergence (measured CL 0.25193 against 0.25192,
CDi 0.005207 against 0.005205): 0.1 %. Flapping: the engines differ in their time discretisation (Ptera takes the
surface's velocity by a backward difference over the step, half a step late, and a first-order dGamma/dt) and in
Ptera's vortex core on the bound rings, which moved the comparison by 2-7 % on 80 steps per cycle and on a 12 x 24
lattice (docs/verification.md); on this case the cycle means and the lift's first harmonic agree within 0.6 %
(measured: mean lift -0.48 %, thrust -0.58 %, lift amplitude -0.13 %; partly the cancelling of those differences),
asserted within 2 %. The lift's first harmonic here peaks 8.7 degrees (a step is 9) before Ptera's, whose surface
velocities lag by half a step: asserted within 1.5 steps, which a motion a quarter cycle off (90 degrees) fails."""

from pathlib import Path

import numpy as np
import pytest

from cfd.geometry import build_tail_lattice, build_wing_lattice
from cfd.kinematics import WingKinematics, freestream, wind_axes
from cfd.uvlm import UVLMOptions, UVLMSolver

DATA = Path(__file__).resolve().parents[1] / "data" / "ptera_flapping_rectangle.csv"
U, ALPHA, RHO, SEMI, CHORD = 5.0, np.radians(4.0), 1.225, 0.15, 0.08
AREA = 2.0 * SEMI * CHORD


def _solver(nc, ns, *others):
    """The solver of the wing (nc x ns panels) and the ``others`` surfaces' (nc, ns), and the wing's lattice."""
    options = UVLMOptions(freestream=freestream(U, ALPHA), density=RHO, core_radius=1e-3, wake="prescribed",
                          symmetry=True, shed_fraction=0.25, far_field_theta=0.0)
    return UVLMSolver([(nc, ns), *others], options), build_wing_lattice("rectangle", SEMI, CHORD, nc, ns)


def _wind(force):
    thrust_dir, lift_dir = wind_axes(ALPHA)
    return float(force @ lift_dir), float(force @ thrust_dir)


def test_steady_coefficients_agree_with_pteras_steady_ring_solver():
    solver, wing = _solver(6, 12)
    dt = CHORD / (6 * U)  # a panel's travel per step: the wake's rows on the lattice's own spacing
    for _ in range(400):
        result = solver.step([wing], [np.zeros_like(wing)], dt)
    lift, thrust = _wind(result.force)
    q = 0.5 * RHO * U ** 2 * AREA
    assert lift / q == pytest.approx(0.25192, rel=1e-3)
    assert -thrust / q == pytest.approx(0.005205, rel=1e-3)


def test_flapping_cycle_agrees_with_ptera():
    rows = [line for line in DATA.read_text().splitlines() if line and not line.startswith("#")]
    assert rows[0] == "step,lift_N,thrust_N"
    reference = np.loadtxt(rows[1:], delimiter=",")
    solver, wing = _solver(6, 12)
    motion = WingKinematics.sinusoid(10.0, np.radians(30.0))
    dt = motion.period / 40
    history = []
    for k in range(120):
        x, v = motion.right_wing_state(wing, k * dt)
        history.append(_wind(solver.step([x], [v], dt).force))
    lift, thrust = np.array(history[-40:]).T
    ptera_lift, ptera_thrust = reference[:, 1], reference[:, 2]
    assert np.array_equal(reference[:, 0], np.arange(80, 120))
    assert lift.mean() == pytest.approx(ptera_lift.mean(), rel=0.02)
    assert thrust.mean() == pytest.approx(ptera_thrust.mean(), rel=0.02)
    first, ptera_first = np.fft.rfft(lift)[1], np.fft.rfft(ptera_lift)[1]
    assert abs(first) == pytest.approx(abs(ptera_first), rel=0.02)
    lead = np.degrees(np.angle(first / ptera_first))
    assert abs(lead) < 1.5 * 360.0 / 40, lead


def test_a_wing_and_tail_in_steady_flow_agree_with_pteras_steady_ring_solver():
    """The benchmark's wing with a rectangular tail (semi-span 0.08 m, chord 0.05 m, 4 x 4 panels) 0.25 m behind it in
    its plane, both at 0 incidence: Ptera's steady ring solver on the same two surfaces (a cross-checking session,
    2026-12-25; docs/verification.md) gave CL 0.2930532, the wing's lift 0.0931648 N, the tail's 0.0145323 N and the
    moment about the wing's root leading edge -5.53498e-3 N m. Measured here: +0.02, +0.00, +0.17 and +0.12 %. The
    tail alone agrees within 0.02 %; what stays is the two engines' wing-tail interference (the tail 12-15 mm below
    the wing's straight wake in both), 0.1 % of the tail's lift: asserted within 0.1 % (CL, wing) and 0.5 %."""
    tail = build_tail_lattice(0.08, 0.05, 0.05, 0.0, 4, 4) + np.array([-0.25, 0.0, 0.0])
    solver, wing = _solver(6, 12, (4, 4))
    for _ in range(400):
        result = solver.step([wing, tail], [np.zeros_like(wing), np.zeros_like(tail)], CHORD / (6 * U))
    lift, _ = _wind(result.force)
    wing_lift, _ = _wind(2.0 * result.panel_forces[0].reshape(-1, 3).sum(axis=0))  # the right halves, mirrored
    tail_lift, _ = _wind(2.0 * result.panel_forces[1].reshape(-1, 3).sum(axis=0))
    assert lift / (0.5 * RHO * U ** 2 * AREA) == pytest.approx(0.2930532, rel=1e-3)
    assert wing_lift == pytest.approx(0.0931648, rel=1e-3)
    assert tail_lift == pytest.approx(0.0145323, rel=5e-3)
    assert result.moment[1] == pytest.approx(-5.53498e-3, rel=5e-3)
