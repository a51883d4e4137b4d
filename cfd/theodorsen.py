"""Theodorsen's unsteady thin-airfoil theory: the two-dimensional reference of the UVLM and of strip flutter.

A flat plate of semi-chord b [m] in a stream U [m/s] oscillates harmonically, e^{i omega t},
in plunge h (positive down) and pitch theta (positive nose up) about an axis a semi-chords
behind mid-chord. With the reduced frequency k = omega b / U and Theodorsen's function

    C(k) = H1(k) / (H1(k) + i H0(k)),    Hankel functions of the second kind

(Theodorsen 1935, NACA Report 496), the lift per span (up) and the moment per span about the
axis (nose up) are

    L = pi rho b^2 (h'' + U theta' - b a theta'') + 2 pi rho U b C(k) w_3/4,
    M = pi rho b^2 (b a h'' - U b (1/2 - a) theta' - b^2 (1/8 + a^2) theta'')
        + 2 pi rho U b^2 (a + 1/2) C(k) w_3/4,
    w_3/4 = h' + U theta + b (1/2 - a) theta'

(the sign conventions of Hodges & Pierce, Introduction to Structural Dynamics and
Aeroelasticity, 2nd ed., 2011, ch. 5). For harmonic motion both are rho b^2 omega^2 times
a complex combination of h / b and theta: :func:`harmonic_coefficients`.
"""

from __future__ import annotations

import numpy as np
from scipy.special import hankel2


def theodorsen(k):
    """Theodorsen's function C(k) (complex) of the reduced frequency k = omega b / U: 1 at k = 0 (steady), and
    C(-k) = conj C(k) (a real motion's negative frequency; the Hankel form holds for k > 0)."""
    k = np.asarray(k, dtype=float)
    a = np.where(k == 0.0, 1.0, np.abs(k))  # the Hankel functions are singular at 0
    h1, h0 = hankel2(1, a), hankel2(0, a)
    c = h1 / (h1 + 1j * h0)
    return np.where(k == 0.0, 1.0 + 0.0j, np.where(k < 0.0, np.conj(c), c))


def harmonic_coefficients(k: float, a: float) -> tuple[complex, complex, complex, complex]:
    """(l_h, l_theta, m_h, m_theta): for h = h0 e^{i omega t}, theta = theta0 e^{i omega t} the lift and the
    moment about the axis are

        L = pi rho b^3 omega^2 (l_h h0 / b + l_theta theta0),
        M = pi rho b^4 omega^2 (m_h h0 / b + m_theta theta0),

    from the module docstring's formulas with h' = i omega h, h'' = -omega^2 h, U = omega b / k."""
    C = complex(theodorsen(k))
    l_h = -1.0 + 2j * C / k
    l_theta = a + 1j / k + 2.0 * C / k**2 + 2j * C * (0.5 - a) / k
    m_h = -a + 2j * (a + 0.5) * C / k
    m_theta = (0.125 + a * a - 1j * (0.5 - a) / k + 2.0 * (a + 0.5) * C / k**2
               + 2j * (a + 0.5) * (0.5 - a) * C / k)
    return l_h, l_theta, m_h, m_theta
