"""Modal analysis: K phi = omega^2 M phi, mass-normalised modes, participation.

Small models use the dense symmetric solver (LAPACK ``sygvd`` through
scipy.linalg.eigh, subset of the lowest eigenvalues); large ones ARPACK
``eigsh`` in shift-invert mode about sigma, which converges to the
eigenvalues nearest sigma (Lehoucq, Sorensen & Yang, ARPACK Users' Guide,
1998).  Participation factors Gamma_i = phi_i^T M R for rigid-body
influence vectors R and effective masses Gamma_i^2 (Chopra, Dynamics of
Structures, 4th ed.).

A repeated frequency (two identical battens vibrating alone, or the two bending planes of a round
rod) has any basis of its eigenspace as modes: the solver's split of a participation between them is
arbitrary, their sum is not (:func:`degenerate_groups`). Modes of two models of one structure (at rest
and spinning) are paired by their mass-weighted modal assurance criterion, MAC_ij = (phi_i^T M psi_j)^2
for mass-normalised shapes (Allemang & Brown 1982), the pairs chosen to maximise its sum
(:func:`paired_modes`; the assignment problem, scipy.optimize.linear_sum_assignment).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import linear_sum_assignment

DENSE_LIMIT = 1500
"""Largest DOF count solved densely by default."""

DEGENERATE_RTOL = 1e-6
"""Relative difference of two circular frequencies below which they are one repeated frequency
(:func:`degenerate_groups`): well above the solver's round-off (two identical battens' frequencies measured 3e-11
apart) and far below any physical split."""


@dataclass(frozen=True)
class Modes:
    """Modes of a (reduced) model.

    omega (k,) circular frequencies, rad/s, ascending; shapes (nf, k) with
    phi_i^T M phi_j = delta_ij; eigenvalues (k,) = omega^2 (signed: a tiny
    negative value of a rigid-body mode is kept).
    """

    eigenvalues: np.ndarray
    shapes: np.ndarray

    @property
    def omega(self) -> np.ndarray:
        return np.sqrt(np.abs(self.eigenvalues))

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega / (2.0 * np.pi)


def _refine(K, M, lam, phi):
    """One step of shifted inverse (subspace) iteration and a Rayleigh-Ritz solution.

    The solvers leave in each low mode a round-off pollution of the highest
    modes of relative size eps * lambda_max / lambda_i (large for the light
    rotary-inertia modes of short rod elements); one solve with
    (K - s M)^-1 M, s = -1e-3 max|lambda|, damps it by (lambda_i - s) /
    (lambda_max - s), and Rayleigh-Ritz (Bathe, Finite Element Procedures, 1996,
    subspace iteration) then gives eigenvalues with second-order errors.
    """
    shift = -1e-3 * max(float(np.max(np.abs(lam))), 1e-300)
    try:
        lu = spla.splu(sp.csc_matrix(K - shift * M))
    except RuntimeError:  # pragma: no cover - singular shifted matrix: keep the solver's result
        return lam, phi
    X = lu.solve(np.asarray(M @ phi))
    Kr = X.T @ (K @ X)
    Mr = X.T @ (M @ X)
    Kr = 0.5 * (Kr + Kr.T)
    Mr = 0.5 * (Mr + Mr.T)
    lam_r, Q = la.eigh(Kr, Mr)
    return lam_r, X @ Q


def solve_modes(K, M, count: int, method: str = "auto", sigma: float | None = None, refine: bool = True) -> Modes:
    """The `count` lowest modes of K phi = lambda M phi (K symmetric, M symmetric positive definite).

    method: "dense", "sparse" or "auto" (dense up to DENSE_LIMIT DOFs).
    sigma: shift for the sparse solver [rad^2/s^2]; default 0, which needs a
    non-singular K (a constrained model); pass a small negative value for a
    free-floating one.
    refine: one inverse-iteration and Rayleigh-Ritz step on the result (see _refine).
    """
    n = K.shape[0]
    count = int(min(count, n))
    if count < 1:
        raise ValueError("at least one mode must be asked for")
    if method == "auto":
        method = "dense" if n <= DENSE_LIMIT or count >= n - 1 else "sparse"
    if method == "dense":
        Kd = K.toarray() if sp.issparse(K) else np.asarray(K, float)
        Md = M.toarray() if sp.issparse(M) else np.asarray(M, float)
        lam, phi = la.eigh(Kd, Md, subset_by_index=[0, count - 1])
    elif method == "sparse":
        shift = 0.0 if sigma is None else float(sigma)
        Kc = sp.csc_matrix(K)
        Mc = sp.csc_matrix(M)
        # shift-invert operator (K - sigma M)^-1 M, factorised once by SuperLU
        lu = spla.splu((Kc - shift * Mc).tocsc())
        op = spla.LinearOperator(K.shape, matvec=lu.solve, dtype=float)
        lam, phi = spla.eigsh(Kc, k=count, M=Mc, sigma=shift, which="LM", OPinv=op, tol=1e-12)
    else:
        raise ValueError(f"unknown eigen method {method!r}")
    order = np.argsort(lam)
    lam, phi = lam[order], phi[:, order]
    if refine:
        lam, phi = _refine(K, M, lam, phi)
    # mass normalisation (up to round-off already) and a sign convention below:
    # largest-magnitude component positive, so shapes are reproducible
    phi = phi / np.sqrt(np.einsum("ij,ij->j", phi, M @ phi))
    big = np.argmax(np.abs(phi), axis=0)
    phi = phi * np.sign(phi[big, np.arange(phi.shape[1])])
    return Modes(eigenvalues=lam, shapes=phi)


def participation(M, shapes: np.ndarray, influence: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Participation factors Gamma (k, r) = Phi^T M R and effective masses Gamma^2, for mass-normalised Phi.

    influence R (n, r) on the DOFs of M and ``shapes``: for base excitation through a clamped root, every DOF's
    unit rigid translations and rotations with M the whole mass matrix and the shapes zero on the clamped DOFs
    (the modal force is Phi^T (M_ff R_f + M_fc R_c)); sum_i Gamma_i^2 then tends to R^T M R less the part moving
    with the root.
    """
    gamma = shapes.T @ (M @ influence)
    return gamma, gamma**2


