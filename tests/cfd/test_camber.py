"""Camber on few chordwise panels (cfd.geometry.collocation_normals): thin-airfoil theory puts a parabolic camber
line's zero-lift angle at -2 h/c, so a cambered wing at zero incidence lifts as the flat wing at 2 h/c. On a wing of
aspect ratio 20 (nearly two-dimensional; 16 spanwise panels, prescribed wake, steady) with h/c = 0.03, measured
(2026-12-25): with the normals at the three-quarter points the ratio is 1.0088, 1.0087, 1.0086 and 1.0085 on 4, 6,
12 and 24 uniform chordwise panels; with the panels' own (mid-chord) normals, as before, 0.759, 0.842, 0.926 and
0.967, an error of 1/N of the camber's lift converging to the same 1.0085 (a user's trial: a 5 % arc lifted 12 %
low on 8 panels). The 0.85 % left is the wing's, not the lattice's (it does not move with N): the span loading of
camber and of incidence differ at a finite aspect ratio."""

import numpy as np
import pytest

from cfd.geometry import build_wing_lattice, collocation_normals, panel_area_vectors
from cfd.kinematics import freestream
from cfd.uvlm import UVLMOptions, UVLMSolver

CHORD, SEMI_SPAN, SPEED, CAMBER = 0.1, 1.0, 10.0, 0.03


def _lift_coefficient(nc: int, cambered: bool, alpha: float) -> float:
    wing = build_wing_lattice("rectangle", SEMI_SPAN, CHORD, nc, 16, "uniform", "uniform")
    if cambered:  # z down: the arc bulges up, z = -4 h x (1 - x) with x = 0 at the leading edge, 1 at the trailing
        x = -wing[..., 0] / CHORD
        wing = wing.copy()
        wing[..., 2] -= 4.0 * CAMBER * CHORD * x * (1.0 - x)
    opt = UVLMOptions(freestream=freestream(SPEED, alpha), density=1.0, core_radius=1e-4, wake="prescribed",
                      symmetry=True, shed_fraction=0.25, far_field_theta=0.0)
    solver = UVLMSolver([(nc, 16)], opt)
    for _ in range(40 * nc):  # 40 chords of travel: steady
        result = solver.step([wing], [np.zeros_like(wing)], CHORD / (nc * SPEED))
    X, _, Z = result.force
    return float((-Z * np.cos(alpha) + X * np.sin(alpha)) / (0.5 * SPEED**2 * 2.0 * SEMI_SPAN * CHORD))


@pytest.mark.parametrize("nc", [4, 12])
def test_camber_lifts_as_thin_airfoil_theory_says_on_any_chordwise_panels(nc):
    ratio = _lift_coefficient(nc, True, 0.0) / _lift_coefficient(nc, False, 2.0 * CAMBER)
    # the finite wing's own 0.85 % (module docstring), and N-independence to 1e-3 (measured 2e-4 from 4 to 24)
    assert ratio == pytest.approx(1.0085, abs=1e-3)


def test_the_normals_are_the_panels_own_on_a_flat_wing_and_the_arcs_at_three_quarters():
    flat = build_wing_lattice("rectangle", 0.2, 0.08, 5, 4, "cosine", "uniform")
    area = panel_area_vectors(flat)
    np.testing.assert_allclose(collocation_normals(flat), area / np.linalg.norm(area, axis=-1)[..., None],
                               atol=1e-15)
    arc = flat.copy()
    x = -arc[..., 0] / 0.08
    arc[..., 2] -= 4.0 * CAMBER * 0.08 * x * (1.0 - x)
    n = collocation_normals(arc)
    xc = (x[:-1] + 0.75 * (x[1:] - x[:-1]))[:, :-1]  # the three-quarter points (cosine spacing)
    slope = 4.0 * CAMBER * (1.0 - 2.0 * xc)  # dz/dX, X = -x c the body's forward axis: the surface z = f(X)
    exact = np.stack([slope, np.zeros_like(slope), -np.ones_like(slope)], axis=-1) / np.sqrt(1.0 + slope**2)[..., None]
    np.testing.assert_allclose(n[:-1], exact[:-1], atol=2e-4)  # the interpolation's second-order error
