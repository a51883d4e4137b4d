"""Linearised longitudinal flight dynamics: system matrix, eigen-analysis, modes.

State x = (u, w, q, theta): perturbations of the forward and the normal (z, down)
velocity components [m/s], of the pitch rate [rad/s] and of the pitch angle [rad],
in the stability axes of the trimmed flight. The cycle-averaged ("averaged model")
equations, DESIGN.md §7 (Taylor & Thomas 2003, J. Exp. Biol. 206; Sun & Xiong 2005,
J. Exp. Biol. 208 eq. 3; Etkin & Reid, Dynamics of Flight, eq. 4.9,18 without the
w-dot terms):

    m du/dt   = Xu u + Xw w + (Xq - m W0) q - m g cos(Theta0) theta
    m dw/dt   = Zu u + Zw w + (Zq + m U0) q - m g sin(Theta0) theta
    Iy dq/dt  = Mu u + Mw w + Mq q
    dtheta/dt = q

so dx/dt = A x. Derivatives are dimensional SI: X, Z in N per (m/s) or per (rad/s),
M in N m per (m/s) or per (rad/s). In stability axes of level flight W0 = 0,
Theta0 = 0 and U0 is the flight speed.

Eigenvalues lambda [1/s]: a real lambda < 0 is a subsidence (time to half
ln2/|lambda|), > 0 a divergence (time to double ln2/lambda); a complex pair is an
oscillatory mode with period 2 pi/|Im|, damping ratio -Re/|lambda|.

The classic modes are named where the roots show them (:func:`mode_names`): the phugoid, an exchange of
speed and pitch attitude at nearly constant incidence (|u| >> |w|), and the short period, a change of
incidence and pitch at nearly constant speed (|w| >> |u|), two time scales apart (Etkin & Reid, §6.2's
approximations; either may split into two real roots).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

LN2 = float(np.log(2.0))


@dataclass(frozen=True)
class Derivatives:
    """Cycle-averaged longitudinal stability derivatives, dimensional SI.

    Xu, Zu [N s/m], Mu [N s]; Xw, Zw [N s/m], Mw [N s]; Xq, Zq [N s/rad],
    Mq [N m s/rad]. Forces in stability axes (x along the trim flight path,
    z down), moments about the CG, nose-up positive.
    """

    Xu: float
    Xw: float
    Zu: float
    Zw: float
    Mu: float
    Mw: float
    Xq: float = 0.0
    Zq: float = 0.0
    Mq: float = 0.0

    def as_dict(self, pitch_rate: bool = True) -> dict[str, float]:
        keys = ["Xu", "Xw", "Zu", "Zw", "Mu", "Mw"] + (["Xq", "Zq", "Mq"] if pitch_rate else [])
        return {k: float(getattr(self, k)) for k in keys}


@dataclass(frozen=True)
class FlightCondition:
    """Reference (trim) flight state and the inertia of the vehicle.

    mass [kg], pitch_inertia Iy about the CG [kg m^2], U0, W0 the trim velocity
    components in the axes of the derivatives [m/s] (stability axes: W0 = 0),
    theta0 the trim pitch angle of those axes above the horizon [rad] (level
    flight in stability axes: 0), gravity [m/s^2].
    """

    mass: float
    pitch_inertia: float
    U0: float
    gravity: float = 9.81
    W0: float = 0.0
    theta0: float = 0.0


def system_matrix(d: Derivatives, fc: FlightCondition, include_pitch_rate: bool = False) -> np.ndarray:
    """4x4 matrix A of dx/dt = A x for x = (u, w, q, theta) (DESIGN.md §7).

    With include_pitch_rate False, Xq, Zq, Mq are taken as zero (the reference
    study's choice after Taylor & Thomas 2003).

    The entries may be arrays of one shape (e.g. derivatives moved to many CG positions,
    stability.sweep): the result is then a stack (..., 4, 4).
    """
    m, iy, g = fc.mass, fc.pitch_inertia, fc.gravity
    xq, zq, mq = (d.Xq, d.Zq, d.Mq) if include_pitch_rate else (0.0, 0.0, 0.0)
    c0, s0 = np.cos(fc.theta0), np.sin(fc.theta0)
    rows = [
        [d.Xu / m, d.Xw / m, (xq - m * fc.W0) / m, -g * c0],
        [d.Zu / m, d.Zw / m, (zq + m * fc.U0) / m, -g * s0],
        [d.Mu / iy, d.Mw / iy, mq / iy, 0.0],
        [0.0, 0.0, 1.0, 0.0],
    ]
    shape = np.broadcast(*[np.asarray(v) for row in rows for v in row]).shape
    A = np.empty(shape + (4, 4))
    for i, row in enumerate(rows):
        for j, v in enumerate(row):
            A[..., i, j] = v
    return A


def is_stable(eigenvalues: np.ndarray, tol: float = 0.0) -> bool:
    """Asymptotic stability: every eigenvalue has Re < -tol (a neutral root is not stable)."""
    return bool(np.all(np.real(eigenvalues) < -tol))


@dataclass
class Mode:
    """One natural mode: a real root or a complex-conjugate pair (Im > 0 kept)."""

    kind: str  # "oscillatory" | "subsidence" | "divergence" (a neutral real root: "subsidence" if Re <= 0)
    eigenvalue: complex
    # (u [m/s], w [m/s], q [rad/s], theta [rad]), normalised to theta = 1 (per rad of theta), or when normalised_to is
    # another component, per unit of that nondimensional component (eigenvector_nondim)
    eigenvector: np.ndarray
    time_to_half_s: float | None = None
    time_to_double_s: float | None = None
    period_s: float | None = None
    damping_ratio: float | None = None
    natural_frequency_rad_s: float | None = None
    normalised_to: str = "theta"
    eigenvector_nondim: np.ndarray | None = None  # the same vector in (u/U, w/U, q c/U, theta)
    neutral: bool = False  # |Re| within round-off of 0 (NEUTRAL_TOL): no time to half or double
    name: str | None = None  # "phugoid", "short period" (with " (aperiodic)" for a real root) or None: mode_names

    def summary(self) -> dict:
        """JSON-ready dict in the DESIGN.md §6 layout."""
        out: dict = {"kind": self.kind, "name": self.name,
                     "eigenvalue": [float(self.eigenvalue.real), float(self.eigenvalue.imag)]}
        for key in ("time_to_half_s", "time_to_double_s", "period_s", "damping_ratio", "natural_frequency_rad_s"):
            val = getattr(self, key)
            if val is not None:
                out[key] = float(val)
        # an oscillation's cycles to half (or double) amplitude, the handling-qualities measure: ln2 sqrt(1 - zeta^2) /
        # (2 pi |zeta|) (Etkin & Reid, sec. 6.2)
        for time, key in ((self.time_to_half_s, "cycles_to_half"), (self.time_to_double_s, "cycles_to_double")):
            if time is not None and self.period_s is not None:
                out[key] = float(time / self.period_s)
        out["eigenvector"] = {
            name: [float(abs(c)), phase_deg(c)] for name, c in zip(("u", "w", "q", "theta"), self.eigenvector)
        }
        out["eigenvector_normalised_to"] = self.normalised_to
        out["neutral"] = bool(self.neutral)
        if self.eigenvector_nondim is not None:
            out["eigenvector_nondim"] = {
                name: [float(abs(c)), phase_deg(c)]
                for name, c in zip(("u", "w", "q", "theta"), self.eigenvector_nondim)
            }
        return out


def phase_deg(c: complex) -> float:
    """The phase of an eigenvector component [deg] in (-180, 180]: a negative real one is 180 whatever the sign of its
    zero imaginary part (np.angle gives -180 for -0.0j: a user's trial read 180 and -180 for the same component of
    the same mode in its two scalings), and a positive real one 0, not -0."""
    c = complex(c)
    return float(np.degrees(np.angle(complex(c.real + 0.0, c.imag + 0.0))))


@dataclass
class EigenAnalysis:
    """Eigenvalues [1/s] (sorted by decreasing real part), modes and the verdict."""

    matrix: np.ndarray
    eigenvalues: np.ndarray
    eigenvectors: np.ndarray  # columns, SI (u, w [m/s], q [rad/s], theta [rad]), normalised as Mode.eigenvector
    modes: list[Mode] = field(default_factory=list)
    stable: bool = False
    eigenvectors_nondim: np.ndarray | None = None  # the same columns in (u/U, w/U, q c/U, theta)


def nondimensional_state_scale(speed: float, chord: float) -> np.ndarray:
    """Diagonal scale taking (u, w, q, theta) to (u/U, w/U, q c/U, theta) (Sun & Xiong 2005)."""
    return np.array([1.0 / speed, 1.0 / speed, chord / speed, 1.0])


NEUTRAL_TOL = 1e-9
"""A root whose real part is within this share of the largest |eigenvalue| of 0 is neutral: its time to half or double
(over 1e9 times the fastest mode's time scale) is the eigensolver's round-off, and so is its sign (at a CG sweep's
critical position +3.6e-15 /s of a matrix of scale 30; with Mu = Mw = 0 a root is exactly 0), so the vehicle is not
called stable (a review, 2026-12-24: a neutral root was a subsidence with no time, or a divergence doubling in
1e14 s)."""


def stable_beyond_round_off(eigenvalues: np.ndarray) -> bool:
    """:func:`is_stable` with a root within NEUTRAL_TOL of the largest |eigenvalue| of 0 counted neutral, not stable
    (the verdict of :func:`analyse` and of a CG sweep's every grid point)."""
    lam = np.asarray(eigenvalues)
    return is_stable(lam, NEUTRAL_TOL * (float(np.abs(lam).max()) if lam.size else 0.0))


def _classify(lam: complex, rel_imag_tol: float, scale: float) -> str:
    """The kind of root ``lam``; an imaginary part below rel_imag_tol x ``scale`` (the largest |eigenvalue|) is
    round-off: a double real root (where a CG sweep turns a pair into two real roots) comes out of the eigensolver
    as a pair whose imaginary part is about sqrt(eps) of the matrix's scale times the conditioning of its
    eigenvectors, of any size against the root itself (a double root at 0 gave +-1.1e-8j; over 2000 random
    similarity transforms up to 8.2e-7 of the scale, 1.65e-6 with a diagonal scaling), so the test is against
    the matrix's scale, not the root's."""
    if abs(lam.imag) > rel_imag_tol * max(scale, 1e-300):
        return "oscillatory"
    return "divergence" if lam.real > 0.0 else "subsidence"


MODE_SEPARATION = 5.0
"""The phugoid's and the short period's roots are told apart only when the slower pair's largest |lambda| is below
this share of the faster pair's smallest (:func:`mode_names`); measured: Etkin & Reid's 747 14 apart, the bundled
dove cases 24 (flexible) and 48 (rigid), the given-derivatives case 25. With 3 (before a review, 2026-12-25) the rigid
dove's CG moved to 0.47 MAC, near its neutral point, had a root of a pair about to merge called the short period and
its partner the phugoid (3.05 apart)."""

MODE_DOMINANCE = 2.0
"""A phugoid root moves at least this many times more in speed than in incidence, |u/U| >= 2 |w/U|, a short-period root
the other way round (:func:`mode_names`); measured: 8.5 and 12-60 on the bundled cases. With a bare |u| > |w| a root
of |u/U| = 0.83 |w/U| was named the short period (a review)."""


def mode_names(modes: list[Mode]) -> list[str | None]:
    """The classic names of the four roots' modes, or None for each where the roots do not show them.

    The four roots (an oscillatory mode is two) are split by |lambda| into the slower two and the faster two. They are
    the phugoid and the short period when (a) the split keeps every complex pair whole, (b) the slower two's largest
    |lambda| is below 1/MODE_SEPARATION of the faster two's smallest, and (c) in the nondimensional eigenvectors
    (u/U, w/U, ...) the slower modes move mainly in speed, |u| >= MODE_DOMINANCE |w|, and the faster ones mainly in
    incidence, |w| >= MODE_DOMINANCE |u|: the phugoid's exchange of speed and height at nearly constant incidence and
    the short period's incidence change at nearly constant speed (Etkin & Reid, Dynamics of Flight, 1996, §6.2, the
    approximations that drop w and u). A group of two real roots is named "phugoid (aperiodic)" or "short period
    (aperiodic)".
    Otherwise (a hovering insect's fast subsidence, slow subsidence and oscillatory mode, or modes that mix speed
    and incidence) no name is given: a wrong name would be read as a classic mode's approximations holding.
    """
    roots = [(abs(m.eigenvalue), i) for i, m in enumerate(modes) for _ in range(2 if m.kind == "oscillatory" else 1)]
    if len(roots) != 4 or any(m.eigenvector_nondim is None for m in modes):
        return [None] * len(modes)
    roots.sort()
    slow = {i for _, i in roots[:2]}
    fast = {i for _, i in roots[2:]}
    if slow & fast or roots[1][0] * MODE_SEPARATION > roots[2][0]:
        return [None] * len(modes)

    def speed(i):
        return abs(modes[i].eigenvector_nondim[0])

    def incidence(i):
        return abs(modes[i].eigenvector_nondim[1])

    if not (all(speed(i) >= MODE_DOMINANCE * incidence(i) for i in slow)
            and all(incidence(i) >= MODE_DOMINANCE * speed(i) for i in fast)):
        return [None] * len(modes)
    names = []
    for i, m in enumerate(modes):
        name = "phugoid" if i in slow else "short period"
        names.append(name if m.kind == "oscillatory" else f"{name} (aperiodic)")
    return names


def analyse(
    A: np.ndarray,
    reference_speed: float,
    reference_chord: float,
    rel_imag_tol: float = 1e-5,
) -> EigenAnalysis:
    """Eigenvalues, eigenvectors and natural modes of the system matrix A.

    Eigenvectors are scaled so that the theta component is 1 (phase 0), as in Taylor &
    Thomas 2003 and the reference study's tables; a mode with no pitch (|theta| < 1e-12
    of the nondimensional vector) is normalised to its largest nondimensional component
    instead (Mode.normalised_to says which). They are given in SI (u, w [m/s], q [rad/s],
    theta [rad]: per rad of theta; Mode.eigenvector, EigenAnalysis.eigenvectors) and in
    the nondimensional components (u/U, w/U, q c/U, theta) of the reference study's
    tables, U = reference_speed [m/s], c = reference_chord [m] (Mode.eigenvector_nondim,
    EigenAnalysis.eigenvectors_nondim).
    Time to half/double = ln 2/|Re(lambda)|, none for a neutral root (|Re| within NEUTRAL_TOL of the largest
    |eigenvalue|, which also keeps the verdict from stable), period = 2 pi/|Im(lambda)|. A root whose imaginary
    part is below ``rel_imag_tol`` of the largest |eigenvalue| is real (:func:`_classify`): a period above 1e5 times the
    fastest mode's time scale is the eigensolver's round-off.
    """
    A = np.asarray(A, dtype=float)
    lam, vec = np.linalg.eig(A)
    order = np.lexsort((-lam.imag, -lam.real))  # decreasing real part, +Im first in a pair
    lam, vec = lam[order], vec[:, order]
    scale = nondimensional_state_scale(reference_speed, reference_chord)
    vec = vec * scale[:, None]
    normed = np.empty_like(vec, dtype=complex)
    names = []
    for j in range(vec.shape[1]):
        v = vec[:, j].astype(complex)
        if abs(v[3]) > 1e-12 * np.linalg.norm(v):
            normed[:, j] = v / v[3]
            names.append("theta")
        else:
            k = int(np.argmax(np.abs(v)))
            normed[:, j] = v / v[k]
            names.append(("u", "w", "q", "theta")[k])
    modes: list[Mode] = []
    spectral_radius = float(np.abs(lam).max()) if lam.size else 0.0
    for j, l in enumerate(lam):
        kind = _classify(complex(l), rel_imag_tol, spectral_radius)
        if kind == "oscillatory" and l.imag < 0:
            continue  # the conjugate of a listed pair
        mode = Mode(kind=kind, eigenvalue=complex(l.real, abs(l.imag) if kind == "oscillatory" else 0.0),
                    eigenvector=normed[:, j] / scale, normalised_to=names[j], eigenvector_nondim=normed[:, j])
        mode.neutral = abs(l.real) <= NEUTRAL_TOL * spectral_radius
        if not mode.neutral:
            if l.real < 0:
                mode.time_to_half_s = LN2 / abs(l.real)
            else:
                mode.time_to_double_s = LN2 / l.real
        if kind == "oscillatory":
            mode.period_s = 2.0 * np.pi / abs(l.imag)
            mode.natural_frequency_rad_s = abs(l)
            mode.damping_ratio = -l.real / abs(l)
        modes.append(mode)
    for mode, name in zip(modes, mode_names(modes)):
        mode.name = name
    return EigenAnalysis(matrix=A, eigenvalues=lam, eigenvectors=normed / scale[:, None], modes=modes,
                         stable=stable_beyond_round_off(lam), eigenvectors_nondim=normed)


def routh_hurwitz_stable(coeffs: np.ndarray) -> bool:
    """Routh–Hurwitz test of a monic quartic s^4 + a3 s^3 + a2 s^2 + a1 s + a0.

    All roots in the open left half plane iff all a_i > 0, a3 a2 > a1 and
    a3 a2 a1 > a1^2 + a3^2 a0 (e.g. Etkin & Reid, Dynamics of Flight, §6.2).
    """
    c = np.asarray(coeffs, dtype=float)
    a3, a2, a1, a0 = c[1:] / c[0]
    return bool(a3 > 0 and a2 > 0 and a1 > 0 and a0 > 0 and a3 * a2 > a1 and a3 * a2 * a1 > a1 * a1 + a3 * a3 * a0)
