"""A straight cantilever wing in a uniform stream: the classic configuration of aeroelastic verification.

Static divergence and flutter (the Goland wing) are defined for a wing clamped at its root
in a steady stream, not flapping. :class:`StraightWing` builds it from the leaves: a
rectangular vortex lattice (the wing frame: x forward, y along the span, z down, leading
edge at x = 0) and a beam along the elastic axis at x = -x_ea c with a general section
(``structure.sections.general``: stiffnesses, mass, torsional inertia, centre-of-mass
offset), joined by the transfer carrying the beam's rotations; the stream comes from ahead
at incidence alpha, the UVLM runs in the wing frame (an inertial frame: the wing does not
move) with a prescribed wake (small-disturbance aeroelasticity: the wake stays flat) and a
time step of one chordwise panel's travel, dt = c / (nc U).

``coupled(...)`` returns the fluid and the structure of ``coupling.interfaces``, ready for
``coupling.schemes.CoupledMarch``. Example::

    >>> wing = StraightWing(1.0, 0.1, 0.45, general(1e8, 500.0, 5e4, 0.69, 0.1, 6.25e-5), 8, 4, 8)
    >>> fluid, structure = wing.coupled(velocity=10.0, density=1.225, alpha=0.03)
    >>> march = CoupledMarch(fluid, structure, "strong", make_acceleration("iqn-ils", 0.5), 1e-6, 30)
    >>> loads = [march.step(k) for k in range(40)]
    >>> bool(structure.nodal[0][-1, 4] > 0)                 # the tip twists nose up (AC ahead of the axis)
    True
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from cfd.geometry import build_wing_lattice
from cfd.uvlm import UVLMOptions, UVLMSolver
from structure.model import BeamModel, ElementProperties, build_model, rayleigh_damping
from structure.newmark import Newmark
from structure.sections import SectionProperties, general

from .acceleration import make_acceleration
from .beam import BeamStructure
from .fluid import FlappingWing
from .schemes import CoupledMarch
from .transfer import Transfer


@dataclass(frozen=True)
class StraightWing:
    """A straight rectangular cantilever wing on one beam along its elastic axis (module docstring).

    semi_span, chord [m]; elastic_axis: its position behind the leading edge, fraction of the chord;
    section: the beam's section resultants (local x' along the span, y' = aft, z' = the wing frame's z);
    elements: beam elements; chordwise_panels, spanwise_panels: the lattice; spacing: spanwise spacing.
    """

    semi_span: float
    chord: float
    elastic_axis: float
    section: SectionProperties
    elements: int
    chordwise_panels: int
    spanwise_panels: int
    spacing: str = "uniform"

    def lattice(self) -> np.ndarray:
        """Vertices (nc + 1, ns + 1, 3) in the wing frame (leading edge x = 0, trailing edge x = -c)."""
        return build_wing_lattice("rectangle", self.semi_span, self.chord, self.chordwise_panels,
                                  self.spanwise_panels, self.spacing, "uniform")

    def model(self) -> BeamModel:
        """The beam, clamped at the root, along y at x = -elastic_axis c (its local y' points aft)."""
        y = np.linspace(0.0, self.semi_span, self.elements + 1)
        nodes = np.column_stack([np.full_like(y, -self.elastic_axis * self.chord), y, np.zeros_like(y)])
        elements = np.column_stack([np.arange(self.elements), np.arange(1, self.elements + 1)])
        return build_model(nodes, elements, ElementProperties.uniform(self.elements, self.section), clamped=[0])

    def time_step(self, velocity: float) -> float:
        """One chordwise panel's travel, c / (nc U) [s]."""
        return self.chord / (self.chordwise_panels * velocity)

    def coupled(self, velocity: float, density: float, alpha: float = 0.0, wake_chords: float = 10.0,
                rayleigh: tuple[float, float] = (0.0, 0.0), initial_velocity: Optional[np.ndarray] = None,
                kernel: str = "wendland-c2", radius: Optional[float] = None, core_radius: float = 1e-3,
                model: Optional[BeamModel] = None, steps_per_panel: int = 1, shed_fraction: float = 0.25,
                links: str = "nodal"):
        """(fluid, structure) of the wing in a stream of ``velocity`` [m/s] at incidence ``alpha`` [rad]:
        a prescribed wake of ``wake_chords`` chords, Rayleigh damping (a, b), an initial nodal velocity
        (n, 6) (a disturbance), the transfer's RBF (default radius: two spanwise panels and a chord);
        ``steps_per_panel`` > 1 divides the time step, ``shed_fraction`` is the UVLM's (cfd.uvlm), ``links`` the
        transfer's (coupling.transfer)."""
        lattice = self.lattice()
        dt = self.time_step(velocity) / steps_per_panel
        rows = max(1, int(round(wake_chords * self.chordwise_panels * steps_per_panel)))
        stream = -velocity * np.array([np.cos(alpha), 0.0, np.sin(alpha)])
        options = UVLMOptions(freestream=stream, density=density, core_radius=core_radius, wake="prescribed",
                              shed_fraction=shed_fraction, far_field_theta=0.0, symmetry=True, max_wake_rows=rows)
        solver = UVLMSolver([(self.chordwise_panels, self.spanwise_panels)], options)
        fluid = FlappingWing(solver, lattice, dt, lambda t: np.eye(3), lambda t, d, r: (lattice + d, r),
                             lambda x, v: ([x], [v]))
        model = model if model is not None else self.model()
        a, b = rayleigh
        damping = rayleigh_damping(model, a, b) if (a or b) else None
        integrator = Newmark.for_model(model, dt, damping=damping, v0=initial_velocity)
        points = lattice.reshape(-1, 3)
        radius = radius if radius is not None else 2.0 * self.semi_span / self.spanwise_panels + self.chord
        transfer = Transfer(model.nodes, points, kernel, radius, fixed=points[:, 1] <= 1e-9 * self.semi_span,
                            links=links)
        return fluid, BeamStructure(integrator, transfer)


def growth_rate(t: np.ndarray, signal: np.ndarray, band: tuple[float, float], order: int = 8,
                significance: float = 0.01) -> tuple[float, float]:
    """(growth rate sigma [1/s], angular frequency omega [rad/s]) of the least-damped oscillation of a sampled
    signal with frequency in ``band`` [rad/s], by the matrix pencil method (Hua & Sarkar 1990, IEEE Trans.
    ASSP 38): the signal is fitted as sum_k c_k exp((sigma_k + i omega_k) t) with ``order`` poles from the
    singular vectors of its Hankel matrix, and the amplitudes c_k by least squares; poles whose amplitude is
    below ``significance`` times the largest in the band both at the start of the record and at its end fit noise,
    not a mode, and are left out (their damping is arbitrary: a spurious growing one would read as flutter). Judged
    at the start alone, a growing mode the disturbance excites weakly was left out (a 140 rad/s mode growing at 0.3
    /s from 0.5 % of a decaying 40 rad/s one read stable, a review); at the end a pole must also exceed three times
    the fit's residual (RMS), which the noise poles do not. A growing mode (sigma > 0) is flutter."""
    y = np.asarray(signal, dtype=float) - np.mean(signal)
    dt = float(t[1] - t[0])
    n = len(y)
    L = n // 2
    Y = np.array([y[i:i + L + 1] for i in range(n - L)])
    _, _, vt = np.linalg.svd(Y, full_matrices=False)
    V = vt[:order].T
    z = np.linalg.eigvals(np.linalg.pinv(V[:-1]) @ V[1:]).astype(complex)
    powers = z[None, :] ** np.arange(n)[:, None]
    coefficients = np.linalg.lstsq(powers, y.astype(complex), rcond=None)[0]
    amplitudes = np.abs(coefficients)
    noise = float(np.sqrt(np.mean(np.abs(y - powers @ coefficients) ** 2)))  # what the poles leave unexplained
    s = np.log(z) / dt
    final = amplitudes * np.abs(z) ** (n - 1)
    inside = [(p, c, e) for p, c, e in zip(s, amplitudes, final) if band[0] <= abs(p.imag) <= band[1]]
    if not inside:
        raise ValueError(f"no oscillation between {band[0]} and {band[1]} rad/s in the signal")
    start, end = max(c for _, c, _ in inside), max(e for _, _, e in inside)
    # at the end a pole must also stand above the fit's residual: once the modes have decayed, the poles that
    # fit the noise are the largest there (a review: without it a mode decaying at 4 /s under noise of 1e-3 read
    # a growing one)
    best = max((p for p, c, e in inside if c >= significance * start or (e >= significance * end and e >= 3.0 * noise)),
               key=lambda p: p.real)
    return float(best.real), float(abs(best.imag))


GOLAND = dict(semi_span=6.096, chord=1.8288, elastic_axis=0.33, EI=9.77e6, GJ=0.987e6, mass=35.71, I_alpha=8.64,
              cg_offset=0.1 * 1.8288)
"""The Goland wing (Goland 1945, J. Appl. Mech. 12): SI values; I_alpha about the elastic axis (33 % chord),
the centre of mass 10 % of the chord behind it."""


def goland_wing(chordwise: int = 4, spanwise: int = 16, elements: int = 16, semi_span: float = GOLAND["semi_span"],
                spacing: str = "uniform", bending_inertia=(0.0, 0.0)) -> StraightWing:
    """The Goland wing as a StraightWing: Euler-Bernoulli (rigid in shear), by default no rotary inertia of
    bending (Goland's beam), a chordwise bending stiffness 100 times the flapwise one (it plays no part), as
    SHARPy's model of it; ``semi_span`` other than 6.096 m gives a longer (or shorter) wing of Goland sections;
    ``bending_inertia`` (i_y', i_z') about the centre of mass [kg m] (SHARPy's model: 0.864 and 6.58)."""
    g = GOLAND
    section = general(EA=1e9, EIy=g["EI"], EIz=100.0 * g["EI"], GJ=g["GJ"], mass=g["mass"],
                      torsional_inertia=g["I_alpha"], bending_inertia=bending_inertia, cg=(g["cg_offset"], 0.0))
    return StraightWing(semi_span, g["chord"], g["elastic_axis"], section, elements, chordwise, spanwise, spacing)


def disturbed_growth(wing: StraightWing, velocity: float, density: float, band: tuple[float, float],
                     periods: float = 10.0, wake_chords: float = 10.0, tolerance: float = 1e-6,
                     **options) -> tuple[float, float]:
    """(growth rate [1/s], frequency [rad/s]) of the least-damped mode of the wing at one speed, in the time
    domain: a small initial bending and twist rate (tip 0.05 m/s and 0.01 rad/s, growing along the span), the
    strong (IQN-ILS) coupled march for ``periods`` periods of the band's centre frequency, and
    :func:`growth_rate` on the tip twist after the first fifth (the start-up transient); ``options`` go to
    :meth:`StraightWing.coupled` (core radius, time step, shed fraction)."""
    model = wing.model()
    eta = model.nodes[:, 1] / wing.semi_span
    v0 = np.zeros((model.n_nodes, 6))
    v0[:, 2] = 0.05 * eta**2
    v0[:, 4] = 0.01 * eta
    fluid, structure = wing.coupled(velocity, density, initial_velocity=v0, model=model, wake_chords=wake_chords,
                                    **options)
    dt = fluid.dt
    steps = int(periods * 2.0 * np.pi / np.sqrt(band[0] * band[1]) / dt)
    march = CoupledMarch(fluid, structure, "strong", make_acceleration("iqn-ils", 0.5), tolerance, 50)
    twist = []
    for k in range(steps):
        march.step(k)
        twist.append(structure.nodal[0][-1, 4])
    t = np.arange(steps) * dt
    skip = steps // 5
    return growth_rate(t[skip:], np.array(twist[skip:]), band)


def flutter_speed(growth, speeds: tuple[float, float], tolerance: float = 0.002, max_evaluations: int = 8):
    """The speed where the growth rate of ``growth(U) -> (growth rate, frequency)`` crosses zero from negative
    (stable, below) to positive (flutter, above): from the two starting speeds the bracket is widened until it
    holds such a crossing, then narrowed by Brent's method to a relative width ``tolerance``, within
    ``max_evaluations`` evaluations of ``growth`` (each a coupled run); the result is the linear interpolation
    of the growth rate in the final bracket (with two evaluations that bracket it: the interpolation alone).
    Returns (speed, frequency, evaluations as [(U, rate, frequency)] by speed); ValueError when no crossing is
    found within the evaluations."""
    from scipy.optimize import brentq

    evaluations: dict = {}

    def rate(u):
        if u not in evaluations:
            if len(evaluations) >= max_evaluations:
                raise _Budget
            evaluations[u] = tuple(growth(u))
        return evaluations[u][0]

    def bracket():
        """The lowest adjacent pair of evaluated speeds going from negative to non-negative growth."""
        points = sorted(evaluations.items())
        for (u0, (s0, _)), (u1, (s1, _)) in zip(points[:-1], points[1:]):
            if s0 < 0.0 <= s1:
                return u0, u1
        return None

    lo, hi = sorted(speeds)
    try:
        rate(lo), rate(hi)
        while bracket() is None:  # widen: downwards while the lowest speed flutters, else upwards
            points = sorted(evaluations)
            if evaluations[points[0]][0] >= 0.0:  # (a growth rate of exactly zero counts as the crossing)
                lower = points[0] - (points[-1] - points[0])
                if lower <= 0.0:
                    raise ValueError(f"the wing flutters at every speed tried, down to {points[0]:g} m/s: "
                                     f"{sorted(evaluations.items())}")
                rate(lower)
            else:
                rate(points[-1] + (points[-1] - points[0]))
        u0, u1 = bracket()
        brentq(rate, u0, u1, xtol=tolerance * u0, rtol=1e-12)
    except _Budget:
        pass
    found = bracket()
    if found is None:
        raise ValueError(f"no flutter crossing within {max_evaluations} evaluations: {sorted(evaluations.items())}")
    (u0, (s0, w0)), (u1, (s1, w1)) = ((u, evaluations[u]) for u in found)
    speed = u0 - s0 * (u1 - u0) / (s1 - s0)
    frequency = w0 + (w1 - w0) * (speed - u0) / (u1 - u0)
    return speed, frequency, [(u,) + evaluations[u] for u in sorted(evaluations)]


class _Budget(Exception):
    """The evaluations of flutter_speed are spent."""
