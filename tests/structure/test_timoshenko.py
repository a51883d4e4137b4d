"""Timoshenko element: static exactness for end loads, matrices against their sources."""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from beams import straight_rod
from structure import timoshenko as tim
from structure.sections import Material, circular, rectangle

# carbon rod, short and thick so shear deformation is a visible part of the deflection
MAT = Material(E=150e9, G=5e9, density=1600.0)
SEC = circular(4e-3, MAT.poisson)
L = 0.03


def _static(model, loads):
    u = spla.spsolve(model.K_free.tocsc(), model.restrict(loads))
    return model.expand(u)


@pytest.mark.parametrize("count", [1, 2, 10])
def test_tip_load_exact_for_end_loads(count):
    """Cantilever tip deflection PL^3/(3EI) + PL/(kGA) (Timoshenko & Gere, Mechanics of Materials; shear term
    by the shear coefficient).  The IIE stiffness is the exact flexibility inverse, so 1e-10 with any mesh."""
    model = straight_rod(L, count, SEC, MAT)
    P = 2.0
    for comp, inertia, k in ((2, SEC.Iy, SEC.kz), (0, SEC.Iz, SEC.ky)):
        f = np.zeros((count + 1, 6))
        f[-1, comp] = P
        u = _static(model, f)
        ref = P * L**3 / (3 * MAT.E * inertia) + P * L / (k * MAT.G * SEC.area)
        assert abs(u[-1, comp] / ref - 1) < 1e-10


@pytest.mark.parametrize("slenderness", [1e2, 1e4])
def test_no_shear_locking_in_slender_rods(slenderness):
    """Shear locking shows where Phi = 12 EI / (kGA L^2) -> 0: a locking element (e.g. linear interpolation
    with full integration) then gives a tip deflection smaller than Euler-Bernoulli's by orders of magnitude.
    One element of a rod with L/D = 100 and 10^4 must still give PL^3/(3EI) + PL/(kGA) (Timoshenko & Gere)
    to round-off (1e-8: the condition number of K grows as (L/D)^2)."""
    length = slenderness * 4e-3
    model = straight_rod(length, 1, SEC, MAT)
    f = np.zeros((2, 6))
    f[-1, 2] = 1e-3
    u = _static(model, f)
    ref = 1e-3 * length**3 / (3 * MAT.E * SEC.Iy) + 1e-3 * length / (SEC.kz * MAT.G * SEC.area)
    assert abs(u[-1, 2] / ref - 1) < 1e-8


@pytest.mark.parametrize("count", [1, 2, 10])
def test_tip_torque_and_axial_load(count):
    """Twist T L/(G J) and extension P L/(E A), exact (linear fields)."""
    model = straight_rod(L, count, SEC, MAT)
    f = np.zeros((count + 1, 6))
    f[-1, 4] = 0.3  # torque about the rod axis (y)
    f[-1, 1] = 5.0  # axial force
    u = _static(model, f)
    assert abs(u[-1, 4] / (0.3 * L / (MAT.G * SEC.J)) - 1) < 1e-10
    assert abs(u[-1, 1] / (5.0 * L / (MAT.E * SEC.area)) - 1) < 1e-10


def test_rectangular_strip_bends_about_both_axes():
    """A strip rotated so its thin direction is global x: deflections follow the two second moments."""
    mat = MAT
    sec = rectangle(6e-3, 1e-3, mat.poisson)
    count = 3
    # orientation (1, 0, 0): local z' = global x (thickness direction)
    model = straight_rod(L, count, sec, mat, orientation=(1.0, 0.0, 0.0))
    for comp, inertia in ((0, sec.Iy), (2, sec.Iz)):
        f = np.zeros((count + 1, 6))
        f[-1, comp] = 1.0
        u = _static(model, f)
        ref = L**3 / (3 * mat.E * inertia) + L / (sec.ky * mat.G * sec.area)
        assert abs(u[-1, comp] / ref - 1) < 1e-10


