"""Inertial loads of a beam model in a moving (rotating, accelerating) frame.

The model lives in the wing frame, whose origin (the point X_w = 0: the hinge, unless a
feathering axis offsets it) has acceleration a_O and which turns with angular velocity omega and acceleration alpha, all
given by their wing-frame components.  A material point at r = r0 + u has the
absolute acceleration (the relative-motion formula of rigid-body kinematics,
e.g. Goldstein, Classical Mechanics, 3rd ed., 2002, ch. 4)

    a = a_O + alpha x r + omega x (omega x r) + 2 omega x du/dt + d2u/dt2,

so the relative motion obeys

    M u'' + (C + C_cor) u' + (K + K_in + K_geo) u = F_ext + F_frame,

with E = [alpha]x + [omega]x^2 and c = a_O - g (g: gravity, optional):

- F_frame = -(sum_ij E_ij G_ij + sum_k c_k H_k + sum_k alpha_k R_k): the
  consistent loads of the rigid field a(r) = E r + c on the translational
  mass (the sections' centres of mass, the lumped masses, and the mapped masses
  of BeamModel, whose displacement T_k q takes the load T_k^T m_k a(r_k)), plus
  the rotary inertia of the sections under alpha;
- K_in = sum_ij E_ij B_ij: the same field acting on the displacement u
  (Euler term alpha x u and the centrifugal softening omega x (omega x u));
  B_ij = int m N_c^T e_i e_j^T N_c dx + lumped + sum_k m_k T_k^T e_i e_j^T T_k,
  the translational mass split by global components (N_c: the translation of
  the centre of mass; T_k: a mapped mass's map);
- C_cor = 2 sum_ij [omega]x_ij B_ij: Coriolis;
- K_geo = sum_k q_k KG_k: geometric (centrifugal) stiffening by the axial
  forces of the rigid-field loads, q = (E_11, ..., E_33, c_1, c_2, c_3).
  The axial forces are those of the quasi-static response to each unit field
  (axial modes are far above the flapping frequency), computed once; and the
  rigid-field loads of masses on rigid arms, turned with their arms
  (:func:`_add_arm_stiffness`).

The sections' rotary inertia J (per length, about the centre of mass) turned
by the small rotation theta: from the kinetic energy 1/2 W^T J W of the
section's angular velocity W = omega + omega x theta + 1/2 theta x (theta x
omega) + theta' - 1/2 theta x theta' (to second order; Lagrange's equations,
as the rest of the model, whose loads are conjugate to theta), the inertial
moment per length is

    J theta'' + (J[omega]x + [omega]x J - [J omega]x) theta'
      + (J[alpha]x - 1/2 [J alpha]x + [omega]x J [omega]x + (omega.J omega) I
         - 1/2 (J omega omega^T + omega omega^T J)) theta + J alpha + omega x J omega:

the load J alpha (R) and omega x J omega (Gr, coefficients of E: omega_k omega_l
= E_sym,kl - 1/2 tr(E) delta_kl), the gyroscopic matrix (skew) into C_cor and the rest
into K_in, both on ``rotary_data`` (the coefficients of E and of 2[omega]x). For
a rotation Omega about the chord of a thin section (inertia i_c about the wing
normal and in torsion) the torsion stiffness falls by i_c Omega^2 per length
(the propeller moment; tests/structure/test_frame.py).

Neglected and why: the geometric stiffness of the elastic and aerodynamic axial
forces (second order in the deflection), and torsion-axial geometric
coupling.  With these terms the flapwise frequency of a rotating cantilever
matches Hodges & Rutkowski (1981) (tests/structure/test_frame.py).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import timoshenko as tim
from .kernels import combine_rows, scatter_add
from .model import (DOF_PER_NODE, BeamModel, block_positions, mapped_dofs, masses_off_nodes, node_block_positions,
                    position_index)


def skew(v) -> np.ndarray:
    """[v]x, the matrix with [v]x w = v x w."""
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


@dataclass(frozen=True)
class FrameState:
    """Motion of the wing frame at one instant, in wing-frame components.

    omega: angular velocity [rad/s]; alpha: angular acceleration [rad/s^2];
    accel: acceleration of the origin minus gravity, a_O - g [m/s^2].
    """

    omega: np.ndarray
    alpha: np.ndarray
    accel: np.ndarray

    def field(self) -> tuple[np.ndarray, np.ndarray]:
        """(E, c) of the rigid acceleration field a(r) = E r + c."""
        W = skew(self.omega)
        return skew(self.alpha) + W @ W, np.asarray(self.accel, float)


def rotation_x(angle: float) -> np.ndarray:
    """Rotation matrix of a right-hand turn by angle [rad] about +x."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


