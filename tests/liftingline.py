"""Prandtl's lifting line of an elliptic wing: the downwash behind it (a plain module shared by the tests of the
UVLM's downwash and of the tail, tests/cfd/test_downwash.py and tests/fsi/test_tail.py)."""

import numpy as np


def lifting_line_downwash(x: float, y: np.ndarray, gamma0: float, S: float, n: int = 400) -> np.ndarray:
    """Downwash [m/s] (positive down) of the elliptic lifting line of semi-span S [m] and root circulation gamma0
    [m^2/s] at points of its sheet's plane, a distance x > 0 [m] behind the line, spanwise positions y [m]
    (tests/cfd/test_downwash.py gives the integrals and their check)."""
    t, weights = np.polynomial.legendre.leggauss(n)
    phi = 0.5 * np.pi * (t + 1.0)
    dphi = 0.5 * np.pi * weights
    y0 = S * np.cos(phi)
    k_dy0 = gamma0 * np.cos(phi) * dphi  # K(y0) dy0, dy0 = s sin(phi) dphi over y0 from -s to s
    gamma_dy0 = gamma0 * np.sin(phi) * S * np.sin(phi) * dphi
    d = y[:, None] - y0[None, :]
    r = np.sqrt(x * x + d * d)
    sheet = 2.0 * gamma0 / (4.0 * S) - (k_dy0[None] * (x / r - 1.0) / d).sum(axis=1) / (4.0 * np.pi)
    bound = (gamma_dy0[None] * x / r**3).sum(axis=1) / (4.0 * np.pi)
    return sheet + bound