def test_stiffness_is_the_strain_energy_of_the_shape_functions():
    """Przemieniecki's closed form equals int [EI theta'^2 + kGA (w' - theta)^2] dx of the IIE shapes
    (Friedman & Kosmatka 1993), checked by quadrature in the x'-y' plane (v, theta_z)."""
    length = np.array([0.02])
    E, G, A, I, k = 150e9, 5e9, 1e-5, 2e-11, 0.85
    phi_y, phi_z = tim.shear_parameters(length, E * I, E * I, k * G * A, k * G * A)
    K = tim.stiffness_local(length, E * A, E * I, E * I, G * 2 * I, k * G * A, k * G * A)[0]
    xi = np.linspace(0, 1, 2001)
    Nt, Nr, dNt = tim.interpolation(xi, length, phi_y, phi_z)
    # rotation slope by finite differences of the quadratic rotation shapes (exact for quadratics with centred steps)
    dtheta = np.gradient(Nr[0, :, 2, :], xi * length[0], axis=0, edge_order=2)
    gamma = dNt[0, :, 1, :] - Nr[0, :, 2, :]
    integrand = E * I * dtheta[:, :, None] * dtheta[:, None, :] + k * G * A * gamma[:, :, None] * gamma[:, None, :]
    Kq = np.trapezoid(integrand, xi * length[0], axis=0)
    idx = [1, 5, 7, 11]
    # rtol 1e-5: the trapezoidal rule on 2001 points errs by about h^2 / 12 = 2e-8 of the
    # integrand's curvature scale, the edge-order-2 gradient by a similar amount
    assert np.allclose(Kq[np.ix_(idx, idx)], K[np.ix_(idx, idx)], rtol=1e-5, atol=1e-6 * np.abs(K).max())
    # shear strain is uniform along the element (the IIE property): gamma' = 0
    assert np.allclose(np.ptp(gamma, axis=0), 0.0, atol=1e-9)


def test_mass_reduces_to_the_classic_consistent_matrix():
    """Phi -> 0 and no rotary inertia: rho A L / 420 [156, 22L, 54, -13L; 4L^2, 13L, -3L^2; ...]
    (Przemieniecki 1968, ch. 11); axial block rho A L / 6 [2, 1; 1, 2]."""
    length = np.array([0.05])
    rho, A = 1600.0, 1e-6
    mt, mr = tim.mass_local(length, np.array([rho * A]), np.zeros((1, 3)), np.zeros((1, 2)),
                            np.array([0.0]), np.array([0.0]))
    Lm = length[0]
    ref = rho * A * Lm / 420 * np.array([[156, 22 * Lm, 54, -13 * Lm], [22 * Lm, 4 * Lm**2, 13 * Lm, -3 * Lm**2],
                                           [54, 13 * Lm, 156, -22 * Lm], [-13 * Lm, -3 * Lm**2, -22 * Lm, 4 * Lm**2]])
    idx = [1, 5, 7, 11]
    assert np.allclose(mt[0][np.ix_(idx, idx)], ref, rtol=1e-12, atol=1e-12 * ref.max())
    assert np.allclose(mt[0][np.ix_([0, 6], [0, 6])], rho * A * Lm / 6 * np.array([[2, 1], [1, 2]]), rtol=1e-12)
    assert np.abs(mr).max() == 0.0


def _closed_form_timoshenko_mass(L, phi, mass, rotary):
    """The shear-deformable beam's consistent mass in one bending plane, (v_a, theta_a, v_b, theta_b) with theta =
    dv/dx, in closed form: translational rho A L / (1 + Phi)^2 [13/35 + 7 Phi/10 + Phi^2/3, ...] and rotary rho I /
    ((1 + Phi)^2 L) [6/5, (1/10 - Phi/2) L, ...] (Przemieniecki 1968, sec. 11.4; the same entries in Friedman &
    Kosmatka 1993 for the interdependent interpolation element), written out here independently of the element's
    shape functions and quadrature."""
    f, p = 1.0 / (1.0 + phi) ** 2, phi
    t11, t13 = 13 / 35 + 7 * p / 10 + p**2 / 3, 9 / 70 + 3 * p / 10 + p**2 / 6
    t12, t14 = (11 / 210 + 11 * p / 120 + p**2 / 24) * L, -(13 / 420 + 3 * p / 40 + p**2 / 24) * L
    t22, t24 = (1 / 105 + p / 60 + p**2 / 120) * L**2, -(1 / 140 + p / 60 + p**2 / 120) * L**2
    mt = mass * L * f * np.array([[t11, t12, t13, t14], [t12, t22, -t14, t24],
                                  [t13, -t14, t11, -t12], [t14, t24, -t12, t22]])
    r12, r22, r24 = (1 / 10 - p / 2) * L, (2 / 15 + p / 6 + p**2 / 3) * L**2, (-1 / 30 - p / 6 + p**2 / 6) * L**2
    mr = rotary / L * f * np.array([[6 / 5, r12, -6 / 5, r12], [r12, r22, -r12, r24],
                                    [-6 / 5, -r12, 6 / 5, -r12], [r12, r24, -r12, r22]])
    return mt, mr


