"""The downwash behind a steady elliptic wing: UVLM against lifting-line theory.

A horizontal tail sits in the wing's downwash (issue 11); the UVLM must predict it. Reference:
Prandtl's lifting line of an elliptic wing (Katz & Plotkin, Low-Speed Aerodynamics, 2nd ed.,
sec. 8.1-8.2): a bound vortex on the quarter-chord line, Gamma(y) = Gamma_0 sqrt(1 - (y/s)^2),
and its flat trailing sheet along the freestream, with Gamma_0 from the UVLM's own lift,
L = rho U Gamma_0 pi s / 2. At a point of the sheet's plane a distance x behind the line, the
semi-infinite trailing vortices give the principal-value integral

    w_sheet = -1/(4 pi) PV int K(y0) (1 + x / r) / (y - y0) dy0,   K = -dGamma/dy0,  r^2 = x^2 + (y - y0)^2,

whose 2-D part is 2 w_0 exactly (w_0 = Gamma_0 / (4 s), the downwash at the lifting line, uniform
for the elliptic loading), leaving a regular integral; the bound vortex adds
int Gamma(y0) x / (4 pi r^3) dy0. Both are integrated here (Gauss-Legendre in y0 = s cos phi,
400 points; the result agrees with a sum of 20000 discrete horseshoes to 1e-7), independently
of the solver's kernels. The UVLM's vorticity is spread over the chord, its wake leaves from the
trailing edge (0.05 chords off the sheet's plane at 4 degrees) and its loading is elliptic only
to its spanwise discretisation (24 cosine panels per half span): measured, the UVLM's downwash
is 0.8 % above the lifting line's at the root and 1.4 % below it at 60 % of the span, three and
eight root chords behind; tolerance 2 %. Far behind, the downwash tends to
2 w_0 = 2 C_L U / (pi AR), the classical value that tail-volume estimates use.
"""

import numpy as np
import pytest

from cfd.geometry import build_wing_lattice, panel_areas
from cfd.kinematics import freestream, wind_axes
from cfd.uvlm import UVLMOptions, UVLMSolver
from liftingline import lifting_line_downwash

pytestmark = pytest.mark.usefixtures("one_numba_thread")

U, RHO, ALPHA = 10.0, 1.225, np.radians(4.0)
S, C0 = 0.4, 0.1  # semi-span, root chord of the ellipse [m]: AR = 4 (2 s)^2 / (pi s c0) = 10.2


def test_downwash_behind_an_elliptic_wing_matches_lifting_line_theory():
    wing = build_wing_lattice("ellipse", S, C0, 4, 24, spacing="cosine")
    vinf = freestream(U, ALPHA)
    options = UVLMOptions(freestream=vinf, density=RHO, core_radius=1e-3, wake="prescribed", shed_fraction=0.25,
                          far_field_theta=0.0, symmetry=True)
    solver = UVLMSolver([(4, 24)], options)
    dt = 0.25 * C0 / U
    zero = np.zeros_like(wing)
    for _ in range(240):  # 60 chords of wake: the starting vortex's downwash at the tail is below 1e-4
        result = solver.step([wing], [zero], dt)
    result = solver.solve([wing], [zero], dt)
    lift = float(result.force @ wind_axes(ALPHA)[1])
    gamma0 = 2.0 * lift / (RHO * U * np.pi * S)

    downstream = vinf / np.linalg.norm(vinf)
    normal = np.array([-np.sin(ALPHA), 0.0, np.cos(ALPHA)])  # normal to the stream, down: + downwash
    x_quarter = -0.25 * C0  # the ellipse's straight quarter-chord line (cfd.geometry)
    # Points on the UVLM's wake sheet midway between its discrete filaments (the centres of the wake's rings, where
    # a lattice of filaments best stands for the continuous sheet: nearer one filament the discrete field is not
    # that of a sheet), over the inner 60 % of the span where a tail sits.
    wake, _ = solver.wake(0)
    centres = 0.25 * (wake[1:, 1:] + wake[1:, :-1] + wake[:-1, 1:] + wake[:-1, :-1])
    for distance in (3.0 * C0, 8.0 * C0):
        along = (centres[:, 0, :] - np.array([x_quarter, 0.0, 0.0])) @ downstream
        row = int(np.argmin(np.abs(along - distance)))
        points = centres[row][centres[row][:, 1] < 0.6 * S]
        behind = (points - np.array([x_quarter, 0.0, 0.0])) @ downstream
        uvlm = solver.induced_velocity(points) @ normal
        theory = np.array([lifting_line_downwash(b, np.array([yy]), gamma0, S)[0] for b, yy in zip(behind, points[:, 1])])
        np.testing.assert_allclose(uvlm, theory, rtol=0.02)

    # far behind: twice the lifting line's own downwash, 2 C_L / (pi AR) U
    area = 2.0 * panel_areas(wing).sum()
    cl = lift / (0.5 * RHO * U**2 * area)
    far = lifting_line_downwash(1e4 * S, np.array([0.0, 0.3 * S]), gamma0, S)
    np.testing.assert_allclose(far / U, 2.0 * cl / (np.pi * (2.0 * S) ** 2 / area), rtol=2e-3)
