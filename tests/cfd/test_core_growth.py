"""Vortex cores that grow with the wake's age (cfd.biot_savart.aged_regularisation) in the solver (cfd/uvlm.py).

The newest wake row's spanwise segment is one vortex of net strength w0 - g_TE (the vorticity the trailing edge sheds
in the step) split between two sums: the Kutta-tied ring's far segment (the influence matrix, with the unknown g_TE)
and the known wake's first segment (the right-hand side, w0). Both parts must grow one core, that of the strength
cfd.uvlm.newest_row_strength estimates before the solve; and the wake's convection in the same step must use it too.
"""

import numpy as np

from cfd.biot_savart import (aged_regularisation, lattice_regularisation, lattice_velocity_exact,
                             regularised_velocity)
from cfd.geometry import build_wing_lattice, panel_area_vectors
from cfd.kinematics import WingKinematics, freestream
from cfd.uvlm import UVLMOptions, UVLMSolver, collocation, newest_row_strength

CORE = 0.002
GROWTH = dict(core_viscosity=1.5e-5, core_eddy_coefficient=6.5e-5)  # air; Bhagwat & Leishman's a1 (case default)


def _solved_flapping_rectangle(steps=30):
    """The benchmark-like flapping rectangle (4 x 8 panels, 5 m/s, 4 deg, 10 Hz, 30 deg), growing cores, direct
    sums: ``steps`` committed steps, then one solved and not committed. Returns (solver, vertices, velocities)."""
    wing = build_wing_lattice("rectangle", 0.15, 0.08, 4, 8, "uniform", "uniform")
    motion = WingKinematics.sinusoid(10.0, np.radians(30.0))
    solver = UVLMSolver([(4, 8)], UVLMOptions(
        freestream=freestream(5.0, np.radians(4.0)), density=1.225, core_radius=CORE, wake="free", symmetry=True,
        far_field_theta=0.0, shed_fraction=0.25, **GROWTH))
    dt = motion.period / 40
    for k in range(steps + 1):
        x, v = motion.right_wing_state(wing, k * dt)
        solver.solve([x], [v], dt)
        if k < steps:
            solver.commit()
    return solver, x, v


def _free_eps(lattice, g_span, g_chord, newest):
    """Independent regularisations of a solve's lattice from vertex row nc on (the Kutta-tied ring, the wake): every
    segment's core grown with its age and its net strength, the newest wake row's with ``newest``; the tied ring's
    chordwise segments with the fixed core (its rows are 0 and one step old, and the influence matrix takes them so)."""
    nc, n_cols = lattice.nc, lattice.n_cols
    xyz = lattice.rows(nc)
    core_span = np.concatenate([np.zeros(n_cols), newest, [0.0], g_span[(nc + 2) * n_cols:]])
    eps_s, eps_c = aged_regularisation(*xyz, n_cols, CORE, lattice.age[nc:], core_span, g_chord[nc * n_cols:],
                                       *GROWTH.values())
    eps_c[:n_cols] = lattice_regularisation(*xyz, n_cols, 0, CORE, CORE)[1][:n_cols]
    return xyz, eps_s, eps_c


def test_the_newest_wake_rows_split_segment_grows_one_core():
    """With growing cores, the solved rings meet the no-penetration condition at every collocation point to round-off
    when the induced velocity is summed independently over the net segments with one core each (the newest wake row's
    from newest_row_strength), and not when that row's known part keeps the core of its own strength w0 (the split
    the solver had before: 7 % too large a core squared there, Squire's eddy viscosity taking |w0| for the shed
    vorticity); the velocity it induces at free points (the wake's convection) takes the same cores."""
    solver, x, v = _solved_flapping_rectangle()
    lattice = solver._pending.lattices[0]
    _, g_s, g_c = solver._pending.strengths[0]
    wake_gamma = solver.surfaces[0].wake_gamma  # the known wake, as stored before the solve
    assert wake_gamma.shape[0] > 20
    newest = newest_row_strength(wake_gamma)
    np.testing.assert_array_equal(newest, wake_gamma[1] - wake_gamma[0])
    nc, n_cols = lattice.nc, lattice.n_cols
    n_wing = (nc + 1) * n_cols

    pts = collocation(x).reshape(-1, 3)
    nrm = panel_area_vectors(x).reshape(-1, 3)
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    v_body = collocation(v).reshape(-1, 3)
    vinf = np.asarray(solver.options.freestream)
    bound = lattice_velocity_exact(pts, *lattice.rows(0, nc + 1), g_s[:n_wing], g_c[:n_wing], n_cols, True)

    def residual(newest_strength):
        xyz, eps_s, eps_c = _free_eps(lattice, g_s, g_c, newest_strength)
        free = regularised_velocity(pts, *xyz, g_s[nc * n_cols:], g_c[nc * n_cols:], eps_s, eps_c, n_cols, True)
        return np.abs(np.einsum("ij,ij->i", vinf - v_body + bound + free, nrm)).max() / np.linalg.norm(vinf)

    assert residual(newest) < 1e-11
    assert residual(wake_gamma[0]) > 1e-7  # the known part's own strength: another core, the condition broken

    # the convection's sum in the same step: the same cores (every segment its net strength's, the newest row's
    # newest_row_strength; the wing's rows are 0 s old and grow nothing)
    targets = lattice.points[nc + 2:nc + 20:2].reshape(-1, 3)
    core_span = g_s.copy()
    core_span[(nc + 1) * n_cols:(nc + 2) * n_cols - 1] = newest
    eps = aged_regularisation(lattice.x, lattice.y, lattice.z, n_cols, CORE, lattice.age, core_span, g_c,
                              *GROWTH.values())
    direct = regularised_velocity(targets, lattice.x, lattice.y, lattice.z, g_s, g_c, *eps, n_cols, True)
    induced = solver.induced_velocity(targets)
    assert np.abs(induced - direct).max() < 1e-12 * np.abs(induced).max()