def degenerate_groups(omega: np.ndarray, rtol: float = DEGENERATE_RTOL) -> list[list[int]]:
    """The runs (0-based indices, two or more each) of ascending frequencies ``omega`` in which each agrees with the
    next within ``rtol`` of the larger: the repeated frequencies, whose modes are one eigenspace (module docstring)."""
    omega = np.asarray(omega, dtype=float)
    groups, run = [], [0] if omega.size else []
    for i in range(1, omega.size):
        if abs(omega[i] - omega[i - 1]) <= rtol * max(abs(omega[i]), abs(omega[i - 1])):
            run.append(i)
        else:
            if len(run) > 1:
                groups.append(run)
            run = [i]
    if len(run) > 1:
        groups.append(run)
    return groups


def split_degenerate(shapes: np.ndarray, groups: list[list[int]], perturbation) -> np.ndarray:
    """``shapes`` (n, k) with each degenerate group's columns rotated to the basis that diagonalises the perturbation
    ``perturbation`` (n, n) within the group, ascending (degenerate perturbation theory: the basis in which a small
    change of the structure, e.g. the stiffness of a spin, splits the repeated frequency; any basis of the group is an
    eigenbasis, and this one is the modes the perturbed structure continues). Mass-normalised columns stay so."""
    out = np.array(shapes, dtype=float, copy=True)
    for group in groups:
        phi = out[:, group]
        _, rotation = la.eigh(phi.T @ (perturbation @ phi))
        out[:, group] = phi @ rotation
    return out


def paired_modes(reference: np.ndarray, other: np.ndarray, M) -> np.ndarray:
    """For each mass-normalised reference shape (columns of ``reference`` (n, k)), the index of its partner among the
    mass-normalised columns of ``other`` (n, k): the pairing that maximises the summed MAC (module docstring)."""
    mac = (np.asarray(reference).T @ (M @ np.asarray(other))) ** 2
    rows, cols = linear_sum_assignment(-mac)
    partner = np.empty(mac.shape[0], dtype=int)
    partner[rows] = cols
    return partner
