"""Flutter of a straight cantilever wing by strip theory: Theodorsen's aerodynamics on assumed modes.

The classic reference of a UVLM + beam flutter analysis (Goland 1945; Hodges & Pierce,
Introduction to Structural Dynamics and Aeroelasticity, 2nd ed., 2011, ch. 5): a uniform
wing of semi-span L, semi-chord b, bending stiffness EI, torsional stiffness GJ, mass m and
torsional inertia I_alpha per length (about the elastic axis, a semi-chords behind
mid-chord), its centre of mass e behind the elastic axis. The deflection h (down) and twist
theta (nose up) are expanded in the uncoupled cantilever modes,

    h = sum_i phi_i(y) q_i  (Euler-Bernoulli clamped-free modes),
    theta = sum_j psi_j(y) p_j,   psi_j = sin((2 j - 1) pi y / (2 L)),

and every strip carries the two-dimensional Theodorsen loads of its motion
(``cfd.theodorsen``: no tip relief, no three-dimensional wake). For harmonic motion
e^{i omega t} Galerkin's method gives K X = omega^2 (M + A(k)) X with the aerodynamic
matrix A at the reduced frequency k = omega b / U. The flutter solution is the k method
(V-g): for every k the eigenvalues Z = (1 + i g) / omega^2 of K^-1 (M + A) give the
frequency omega, the structural damping g the motion would need to be harmonic, and the
speed U = omega b / k; flutter is the speed where g of a mode crosses zero from below
(Hodges & Pierce, sec. 5.5). The modes are followed from one k to the next by their
eigenvectors (not by frequency order, which swaps where two frequencies cross), and a
crossing counts only where the frequency is real (Re Z > 0) on both sides. Example (the Goland wing at sea level; the textbook gives
137 m/s and 70 rad/s)::

    >>> u, w = strip_flutter(6.096, 1.8288, 0.33, 9.77e6, 0.987e6, 35.71, 8.64, 0.18288, 1.225)
    >>> round(u), round(w)
    (137, 70)
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq, linear_sum_assignment

from cfd.theodorsen import harmonic_coefficients

_GAUSS = np.polynomial.legendre.leggauss(40)


def cantilever_mode(n: int):
    """(beta L, shape(eta), second derivative shape''(eta) / L^2 factor) of the n-th (1-based) Euler-Bernoulli
    clamped-free mode: phi = cosh - cos - s (sinh - sin) at beta L eta (Blevins, Formulas for Natural Frequency
    and Mode Shape, table 8-1)."""
    bl = brentq(lambda b: np.cos(b) * np.cosh(b) + 1.0, (n - 0.5) * np.pi - 1.0, (n - 0.5) * np.pi + 1.0)
    s = (np.cosh(bl) + np.cos(bl)) / (np.sinh(bl) + np.sin(bl))

    def shape(eta):
        x = bl * np.asarray(eta)
        return np.cosh(x) - np.cos(x) - s * (np.sinh(x) - np.sin(x))

    def curvature(eta):  # d2 phi / d eta2
        x = bl * np.asarray(eta)
        return bl**2 * (np.cosh(x) + np.cos(x) - s * (np.sinh(x) + np.sin(x)))

    return bl, shape, curvature


def strip_flutter(semi_span: float, chord: float, elastic_axis: float, EI: float, GJ: float, mass: float,
                  I_alpha: float, cg_offset: float, density: float, bending_modes: int = 2, torsion_modes: int = 2,
                  k_range: tuple[float, float] = (0.02, 2.0), samples: int = 2000) -> tuple[float, float]:
    """(flutter speed [m/s], flutter frequency [rad/s]) by strip theory (module docstring).

    elastic_axis: position behind the leading edge, fraction of the chord; cg_offset: centre of mass behind
    the elastic axis [m]; I_alpha about the elastic axis [kg m]. Raises ValueError when no mode crosses g = 0
    for k in k_range."""
    L, b = float(semi_span), 0.5 * float(chord)
    a = (elastic_axis * chord - b) / b  # axis behind mid-chord, semi-chords
    x, w = _GAUSS
    eta = 0.5 * (x + 1.0)
    weight = 0.5 * w * L  # dy
    phis, curv = [], []
    for n in range(1, bending_modes + 1):
        _, shape, second = cantilever_mode(n)
        phis.append(shape(eta))
        curv.append(second(eta) / L**2)
    psis = [np.sin((2 * j - 1) * np.pi * eta / 2.0) for j in range(1, torsion_modes + 1)]
    dpsis = [(2 * j - 1) * np.pi / (2.0 * L) * np.cos((2 * j - 1) * np.pi * eta / 2.0) for j in range(1, torsion_modes + 1)]
    Phi, Psi = np.array(phis), np.array(psis)

    def gram(f, g):
        return (f * weight) @ g.T

    nb, nt = len(phis), len(psis)
    hh, ht, tt = gram(Phi, Phi), gram(Phi, Psi), gram(Psi, Psi)
    M = np.zeros((nb + nt, nb + nt))
    K = np.zeros_like(M)
    M[:nb, :nb] = mass * hh
    M[:nb, nb:] = mass * cg_offset * ht  # h_cg = h + e theta
    M[nb:, :nb] = M[:nb, nb:].T
    M[nb:, nb:] = I_alpha * tt
    K[:nb, :nb] = EI * gram(np.array(curv), np.array(curv))
    K[nb:, nb:] = GJ * gram(np.array(dpsis), np.array(dpsis))
    Kinv = np.linalg.inv(K)

    def eigen(k):
        """(omega, g, unit eigenvectors) of every mode at reduced frequency k; omega is NaN where Re Z <= 0
        (no harmonic solution there)."""
        l_h, l_t, m_h, m_t = harmonic_coefficients(k, a)
        A = np.zeros_like(M, dtype=complex)  # generalised forces = omega^2 A X (lift up loads h down: minus)
        A[:nb, :nb] = -np.pi * density * b**2 * l_h * hh
        A[:nb, nb:] = -np.pi * density * b**3 * l_t * ht
        A[nb:, :nb] = np.pi * density * b**3 * m_h * ht.T
        A[nb:, nb:] = np.pi * density * b**4 * m_t * tt
        Z, vectors = np.linalg.eig(Kinv @ (M + A))
        with np.errstate(invalid="ignore", divide="ignore"):
            omega = np.where(Z.real > 0.0, 1.0 / np.sqrt(np.abs(Z.real)), np.nan)
        return omega, Z.imag / Z.real, vectors / np.linalg.norm(vectors, axis=0)

    def follow(k, reference):
        """The mode at k whose eigenvector is closest to ``reference`` (modal assurance criterion)."""
        omega, g, vectors = eigen(k)
        j = int(np.argmax(np.abs(reference.conj() @ vectors)))
        return omega[j], g[j], vectors[:, j]

    ks = np.geomspace(k_range[1], k_range[0], samples)  # decreasing k: increasing speed
    omega, g, vectors = eigen(ks[0])
    order = np.argsort(omega)
    tracked = [vectors[:, j] for j in order]  # the modes followed from k to k by their eigenvectors
    previous = [(omega[j], g[j]) for j in order]
    best = None
    for k_prev, k in zip(ks[:-1], ks[1:]):
        omega, g, vectors = eigen(k)
        _, match = linear_sum_assignment(-np.abs(np.array(tracked).conj() @ vectors))  # MAC: follow each mode
        current = []
        for m, j in enumerate(match):
            om, gm, vec = omega[j], g[j], vectors[:, j]
            tracked[m] = vec
            current.append((om, gm))
            om0, g0 = previous[m]
            if np.isfinite(om0) and np.isfinite(om) and np.isfinite(g0) and np.isfinite(gm) and g0 < 0.0 <= gm:
                try:
                    root = brentq(lambda kk: follow(kk, vec)[1], k, k_prev)
                except ValueError:  # the mode's g is not continuous across the step (a pole): no crossing
                    continue
                om_root = follow(root, vec)[0]
                speed = om_root * b / root
                if np.isfinite(speed) and (best is None or speed < best[0]):
                    best = (float(speed), float(om_root))
        previous = current
    if best is None:
        raise ValueError(f"no flutter for reduced frequencies in {k_range}")
    return best
