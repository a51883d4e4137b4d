"""Non-dimensional stability derivatives and inertia (Sun-group convention).

Reference quantities (Sun & Xiong 2005, J. Exp. Biol. 208, 447-459, "Dynamic
flight stability of a hovering bumblebee", section "Equations of motion"):
reference speed U [m/s] (flight speed in forward flight, mean wing speed in
hover), reference length c (mean chord) [m], area S (both wings) [m^2], air
density rho [kg/m^3], reference time t_ref = c/U [s].

    u+ = u/U, w+ = w/U, q+ = q t_ref, t+ = t/t_ref
    X+ = X/(1/2 rho U^2 S), Z+ likewise, M+ = M/(1/2 rho U^2 S c)
    m+ = m/(1/2 rho U S t_ref)          = m/(1/2 rho S c)
    Iy+ = Iy/(1/2 rho U^2 S c t_ref^2)  = Iy/(1/2 rho S c^3)
    g+ = g t_ref/U                      = g c/U^2

so that Xu+ = Xu/(1/2 rho U S), Xw+ likewise (Zu, Zw too), Mu+ = Mu/(1/2 rho U S c),
Mw+ likewise, Xq+ = Xq/(1/2 rho U S c), Zq+ likewise, Mq+ = Mq/(1/2 rho U S c^2).
With these, the non-dimensional system matrix (Sun & Xiong 2005 eq. 6, with the
trim speed ratio U0/U in the Z-q term; U0 = 0 in hover, U0 = U in forward flight
referred to the flight speed) is

    [[Xu+/m+, Xw+/m+, Xq+/m+ - W0/U, -g+ cos(Theta0)],
     [Zu+/m+, Zw+/m+, Zq+/m+ + U0/U, -g+ sin(Theta0)],
     [Mu+/Iy+, Mw+/Iy+, Mq+/Iy+, 0], [0, 0, 1, 0]]

and its eigenvalues are lambda+ = lambda t_ref. ``nondim_system_matrix`` builds it in
stability axes, where W0 = 0 (so it has no W0 argument).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .longitudinal import Derivatives, FlightCondition

CONVENTION = ("Sun & Xiong 2005 (J. Exp. Biol. 208): t_ref = c/U, u+ = u/U, q+ = q c/U, X+ = X/(rho U^2 S/2), "
              "M+ = M/(rho U^2 S c/2), m+ = m/(rho S c/2), Iy+ = Iy/(rho S c^3/2), g+ = g c/U^2, lambda+ = lambda c/U "
              "(Etkin & Reid's q^ = q c/(2U), Iy^ = 8 Iy/(rho S c^3) and t^ = 2U/c differ by factors 2 and 4)")
"""The nondimensional convention of the summaries' nondimensional figures, stated beside them (a trial read them as
Etkin's: a factor 2 in lambda and the q terms, 4 in Iy)."""


@dataclass(frozen=True)
class Reference:
    """Reference quantities: speed [m/s], chord [m], area [m^2], density [kg/m^3]."""

    speed: float
    chord: float
    area: float
    density: float

    @property
    def time(self) -> float:
        """t_ref = c/U [s]."""
        return self.chord / self.speed

    @property
    def force_rate(self) -> float:
        """1/2 rho U S: scale of X, Z per unit velocity [kg/s]."""
        return 0.5 * self.density * self.speed * self.area


# Divisor of each derivative, as a power of the chord times 1/2 rho U S.
_CHORD_POWER = {"Xu": 0, "Xw": 0, "Zu": 0, "Zw": 0, "Mu": 1, "Mw": 1, "Xq": 1, "Zq": 1, "Mq": 2}


def derivatives_to_nondim(d: Derivatives, ref: Reference) -> dict[str, float]:
    """Dimensional SI derivatives -> {"Xu": Xu+, ...} (module docstring)."""
    return {k: getattr(d, k) / (ref.force_rate * ref.chord**p) for k, p in _CHORD_POWER.items()}


def derivatives_from_nondim(nd: dict[str, float], ref: Reference) -> Derivatives:
    """{"Xu": Xu+, ...} (missing pitch-rate terms = 0) -> dimensional SI Derivatives."""
    return Derivatives(**{k: float(nd.get(k, 0.0)) * ref.force_rate * ref.chord**p for k, p in _CHORD_POWER.items()})


def mass_to_nondim(mass: float, ref: Reference) -> float:
    """m+ = m/(1/2 rho S c)."""
    return mass / (0.5 * ref.density * ref.area * ref.chord)


def mass_from_nondim(m_plus: float, ref: Reference) -> float:
    return m_plus * 0.5 * ref.density * ref.area * ref.chord


def inertia_to_nondim(iy: float, ref: Reference) -> float:
    """Iy+ = Iy/(1/2 rho S c^3)."""
    return iy / (0.5 * ref.density * ref.area * ref.chord**3)


def inertia_from_nondim(iy_plus: float, ref: Reference) -> float:
    return iy_plus * 0.5 * ref.density * ref.area * ref.chord**3


def gravity_to_nondim(g: float, ref: Reference) -> float:
    """g+ = g c/U^2."""
    return g * ref.chord / ref.speed**2


def gravity_from_nondim(g_plus: float, ref: Reference) -> float:
    return g_plus * ref.speed**2 / ref.chord


def condition_from_nondim(
    m_plus: float, iy_plus: float, g_plus: float, ref: Reference, speed_ratio: float = 1.0, theta0: float = 0.0
) -> FlightCondition:
    """Dimensional FlightCondition from m+, Iy+, g+ and U0/U (0 in hover)."""
    return FlightCondition(
        mass=mass_from_nondim(m_plus, ref),
        pitch_inertia=inertia_from_nondim(iy_plus, ref),
        U0=speed_ratio * ref.speed,
        gravity=gravity_from_nondim(g_plus, ref),
        theta0=theta0,
    )


def nondim_system_matrix(
    nd: dict[str, float], m_plus: float, iy_plus: float, g_plus: float,
    speed_ratio: float = 1.0, include_pitch_rate: bool = False, theta0: float = 0.0,
) -> np.ndarray:
    """Non-dimensional system matrix (module docstring); eigenvalues are lambda t_ref."""
    xq, zq, mq = ((nd.get("Xq", 0.0), nd.get("Zq", 0.0), nd.get("Mq", 0.0)) if include_pitch_rate else (0.0, 0.0, 0.0))
    return np.array(
        [
            [nd["Xu"] / m_plus, nd["Xw"] / m_plus, xq / m_plus, -g_plus * np.cos(theta0)],
            [nd["Zu"] / m_plus, nd["Zw"] / m_plus, zq / m_plus + speed_ratio, -g_plus * np.sin(theta0)],
            [nd["Mu"] / iy_plus, nd["Mw"] / iy_plus, mq / iy_plus, 0.0],
            [0.0, 0.0, 1.0, 0.0],
        ]
    )
