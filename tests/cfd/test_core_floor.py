"""The floor on the free vortices' cores ([aero] vortex_core_cfl; cfd.biot_savart.strength_floor, cfd/uvlm.py): every
free segment with rc^2 >= |Gamma| dt / (2 pi C), so that a point inside a core turns by at most C radians in a step
(the Lagrangian CFL condition of an explicit vortex convection). Checked: the kernel raises only the cores below the
floor, row by row; the turn per step inside a strong filament's core is C, where the fixed core turned points by 796
radians a step; an inactive floor changes no load; and in slow flight with leading-edge shedding it keeps the bird wing
finite where the fixed core blows up."""

import math
import tomllib

import numpy as np
import pytest

from cfd.biot_savart import lattice_regularisation, lattice_strengths, regularised_velocity_serial, strength_floor
from cfd.geometry import build_wing_lattice
from cfd.kinematics import WingKinematics, freestream
from cfd.uvlm import UVLMOptions, UVLMSolver

pytestmark = pytest.mark.usefixtures("one_numba_thread")


def _ring(gamma):
    """One ring 1 m x 2 m in z = 0, its leading segment along y through the origin: (x, y, z), g_span, g_chord."""
    vertices = np.array([[[0.0, -1.0, 0.0], [0.0, 1.0, 0.0]], [[1.0, -1.0, 0.0], [1.0, 1.0, 0.0]]]).reshape(-1, 3)
    return tuple(np.ascontiguousarray(vertices[:, k]) for k in range(3)), *lattice_strengths(np.array([[gamma]]), 2)


def test_the_kernel_raises_only_the_cores_below_the_floor_row_by_row():
    """eps = rc^2 |l|^2 / 2: with K = 1e-4 s on the first row only, the ring's leading (spanwise, 2 m, Gamma = 2)
    segment gets rc^2 = 2e-4 (eps = 4e-4), its trailing one keeps rc = 1 mm; the chordwise ones (1 m) start on row 0
    with the chordwise K = 3e-4 s: rc^2 = 6e-4; a core already above the floor is kept."""
    xyz, g_span, g_chord = _ring(2.0)
    eps_s, eps_c = lattice_regularisation(*xyz, 2, 0, 1e-3, 1e-3)
    strength_floor(*xyz, 2, np.array([1e-4, 0.0]), np.array([3e-4, 0.0]), g_span, g_chord, eps_s, eps_c)
    assert eps_s[0] == pytest.approx(0.5 * 2e-4 * 4.0, rel=1e-12) and eps_s[2] == pytest.approx(0.5 * 1e-6 * 4.0)
    assert eps_c[0] == pytest.approx(0.5 * 6e-4, rel=1e-12) and eps_c[1] == pytest.approx(0.5 * 6e-4, rel=1e-12)
    big = lattice_regularisation(*xyz, 2, 0, 0.1, 0.1)
    kept = (big[0].copy(), big[1].copy())
    strength_floor(*xyz, 2, np.full(2, 1e-4), np.full(2, 1e-4), g_span, g_chord, *big)
    np.testing.assert_array_equal(big[0], kept[0])
    np.testing.assert_array_equal(big[1], kept[1])


def test_a_point_inside_a_strong_core_turns_by_at_most_c_radians_a_step():
    """A filament of 2 m^2/s with a 1 mm core turns a point 10 um from its axis by 796 radians in a step of 2.5 ms
    (the solid-body rate Gamma / (2 pi rc^2) of its core): explicit Euler flings it off. With the floor of C = 1 the
    core is 28 mm and the largest turn per step over 10 um to 5 cm, (v(+r) - v(-r)) dt / 2r (the other segments'
    uniform part cancelled), is C within 0.1 %."""
    xyz, g_span, g_chord = _ring(2.0)
    dt, C = 2.5e-3, 1.0
    r = np.geomspace(1e-5, 0.05, 200)
    points = np.concatenate([np.column_stack([0 * r, 0 * r, r]), np.column_stack([0 * r, 0 * r, -r])])

    def turn(eps):
        v = regularised_velocity_serial(points, *xyz, g_span, g_chord, *eps, 2, False)
        return (np.abs(v[:200, 0] - v[200:, 0]) / (2.0 * r) * dt).max()

    fixed = lattice_regularisation(*xyz, 2, 0, 1e-3, 1e-3)
    assert turn(fixed) > 700.0
    floored = lattice_regularisation(*xyz, 2, 0, 1e-3, 1e-3)
    k = np.full(2, dt / (2.0 * math.pi * C))
    strength_floor(*xyz, 2, k, k, g_span, g_chord, *floored)
    assert turn(floored) == pytest.approx(C, rel=1e-3)


