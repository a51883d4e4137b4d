"""Natural frequencies of rods against closed forms and the Timoshenko frequency equation."""

import numpy as np
import pytest
import scipy.linalg as la

from scipy.integrate import quad

from beams import dof_fraction, eb_cantilever_modes, straight_rod
from structure.modal import participation, solve_modes
from structure.model import ElementProperties, build_model
from structure.sections import Material, circular

CARBON = Material(E=150e9, G=5e9, density=1600.0)


def _modes_of_type(model, count, components, n_search=40, pairs=False):
    """Frequencies of the first `count` modes living (99 % of their kinetic energy) in `components`.
    pairs: bending of a circular rod, where each frequency is double and the solver may mix the two
    planes; components then holds both planes and every second mode is kept."""
    modes = solve_modes(model.K_free, model.M_free, n_search)
    frac = dof_fraction(model, modes.shapes, components)
    pick = np.flatnonzero(frac > 0.99)
    if pairs:
        omega = modes.omega[pick]
        assert np.allclose(omega[0::2][: omega.size // 2], omega[1::2], rtol=1e-8), "bending modes of a circle are double"
        pick = pick[0::2]
    pick = pick[:count]
    assert pick.size == count, "not enough modes of the asked type"
    return modes.omega[pick]


def test_slender_cantilever_matches_euler_bernoulli():
    """L/D = 200, 20 elements: first four bending frequencies within 0.5 % of Euler-Bernoulli,
    omega_n = (beta_n L)^2 sqrt(EI / (rho A L^4)), beta_n L = 1.8751, 4.6941, 7.8548, 10.9955
    (Blevins, Formulas for Natural Frequency and Mode Shape, table 8-1).  Shear and rotary inertia
    lower them by about (beta r)^2 (1 + E / (k G)) / 2 (Timoshenko's correction; r = D/4): 1e-4 in the
    first mode, 3e-3 in the fourth for this carbon rod (E/G = 30); the rest is discretisation (+)."""
    D, L = 1e-3, 0.2
    sec = circular(D, CARBON.poisson)
    model = straight_rod(L, 20, sec, CARBON)
    omega = _modes_of_type(model, 4, (0, 2, 3, 5), pairs=True)
    beta_l = np.array([1.87510407, 4.69409113, 7.85475744, 10.99554073])
    ref = beta_l**2 * np.sqrt(CARBON.E * sec.Iy / (CARBON.density * sec.area * L**4))
    assert np.max(np.abs(omega / ref - 1)) < 5e-3


def _timoshenko_cantilever_frequencies(L, E, G, rho, A, I, k, count, omega_max):
    """Roots of the clamped-free Timoshenko frequency equation, det of the 2 x 2 boundary block of the
    transfer matrix expm(A(omega) L) of  kGA (w'' - psi') = -rho A omega^2 w,
    EI psi'' + kGA (w' - psi) = -rho I omega^2 psi  (Timoshenko 1921; Huang, J. Appl. Mech. 28 (1961) 579),
    clamped w = psi = 0 at x = 0, shear kGA (w' - psi) = 0 and moment EI psi' = 0 at x = L."""
    kGA = k * G * A

    def det(omega):
        Am = np.array([[0, 1, 0, 0], [-rho * A * omega**2 / kGA, 0, 0, 1], [0, 0, 0, 1],
                       [0, -kGA / (E * I), (kGA - rho * I * omega**2) / (E * I), 0]])
        T = la.expm(Am * L)
        return (T[1, 1] - T[2, 1]) * T[3, 3] - (T[1, 3] - T[2, 3]) * T[3, 1]

    grid = np.linspace(1e-3 * omega_max, omega_max, 600)
    vals = np.array([det(w) for w in grid])
    roots = []
    for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if np.sign(fa) != np.sign(fb):
            from scipy.optimize import brentq

            roots.append(brentq(det, a, b, xtol=1e-12 * b))
        if len(roots) == count:
            break
    return np.array(roots)


def test_stocky_cantilever_matches_timoshenko_frequency_equation():
    """L/D = 5: bending frequencies within 0.3 % of the Timoshenko frequency equation solved above
    (Euler-Bernoulli would be off by 15 % in the first mode and far more in the third).  The margin is the
    discretisation of 40 elements: 2e-5, 3e-4 and 1.2e-3 in the three modes (it falls as h^2)."""
    L, D = 0.05, 0.01
    sec = circular(D, CARBON.poisson)
    model = straight_rod(L, 40, sec, CARBON)
    omega = _modes_of_type(model, 3, (0, 2, 3, 5), n_search=30, pairs=True)
    eb1 = 1.8751**2 * np.sqrt(CARBON.E * sec.Iy / (CARBON.density * sec.area * L**4))
    ref = _timoshenko_cantilever_frequencies(L, CARBON.E, CARBON.G, CARBON.density, sec.area, sec.Iy, sec.kz, 3, 30 * eb1)
    assert ref.size == 3
    assert np.max(np.abs(omega / ref - 1)) < 3e-3
    assert omega[0] < 0.9 * eb1  # shear deformation is really there (0.855 here)


def test_torsional_and_axial_frequencies():
    """Clamped-free rod: omega_n = (2n - 1) pi / (2 L) sqrt(G J / (rho Ip)) in torsion and
    (2n - 1) pi / (2 L) sqrt(E / rho) axially (Blevins, tables 8-16, 8-19).  Linear elements with
    consistent mass overestimate by about (k h)^2 / 24 = 2e-3 for the third mode with 40 elements."""
    L = 0.1
    sec = circular(2e-3, CARBON.poisson)
    model = straight_rod(L, 40, sec, CARBON)
    n = np.arange(1, 4)
    torsion = _modes_of_type(model, 3, (4,), n_search=120)
    axial = _modes_of_type(model, 3, (1,), n_search=120)
    ref_t = (2 * n - 1) * np.pi / (2 * L) * np.sqrt(CARBON.G * sec.J / (CARBON.density * sec.polar))
    ref_a = (2 * n - 1) * np.pi / (2 * L) * np.sqrt(CARBON.E / CARBON.density)
    assert np.max(np.abs(torsion / ref_t - 1)) < 2.5e-3
    assert np.max(np.abs(axial / ref_a - 1)) < 2.5e-3


def _frame_model(rotation=np.eye(3), clamped=(0,)):
    """A small wing-like frame: spar along y, two ribs, a diagonal, shared nodes, skin masses."""
    pts = np.array([[0, 0, 0], [0, 0.1, 0], [0, 0.2, 0], [-0.06, 0.1, 0.002], [-0.04, 0.2, 0.0], [-0.05, 0.0, 0.0]])
    segments = [(0, 1), (1, 2), (1, 3), (2, 4), (5, 3), (0, 5)]
    nodes, elements = [p for p in pts], []
    for a, b in segments:  # 4 elements per segment
        prev = a
        for k in range(1, 4):
            nodes.append(pts[a] + (pts[b] - pts[a]) * k / 4)
            elements.append((prev, len(nodes) - 1))
            prev = len(nodes) - 1
        elements.append((prev, b))
    nodes = np.array(nodes) @ rotation.T
    elements = np.array(elements)
    sec_spar, sec_rib = circular(2e-3, CARBON.poisson), circular(1e-3, CARBON.poisson)
    group = np.array([0 if i < 8 else 1 for i in range(len(elements))])
    props = ElementProperties.from_sections([sec_spar, sec_rib], [CARBON, CARBON], group)
    skin = np.full(len(nodes), 2e-4)
    return build_model(nodes, elements, props, orientation=rotation @ np.array([0.0, 0.0, 1.0]), node_mass=skin,
                       clamped=clamped)


def test_free_free_has_six_rigid_body_modes():
    """An unconstrained frame: six zero eigenvalues (rigid body) to 1e-6 of the first elastic one, in
    omega^2.  (Round-off floor: even the exact rigid vectors give |R^T K R| / R^T M R ~ eps lambda_max,
    lambda_max being the rotary-inertia modes of the short elements; here omega_rigid / omega_7 ~ 3e-6,
    i.e. 1e-11 in omega^2.)  The seventh mode is elastic: well separated."""
    model = _frame_model(clamped=())
    modes = solve_modes(model.K_free, model.M_free, 8)
    lam = np.abs(modes.eigenvalues)
    assert np.all(lam[:6] < 1e-6 * lam[6])
    assert modes.omega[6] > 1.0 and modes.omega[6] < 0.9 * modes.omega[7]
    # the six are the rigid motions: they span the rigid-body vectors
    R = model.rigid_body_vectors()
    coef, *_ = np.linalg.lstsq(modes.shapes[:, :6], R, rcond=None)
    assert np.linalg.norm(modes.shapes[:, :6] @ coef - R) < 1e-6 * np.linalg.norm(R)


def test_rigid_rotation_leaves_frequencies_unchanged():
    """Frame invariance: rotating the whole model (and its orientation vectors) rigidly changes no frequency (1e-10)."""
    rng = np.random.default_rng(7)
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    base = solve_modes(_frame_model().K_free, _frame_model().M_free, 12).omega
    turned_model = _frame_model(rotation=Q)
    turned = solve_modes(turned_model.K_free, turned_model.M_free, 12).omega
    assert np.max(np.abs(turned / base - 1)) < 1e-10


def test_sparse_shift_invert_agrees_with_dense():
    """eigsh shift-invert and dense eigh give the same 10 lowest modes (same generalised eigenproblem):
    a consistency check of two solvers, so round-off and ARPACK's convergence tolerance set the
    1e-9, not a physical reference (the frequencies themselves are checked against Blevins above)."""
    model = _frame_model()
    dense = solve_modes(model.K_free, model.M_free, 10, method="dense")
    sparse = solve_modes(model.K_free, model.M_free, 10, method="sparse")
    assert np.max(np.abs(sparse.omega / dense.omega - 1)) < 1e-9
    # mass-normalised: Phi^T M Phi = I
    G = sparse.shapes.T @ (model.M_free @ sparse.shapes)
    assert np.allclose(G, np.eye(10), atol=1e-9)


def test_cantilever_effective_mass_of_first_mode():
    """Uniform cantilever under base excitation through its clamped root: the first bending mode's effective mass is
    (int Y_1)^2 / int Y_1^2 (per unit length) of the Euler-Bernoulli mode shape, 0.6131 of the rod mass, evaluated
    here by quadrature; within 1e-3 on 30 elements (the modal force Phi^T (M_ff R_f + M_fc R_c), the shapes zero on
    the clamped DOFs; without the consistent mass's coupling to the root, M_fc, it read 0.665 of the free part's
    mass on 8 elements). The effective masses of all modes sum to the whole mass R^T M R less the part that moves
    with the root, R_c^T (M_cc - M_cf M_ff^-1 M_fc) R_c (completeness, Chopra, Dynamics of Structures)."""
    L = 0.2
    sec = circular(1e-3, CARBON.poisson)
    model = straight_rod(L, 30, sec, CARBON)
    modes = solve_modes(model.K_free, model.M_free, model.K_free.shape[0])
    R = model.rigid_body_vectors()[:, 2:3]
    shapes = model.expand(modes.shapes).reshape(model.n_dof, -1)
    gamma, eff = participation(model.M, shapes, R)
    total = float(R[:, 0] @ (model.M @ R[:, 0]))
    assert total == pytest.approx(CARBON.density * sec.area * L, rel=1e-12)
    M = model.M.toarray()
    free, clamped = model.free, np.setdiff1d(np.arange(model.n_dof), model.free)
    schur = M[np.ix_(clamped, clamped)] - M[np.ix_(clamped, free)] @ np.linalg.solve(M[np.ix_(free, free)],
                                                                                     M[np.ix_(free, clamped)])
    assert eff.sum() == pytest.approx(total - R[clamped, 0] @ schur @ R[clamped, 0], rel=1e-9)
    # the first bending frequency is double (circle): the pair shares the z effective mass
    first = eff[0, 0] + eff[1, 0]
    _, Y = eb_cantilever_modes(1)[0]
    ratio = quad(Y, 0, 1)[0] ** 2 / quad(lambda x: Y(x) ** 2, 0, 1)[0]
    assert ratio == pytest.approx(0.6131, abs=1e-4)
    assert first / total == pytest.approx(ratio, rel=1e-3)


def test_modes_are_paired_by_shape_not_by_order():
    """Three uncoupled oscillators (M = I, K = diag(1, 1.02, 4)) and the same with the first stiffened to 1.05: the
    first two modes swap order, and paired_modes pairs each with the mode of its own shape (MAC 1), which sorting
    the frequencies would not. Repeated frequencies are grouped within DEGENERATE_RTOL and no further."""
    from structure.modal import DEGENERATE_RTOL, degenerate_groups, paired_modes

    M = np.eye(3)
    rest = solve_modes(np.diag([1.0, 1.02, 4.0]), M, 3)
    spun = solve_modes(np.diag([1.05, 1.02, 4.0]), M, 3)
    partner = paired_modes(rest.shapes, spun.shapes, M)
    assert list(partner) == [1, 0, 2]
    assert spun.eigenvalues[partner] == pytest.approx([1.05, 1.02, 4.0], rel=1e-12)
    omega = np.array([1.0, 1.0 + 0.5 * DEGENERATE_RTOL, 2.0, 3.0, 3.0 * (1 + 2 * DEGENERATE_RTOL), 5.0, 5.0, 5.0])
    assert degenerate_groups(omega) == [[0, 1], [5, 6, 7]]
    assert degenerate_groups(np.array([1.0])) == [] and degenerate_groups(np.array([])) == []
