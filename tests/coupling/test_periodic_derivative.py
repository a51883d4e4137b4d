"""The periodic scheme's interface velocity: the time derivative of the deformation history it flies
(coupling.periodic.periodic_derivative), exact for every harmonic below the Nyquist frequency."""

from __future__ import annotations

import numpy as np
import pytest

from coupling.periodic import periodic_derivative


@pytest.mark.parametrize("n", [40, 41])
def test_harmonics_below_nyquist_are_differentiated_exactly(n):
    period = 0.1
    t = np.arange(n) * period / n
    w = 2.0 * np.pi / period
    rng = np.random.default_rng(3)
    a, b = rng.normal(size=(2, 4, 3))  # per interface point and component
    x = 0.7 + np.sin(w * t)[:, None, None] * a + np.cos(5 * w * t)[:, None, None] * b
    expected = w * np.cos(w * t)[:, None, None] * a - 5 * w * np.sin(5 * w * t)[:, None, None] * b
    np.testing.assert_allclose(periodic_derivative(x, period), expected, rtol=0, atol=1e-11 * w)


def test_the_nyquist_term_is_dropped():
    """(-1)^k at N even: its samples fit any cos(pi N t / T + phi) and its derivative is not determined."""
    n, period = 40, 0.1
    x = np.cos(np.pi * np.arange(n))
    np.testing.assert_allclose(periodic_derivative(x, period), 0.0, atol=1e-12)