@pytest.mark.parametrize("phi_y, phi_z", [(0.3, 1.7), (4.0, 0.05)])
def test_mass_is_the_closed_form_shear_deformable_matrix(phi_y, phi_z):
    """Phi != 0 (the test above checks Phi = 0 only): both bending planes' translational and rotary blocks equal
    Przemieniecki's closed form to round-off (the element integrates its own shape functions by Gauss quadrature:
    an error in a shape function's Phi terms, the quadrature or a plane's sign convention, theta_y = -dw/dx, would
    show here), and the planes take their own Phi and rotary inertia (i_z with v, i_y with w)."""
    length = np.array([0.07])
    m_len, inertia = 0.21, np.array([3e-6, 5e-6, 2e-6])  # kg/m; kg m^2/m about x', y', z'
    mt, mr = tim.mass_local(length, np.array([m_len]), inertia[None, :], np.zeros((1, 2)),
                            np.array([phi_y]), np.array([phi_z]))
    Lm = length[0]
    sign = np.outer(tim._SIGN_Z, tim._SIGN_Z)
    for idx, phi, rotary, s in ((tim._XY, phi_y, inertia[2], 1.0), (tim._XZ, phi_z, inertia[1], sign)):
        ref_t, ref_r = _closed_form_timoshenko_mass(Lm, phi, m_len, rotary)
        block = np.ix_(idx, idx)
        assert np.allclose(mt[0][block], s * ref_t, rtol=1e-12, atol=1e-13 * np.abs(ref_t).max())
        assert np.allclose(mr[0][block], s * ref_r, rtol=1e-12, atol=1e-13 * np.abs(ref_r).max())
    # torsion: the polar inertia i_x linear between the nodes, i_x L / 6 [2, 1; 1, 2]
    assert np.allclose(mr[0][np.ix_([3, 9], [3, 9])], inertia[0] * Lm / 6 * np.array([[2, 1], [1, 2]]), rtol=1e-12)


def test_geometric_stiffness_classic_limit():
    """Phi = 0: N/(30 L) [36, 3L, -36, 3L; 4L^2, -3L, -L^2; ...], the consistent geometric stiffness of the
    Hermite beam (Przemieniecki 1968, ch. 15; Cook, Malkus, Plesha & Witt 2002, ch. 18)."""
    length = np.array([0.04])
    kg = tim.geometric_stiffness_local(length, np.array([0.0]), np.array([0.0]))[0]
    Lm = length[0]
    ref = 1 / (30 * Lm) * np.array([[36, 3 * Lm, -36, 3 * Lm], [3 * Lm, 4 * Lm**2, -3 * Lm, -Lm**2],
                                     [-36, -3 * Lm, 36, -3 * Lm], [3 * Lm, -Lm**2, -3 * Lm, 4 * Lm**2]])
    idx = [1, 5, 7, 11]
    assert np.allclose(kg[np.ix_(idx, idx)], ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


def test_element_matrices_symmetric_and_rigid_body_free():
    """K annihilates the six rigid motions of an arbitrarily oriented element; M gives the rod mass for any
    translation (Newton: rho A L)."""
    rng = np.random.default_rng(1)
    xa, xb = rng.normal(size=(1, 3)), rng.normal(size=(1, 3))
    length, R = tim.local_frames(xa, xb, rng.normal(size=3))
    assert np.allclose(R[0] @ R[0].T, np.eye(3), atol=1e-14)
    E, G, A, I = 1e11, 4e10, 1e-6, 1e-13
    phi_y, phi_z = tim.shear_parameters(length, E * I, E * 2 * I, 0.9 * G * A, 0.8 * G * A)
    K = tim.to_global(tim.stiffness_local(length, E * A, E * I, E * 2 * I, G * 3 * I, 0.9 * G * A, 0.8 * G * A), R)[0]
    mt, mr = tim.mass_local(length, 1600.0 * A, 1600.0 * np.array([3 * I, I, 2 * I]), np.zeros(2), phi_y, phi_z)
    M = tim.to_global(mt + mr, R)[0]
    assert np.allclose(K, K.T, rtol=0, atol=1e-12 * np.abs(K).max())
    assert np.allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
    nodes = np.vstack([xa, xb])
    from structure.model import rigid_body_vectors

    Rb = rigid_body_vectors(nodes, origin=rng.normal(size=3))
    assert np.abs(K @ Rb).max() < 1e-9 * np.abs(K).max()
    for k in range(3):
        assert Rb[:, k] @ M @ Rb[:, k] == pytest.approx(1600.0 * A * length[0], rel=1e-12)
