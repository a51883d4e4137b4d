"""Theodorsen's function (cfd/theodorsen.py) against its published table, and its steady and negative-frequency
values."""

import numpy as np
import pytest

from cfd.theodorsen import theodorsen

# C(k) = F + i G to four decimals (Theodorsen 1935, NACA Report 496, as tabulated in Bisplinghoff, Ashley & Halfman,
# Aeroelasticity, 1955)
TABLE = [(0.1, 0.8319, -0.1723), (0.5, 0.5979, -0.1507), (1.0, 0.5394, -0.1003)]


@pytest.mark.parametrize("k, F, G", TABLE)
def test_theodorsen_function_is_the_tabulated_one(k, F, G):
    """To the table's four decimals (5e-5)."""
    c = complex(theodorsen(k))
    assert c.real == pytest.approx(F, abs=5e-5) and c.imag == pytest.approx(G, abs=5e-5)


def test_steady_high_frequency_and_negative_frequency_limits():
    """C(0) = 1 (the Hankel form is singular there: it gave NaN), C -> 1/2 as k -> infinity, and C(-k) = conj C(k)
    (a real motion's negative frequency; the Hankel form gave 1.52 + 0.70i at k = -0.1), arrays as scalars."""
    assert complex(theodorsen(0.0)) == 1.0
    assert abs(complex(theodorsen(1e3)) - 0.5) < 1e-3
    k = np.array([0.05, 0.3, 2.0])
    np.testing.assert_array_equal(theodorsen(-k), np.conj(theodorsen(k)))
    np.testing.assert_array_equal(theodorsen(np.array([0.0, 0.3]))[1], theodorsen(0.3))