@dataclass(frozen=True)
class PrescribedFrame:
    """The wing frame moved rigidly by a prescribed pose relative to the body: t -> FrameState.

    pose: callable t -> the frame's pose in body axes, any object with attributes
    ``rotation`` (3, 3) (wing -> body components), ``omega`` [rad/s], ``alpha`` [rad/s^2]
    and ``origin_acceleration`` [m/s^2] (e.g. ``cfd.kinematics.WingKinematics.pose``, the
    law that also moves the aerodynamic lattice, so the skeleton and the lattice move
    identically). The body translates with constant velocity unless body_accel (callable
    t -> (3,) body-axis acceleration, m/s^2) is given; gravity (body-axis components,
    m/s^2, e.g. [0, 0, 9.81] in level flight) is optional. With ``body_rate`` w (body
    axes, rad/s) the body also turns steadily about the body point ``rate_center`` c, which
    moves with the constant body-axis velocity ``center_velocity`` V_c (a steady pull-up:
    c accelerates by w x V_c); the pose also needs ``origin`` and ``origin_velocity`` then,
    and the frame has omega + w, alpha + w x omega and a_O + w x V_c + w x (w x (O - c))
    + 2 w x O' (the relative-motion formula once more; gravity stays as given: the
    attitude held). Wing components are v_w = R^T v_b.
    """

    pose: Callable[[float], object]
    gravity: tuple[float, float, float] | None = None
    body_accel: Optional[Callable[[float], np.ndarray]] = None
    body_rate: tuple[float, float, float] | None = None
    rate_center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    center_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __call__(self, t: float) -> FrameState:
        p = self.pose(t)
        a = np.asarray(p.origin_acceleration, float)
        omega, alpha = np.asarray(p.omega, float), np.asarray(p.alpha, float)
        if self.body_rate is not None:
            w = np.asarray(self.body_rate, float)
            arm = np.asarray(p.origin, float) - np.asarray(self.rate_center, float)
            a = (a + np.cross(w, np.asarray(self.center_velocity, float)) + np.cross(w, np.cross(w, arm))
                 + 2.0 * np.cross(w, np.asarray(p.origin_velocity, float)))
            alpha = alpha + np.cross(w, omega)
            omega = omega + w
        if self.body_accel is not None:
            a = a + np.asarray(self.body_accel(t), float)
        if self.gravity is not None:
            a = a - np.asarray(self.gravity, float)
        Rt = np.asarray(p.rotation, float).T
        return FrameState(omega=Rt @ omega, alpha=Rt @ alpha, accel=Rt @ a)