def _flapping_forces(core_cfl):
    """The standard flapping wing (4 x 8 panels, free wake, 2 mm cores) over 60 steps: forces (60, 3) [N]."""
    wing = build_wing_lattice("rectangle", 0.15, 0.08, 4, 8, "uniform", "uniform")
    motion = WingKinematics.sinusoid(10.0, np.radians(30.0))
    opt = UVLMOptions(freestream=freestream(5.0, np.radians(4.0)), density=1.225, core_radius=2e-3, wake="free",
                      symmetry=True, far_field_theta=0.0, shed_fraction=0.25, core_cfl=core_cfl)
    solver = UVLMSolver([(4, 8)], opt)
    dt = motion.period / 40
    forces = []
    for k in range(60):
        x, v = motion.right_wing_state(wing, k * dt)
        forces.append(solver.step([x], [v], dt).force)
    return np.array(forces)


def test_an_inactive_floor_changes_no_load_and_an_active_one_changes_them_a_little():
    """C = 1e9 puts the floor far below every 2 mm core: the loads are the fixed cores' to round-off (1e-12 of their
    amplitude; the floored sums go through the regularised kernels instead of the fused ones). C = 1 gives the
    young wake's strong segments cores of 5-10 mm: the loads move, by less than a tenth of their amplitude."""
    plain = _flapping_forces(None)
    amplitude = np.ptp(plain, axis=0).max()
    np.testing.assert_allclose(_flapping_forces(1e9), plain, rtol=0, atol=1e-12 * amplitude)
    moved = np.abs(_flapping_forces(1.0) - plain).max()
    assert 1e-4 * amplitude < moved < 0.1 * amplitude


@pytest.mark.slow
def test_slow_flight_with_leading_edge_shedding_ends_finite_with_the_floor():
    """The bird wing at 2 m/s and 25 degrees with leading_edge = "lesp" and a 10 mm core: the strong young sheet and
    the wing's bound vortices turn the free vertices in their cores by several radians a step, and the run blows up
    (measured: step 267, cycle 7; it stops with the solver's divergence message, exit 1); with vortex_core_cfl = 1
    it runs its 10 cycles with finite loads (measured: cycle change 0.047, not periodic; docs/fidelity.md)."""
    from casedata import CASES
    from fsi.aero_runs import run_aero
    from fsi.case import parse_case
    from fsi.errors import StageError

    def case(**aero):
        data = tomllib.loads((CASES / "bird-wing.toml").read_text())
        data["flight"].update(velocity=2.0, angle_of_attack_deg=25.0)
        data["aero"].update(leading_edge="lesp", vortex_core_radius=0.01, **aero)
        return parse_case(data, CASES / "bird-wing.toml")

    with pytest.raises(StageError, match="diverged") as error:
        run_aero(case())
    assert error.value.exit_status == 1 and "vortex_core_cfl" in str(error.value)
    run = run_aero(case(vortex_core_cfl=1.0))
    assert run.cycles == 10 and np.all(np.isfinite(run.all_forces)) and math.isfinite(run.cycle_change)
    assert np.abs(run.all_forces[-40:, 2]).max() < 20.0  # no runaway: the cycle's vertical force amplitude is ~6 N