@dataclass(frozen=True)
class FrameOperators:
    """Precomputed operators of the moving-frame terms on the free DOFs of a model.

    G (nf, 9), H (nf, 3), R (nf, 3): load vectors of the unit fields (G on the translational mass);
    B_data (9, nnz): data arrays on ``pattern`` of B_ij; KG_data (12, k) of KG_k and ``rotary_data`` on the pattern's
    data positions ``rod_positions`` (k,) (the rods' element entries and the node blocks of masses on arms: all they
    touch, few of the pattern's entries where mapped masses make it dense).
    """

    G: np.ndarray
    H: np.ndarray
    R: np.ndarray
    Gr: np.ndarray  # (nf, 9): omega x J omega of the sections' rotary inertia, coefficients E_ij (module docstring)
    B_data: np.ndarray
    KG_data: np.ndarray
    pattern: object
    geometric: bool
    rotary_data: np.ndarray  # (18, k): the sections' rotary inertia, K_in (coefficients E_ij), C_cor
    # (coefficients 2 [omega]x_ij) (module docstring)
    rod_positions: np.ndarray  # (k,): where KG_data and rotary_data lie in the pattern's data

    def __post_init__(self):
        # stacked forms: one product per step for the loads and one for both matrices; the rows of the rods alone
        # (geometric stiffness, rotary inertia) on the pattern's entries they touch (their non-zero ones)
        object.__setattr__(self, "_loads", np.ascontiguousarray(np.hstack([self.G + self.Gr, self.H, self.R])))
        rods = np.vstack([self.KG_data, self.rotary_data])
        touched = np.flatnonzero(np.any(rods != 0.0, axis=0))
        object.__setattr__(self, "_support", self.rod_positions[touched])
        object.__setattr__(self, "_stacks", (np.ascontiguousarray(self.B_data), np.ascontiguousarray(rods[:, touched])))

    def load(self, state: FrameState) -> np.ndarray:
        """F_frame (nf,) [N, N m]: inertial loads of the rigid frame motion."""
        E, c = state.field()
        return -(self._loads @ np.concatenate([E.ravel(), c, np.asarray(state.alpha, float)]))

    def step_data(self, state: FrameState) -> tuple[np.ndarray, np.ndarray]:
        """Data (nnz,) of K_in + K_geo and of the Coriolis matrix C_cor at this state."""
        E, c = state.field()
        coef = np.zeros((2, 39))
        coef[0, :9] = E.ravel()
        if self.geometric:
            coef[0, 9:18] = E.ravel()
            coef[0, 18:21] = c
        coef[1, :9] = 2.0 * skew(state.omega).ravel()
        coef[0, 21:30] = E.ravel()
        coef[1, 30:] = 2.0 * skew(state.omega).ravel()
        # most coefficients vanish for a rotation about a frame axis: combine only the others
        split, (split_mass, rods) = self._support, self._stacks
        both = np.zeros((2, split_mass.shape[1]))
        combine_rows(coef[:, :9], split_mass, np.flatnonzero(np.any(coef[:, :9] != 0.0, axis=0)), both)
        part = np.zeros((2, split.size))
        combine_rows(coef[:, 9:], rods, np.flatnonzero(np.any(coef[:, 9:] != 0.0, axis=0)), part)
        scatter_add(both[0], split, part[0])
        scatter_add(both[1], split, part[1])
        return both[0], both[1]

    def stiffness(self, state: FrameState) -> sp.csr_matrix:
        """K_in + K_geo (nf x nf) at this state (add to K_free for a rotating-frame modal analysis)."""
        return self.pattern.matrix(self.step_data(state)[0])


def _mass_quadrature(model: BeamModel):
    """Quadrature of the sections' mass: weights (m, g) [m], translation interpolation of the centre
    of mass Nc and rotation interpolation Nr (m, g, 3, 12) in local DOFs, and the centre-of-mass
    points (m, g, 3) in the model frame."""
    p = model.props
    Rm = model.frames  # (m, 3, 3)
    xa = model.nodes[model.elements[:, 0]]
    d = model.nodes[model.elements[:, 1]] - xa
    phi_y, phi_z = tim.shear_parameters(model.lengths, p.EIy, p.EIz, p.GAy, p.GAz)
    Nt, Nr, _ = tim.interpolation(tim.GAUSS_XI, model.lengths, phi_y, phi_z)
    w = tim.GAUSS_W[None, :] * model.lengths[:, None]  # (m, g)
    r = xa[:, None, :] + tim.GAUSS_XI[None, :, None] * d[:, None, :]  # (m, g, 3) quadrature points
    if p.has_offsets:
        Nt = tim.translation_at_offset(Nt, Nr, p.cg)
        r = r + np.einsum("ma,mai->mi", p.cg, Rm[:, 1:, :])[:, None, :]  # + e_y' y_c + e_z' z_c
    return w, Nt, Nr, r


def _rotary_loads(model: BeamModel, c: np.ndarray) -> np.ndarray:
    """Full-DOF load vectors (6n, 3, 3) int Nr^T c_kl dx of the sections' moment omega x J omega, as coefficients of
    E_kl (omega_k omega_l = E_sym,kl - 1/2 tr(E) delta_kl; module docstring), from its per-element moments ``c``
    (m, 3, 3, 3) of a unit E_kl (_rotary_coefficients)."""
    Rm = model.frames
    w, _, Nr, _ = _mass_quadrature(model)
    local = np.einsum("mg,mgak,mai,mjli->mkjl", w, Nr, Rm, c, optimize=True)
    out = np.zeros((model.n_dof, 9))
    np.add.at(out, model.element_dofs.ravel(), tim.vector_to_global(local, Rm).reshape(-1, 9))
    return out.reshape(model.n_dof, 3, 3)


def _unit_field_loads(model: BeamModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Full-DOF consistent load vectors int N_c^T m a(r_c) dx of the unit fields, at the sections' centres
    of mass r_c.

    G (6n, 3, 3): field a(r) = e_i r_j; H (6n, 3): a = e_k; R (6n, 3): rotary
    inertia of the sections under a unit angular acceleration e_k.
    """
    p = model.props
    Rm = model.frames  # (m, 3, 3)
    w, Nc, Nr, r = _mass_quadrature(model)
    wA = w * p.mass[:, None]
    # local element vectors: Nc^T (R e_i) r_j  -> (m, 12, 3, 3)
    g_loc = np.einsum("mg,mgak,mai,mgj->mkij", wA, Nc, Rm, r, optimize=True)
    h_loc = np.einsum("mg,mgak,mai->mki", wA, Nc, Rm, optimize=True)
    r_loc = np.einsum("mg,ma,mgak,mai->mki", w, p.inertia, Nr, Rm, optimize=True)
    dofs = model.element_dofs.ravel()
    n_dof = model.n_dof

    def scatter(local: np.ndarray) -> np.ndarray:
        glob = tim.vector_to_global(local, Rm)  # (m, 12, ...)
        rest = glob.shape[2:]
        flat = glob.reshape(glob.shape[0] * 12, -1)
        out = np.zeros((n_dof, flat.shape[1]))
        np.add.at(out, dofs, flat)
        return out.reshape((n_dof,) + rest)

    G, H, R = scatter(g_loc), scatter(h_loc), scatter(r_loc)
    # lumped masses: force m e_i r_j, m e_k at the node's translations
    nodes = np.arange(model.n_nodes)
    for i in range(3):
        G[DOF_PER_NODE * nodes + i, i, :] += model.node_mass[:, None] * model.nodes
        H[DOF_PER_NODE * nodes + i, i] += model.node_mass
    # Point masses off their nodes (first moment s, second moment S about the node, BeamModel): a mass m at
    # x_n + r takes the force m a(x_n + r) through [I; [r]x]: on the translations sum m (x_n + r)_j e_i, on the
    # rotations x_n,j (s x e_i) + S[:, j] x e_i; the unit field e_k gives s x e_k on the rotations.
    s, S = model.node_first_moment, model.node_second_moment
    off = masses_off_nodes(s, S)
    for i in range(3):
        e = np.zeros(3)
        e[i] = 1.0
        G[DOF_PER_NODE * off + i, i, :] += s[off]
        H[DOF_PER_NODE * off[:, None] + 3 + np.arange(3), i] += np.cross(s[off], e)
        for j in range(3):
            G[DOF_PER_NODE * off[:, None] + 3 + np.arange(3), i, j] += (
                model.nodes[off, j][:, None] * np.cross(s[off], e) + np.cross(S[off, :, j], e))
    # Mapped masses (displacement T_k q at r_k): the force m_k a(r_k) through T_k^T
    T, m, r = model.mapped_map, model.mapped_mass, model.mapped_position
    G += np.einsum("kia,k,kj->aij", T, m, r, optimize=True)
    H += np.einsum("kia,k->ai", T, m, optimize=True)
    return G, H, R


def _rotary_coefficients(model: BeamModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The sections' rotary-inertia terms of the module docstring per element, in global components, as coefficients
    of the frame's E_kl (moments (m, 3, 3, 3) [kl, vector] and stiffness matrices (m, 3, 3, 3, 3) [kl, 3 x 3]) and
    of 2 [omega]x_kl (gyroscopic matrices (m, 3, 3, 3, 3))."""
    Rm = model.frames
    J = np.einsum("mai,ma,maj->mij", Rm, model.props.inertia, Rm)  # per length, global components
    eye = np.eye(3)
    ex = np.stack([skew(e) for e in eye])  # [e_k]x
    Je = np.swapaxes(J, 1, 2)  # Je[m, k] = J e_k
    Jex = np.stack([np.stack([skew(v) for v in row]) for row in Je])  # (m, 3, 3, 3): [J e_k]x
    # omega x J omega = sum_kl w_k w_l (e_k x J e_l); alpha-linear J[a]x - 1/2 [J a]x = sum_k a_k A_k;
    # omega-quadratic sum_kl w_k w_l Q_kl; gyroscopic sum_k w_k Y_k
    cross = np.cross(eye[None, :, None, :], Je[:, None, :, :])  # (m, k, l, 3)
    A = np.einsum("mij,kjl->mkil", J, ex) - 0.5 * Jex
    Q = (np.einsum("kij,mjp,lpq->mkliq", ex, J, ex) + J[:, :, :, None, None] * eye[None, None, None]
         - 0.5 * (np.einsum("mki,lj->mklij", Je, eye) + np.einsum("ki,mlj->mklij", eye, Je)))
    Y = np.einsum("mij,kjl->mkil", J, ex) + np.einsum("kij,mjl->mkil", ex, J) - Jex

    def from_quadratic(q):  # coefficients of E_kl from those of w_k w_l
        sym = 0.5 * (q + np.swapaxes(q, 1, 2))
        trace = np.einsum("mkk...->m...", q)
        return sym - 0.5 * np.einsum("kl,m...->mkl...", eye, trace)

    moments = from_quadratic(cross)
    stiffness = from_quadratic(Q)
    gyroscopic = np.zeros_like(stiffness)
    # alpha = axial vector of E's antisymmetric part, omega = that of [omega]x: the pairs (kl) holding +-component
    for comp, (k, l) in enumerate(((2, 1), (0, 2), (1, 0))):
        stiffness[:, k, l] += 0.5 * A[:, comp]
        stiffness[:, l, k] -= 0.5 * A[:, comp]
        gyroscopic[:, k, l] += 0.25 * Y[:, comp]
        gyroscopic[:, l, k] -= 0.25 * Y[:, comp]
    return moments, stiffness, gyroscopic


def _rotary_matrices(model: BeamModel, stiffness: np.ndarray, gyroscopic: np.ndarray) -> np.ndarray:
    """Element matrices (18, m, 12, 12) in global DOFs of the rotary-inertia stiffness (9: coefficients E_kl) and
    gyroscopic terms (9: coefficients 2 [omega]x_kl): int Nr^T X Nr dx of each coefficient matrix X
    (_rotary_coefficients)."""
    Rm = model.frames
    w, _, Nr, _ = _mass_quadrature(model)
    m = Rm.shape[0]
    X = np.concatenate([stiffness.reshape(m, 9, 3, 3), gyroscopic.reshape(m, 9, 3, 3)], axis=1)  # (m, 18, 3, 3)
    local = np.einsum("mai,mkij,mbj->mkab", Rm, X, Rm, optimize=True)  # R X R^T: local components
    el = np.einsum("mg,mgap,mkab,mgbq->kmpq", w, Nr, local, Nr, optimize=True)  # all 18 at once: 2.4 ms against 5.8
    # T^T el T, T = blockdiag(R, R, R, R) (timoshenko.to_global of each)
    out = np.einsum("mai,kmpaqb,mbj->kmpiqj", Rm, el.reshape(18, m, 4, 3, 4, 3), Rm, optimize=True)
    return np.ascontiguousarray(out.reshape((18,) + model.k_el.shape))


def _split_mass(model: BeamModel) -> np.ndarray:
    """Element matrices B_ij,e (9, m, 12, 12) in global DOFs: int m N_c^T e_i e_j^T N_c dx."""
    Rm = model.frames
    w, Nc, _, _ = _mass_quadrature(model)
    wA = w * model.props.mass[:, None]
    # global translation interpolation N_glob = R^T Nc T: first R^T Nc (m, g, 3, 12) in local DOFs
    RtN = np.einsum("mai,mgak->mgik", Rm, Nc, optimize=True)
    out = np.empty((9,) + model.k_el.shape)
    for i in range(3):
        for j in range(3):
            b = np.einsum("mg,mgk,mgl->mkl", wA, RtN[:, :, i, :], RtN[:, :, j, :], optimize=True)
            out[3 * i + j] = tim.to_global(b, Rm)
    return out


def _add_arm_stiffness(model: BeamModel, KG_data: np.ndarray, positions: np.ndarray) -> None:
    """The geometric stiffness of the rigid-field loads on masses rigidly attached off their nodes, added to KG_data
    (coefficients E_ij, c_k; on the pattern's data ``positions``, which hold the masses' node blocks). A mass m on a
    rigid arm r turned by theta sits at r + theta x r + 1/2 theta x (theta x r); its inertial force -f, f =
    m a(x_n + r), does work on the second-order part, which gives the node's rotations the stiffness sym(r f^T) -
    (f.r) I (the first-order link u + theta x r alone misses it: a mass spun about the normal to its arm would soften
    the arm's in-plane turn by m Omega^2 r^2, where the centrifugal force, along the arm, turns with it and makes no
    moment). Summed over a node's masses with their moments s = sum m r and S = sum m r r^T: for E_ij, t = x_n,j s +
    S[:, j] in 1/2 (t e_i^T + e_i t^T) - t_i I; for c_k, s in 1/2 (s e_k^T + e_k s^T) - s_k I. (The skin moved with
    the lattice keeps the transfer's linear map, as the lattice does: no such term.)"""
    s, S = model.node_first_moment, model.node_second_moment
    off = masses_off_nodes(s, S)
    if off.size == 0:
        return
    pos, ok = node_block_positions(model.pattern, off)
    pos = position_index(positions, pos, "the node blocks of the masses on arms")
    eye = np.eye(3)
    for k in range(12):
        if k < 9:
            i, j = divmod(k, 3)
            t = model.nodes[off, j][:, None] * s[off] + S[off, :, j]
            e = eye[i]
        else:
            t, e = s[off], eye[k - 9]
        block = np.zeros((off.size, DOF_PER_NODE, DOF_PER_NODE))
        block[:, 3:, 3:] = (0.5 * (t[:, :, None] * e[None, None, :] + e[None, :, None] * t[:, None, :])
                            - (t @ e)[:, None, None] * eye)
        np.add.at(KG_data[k], pos, block.ravel()[ok])


def frame_operators(model: BeamModel, geometric: bool = True) -> FrameOperators:
    """Build the moving-frame operators of a model (see the module docstring).

    geometric: include the centrifugal/inertial geometric stiffness K_geo
    (needs a constrained model: a static solve per unit field).
    """
    pattern = model.pattern
    free = model.free
    G, H, R = _unit_field_loads(model)
    rotary_moments, rotary_stiffness, rotary_gyroscopic = _rotary_coefficients(model)
    Gr = _rotary_loads(model, rotary_moments)
    B_el = _split_mass(model)
    B_data = np.stack([pattern.data(B_el[k]) for k in range(9)])
    nodes = np.arange(model.n_nodes)
    for i in range(3):  # lumped masses: m e_i e_j^T in each node's translation block
        for j in range(3):
            pos, ok = pattern.positions(DOF_PER_NODE * nodes + i, DOF_PER_NODE * nodes + j)
            np.add.at(B_data[3 * i + j], pos, model.node_mass[ok])
    # and off their nodes, sum m [I; [r]x] e_i e_j^T [I, -[r]x] = [[m e_i e_j^T, e_i (s x e_j)^T],
    # [(s x e_i) e_j^T, [e_i]x S [e_j]x^T]]
    s, S = model.node_first_moment, model.node_second_moment
    off = masses_off_nodes(s, S)
    if off.size:
        pos, ok = node_block_positions(pattern, off)
        eye = np.eye(3)
        for i in range(3):
            for j in range(3):
                block = np.zeros((off.size, DOF_PER_NODE, DOF_PER_NODE))
                se_i, se_j = np.cross(s[off], eye[i]), np.cross(s[off], eye[j])
                block[:, i, 3:] = se_j
                block[:, 3:, j] = se_i
                block[:, 3:, 3:] = skew(eye[i]) @ S[off] @ skew(eye[j]).T
                np.add.at(B_data[3 * i + j], pos, block.ravel()[ok])
    coupled = mapped_dofs(model.mapped_map)  # and the mapped masses, sum m_k T_k^T e_i e_j^T T_k
    if coupled.size:
        pos, ok = block_positions(pattern, coupled)
        T = model.mapped_map[:, :, coupled]
        for i in range(3):
            for j in range(3):
                block = np.einsum("ka,k,kb->ab", T[:, i], model.mapped_mass, T[:, j], optimize=True)
                scatter_add(B_data[3 * i + j], pos, block.ravel()[ok])  # distinct positions (np.add.at: 0.15 ms)
    rod_positions = pattern.element_positions  # and the node blocks of the masses on arms (_add_arm_stiffness)
    if off.size:
        rod_positions = np.union1d(rod_positions, node_block_positions(pattern, off)[0])
    rod_index = pattern.element_index(rod_positions)
    KG_data = np.zeros((12, rod_positions.size))
    if geometric:
        if model.clamped.size == 0:
            raise ValueError("the geometric stiffness of the frame loads needs a constrained (clamped) model")
        loads = np.concatenate([(G + Gr).reshape(model.n_dof, 9), H], axis=1)[free]  # unit fields, (nf, 12)
        u = np.zeros((model.n_dof, 12))
        K = model.K_free.tocsc()
        K.eliminate_zeros()  # the stored zeros of a dense mapped-mass block: SuperLU took 2.6 ms with them, 0.2 without
        u[free] = spla.splu(K).solve(-loads)  # response to the inertial force -m a
        for k in range(12):
            N = model.axial_forces(u[:, k].reshape(model.n_nodes, DOF_PER_NODE))
            KG_data[k] = pattern.data_on(N[:, None, None] * model.kg_el, rod_positions, rod_index)
        _add_arm_stiffness(model, KG_data, rod_positions)
    rotary_el = _rotary_matrices(model, rotary_stiffness, rotary_gyroscopic)
    return FrameOperators(
        G=G.reshape(model.n_dof, 9)[free],
        H=H[free],
        R=R[free],
        Gr=Gr.reshape(model.n_dof, 9)[free],
        B_data=B_data,
        KG_data=KG_data,
        pattern=pattern,
        geometric=geometric,
        rotary_data=np.stack([pattern.data_on(rotary_el[k], rod_positions, rod_index) for k in range(18)]),
        rod_positions=rod_positions,
    )
