"""RBF interpolation (coupling/rbf.py): exactness for linear fields (the polynomial augmentation),
convergence for a smooth field, degenerate point sets, and agreement with scipy's RBFInterpolator."""

import numpy as np
import pytest
from scipy.interpolate import RBFInterpolator

from coupling.rbf import KERNELS, RBFMap, spanned_directions

# the Gaussian's system is ill-conditioned on fine point sets (the uncertainty principle of RBF
# interpolation, Schaback 1995); scipy says so, and the tests check the results themselves
pytestmark = pytest.mark.filterwarnings("ignore::scipy.linalg.LinAlgWarning")

RNG = np.random.default_rng(3)
CLOUD = RNG.uniform(-0.2, 0.2, size=(60, 3))  # a non-degenerate set of structure points
TARGETS = RNG.uniform(-0.25, 0.25, size=(40, 3))
RADIUS = {"wendland-c2": 0.25, "thin-plate": 0.1, "gaussian": 0.15}


@pytest.mark.parametrize("kernel", KERNELS)
def test_linear_fields_are_reproduced_and_rows_sum_to_one(kernel):
    """With the linear polynomial the interpolant of a + b . x is exactly a + b . x at every target (the
    saddle-point system's second block row forces it): 1e-10, round-off of the solve."""
    m = RBFMap(CLOUD, TARGETS, kernel, RADIUS[kernel])
    assert m.spanned == 3
    a, b = 0.3, np.array([1.5, -2.0, 0.7])
    np.testing.assert_allclose(m(a + CLOUD @ b), a + TARGETS @ b, rtol=0, atol=1e-10)
    np.testing.assert_allclose(m.H.sum(axis=1), 1.0, rtol=0, atol=1e-12)


@pytest.mark.parametrize("kernel", KERNELS)
def test_error_falls_with_refinement_for_a_smooth_field(kernel):
    """f = sin(6x) cos(4y) on a planar grid of spacing h: the interpolation error at interior points falls
    as the grid is refined (h = 0.1, 0.05, 0.025; fixed radius: the non-stationary setting, convergent for
    all three kernels; measured 0.044 -> 2.9e-3 -> 1.9e-4 Wendland, 0.023 -> 1.1e-3 -> 6.1e-5 thin-plate,
    0.022 -> 1.6e-4 -> 9e-8 Gaussian, whose finer grids are limited by the conditioning of its system),
    and the finest error is below 1e-3 of the field's amplitude."""
    def field(p):
        return np.sin(6 * p[:, 0]) * np.cos(4 * p[:, 1])

    probes = np.column_stack([RNG.uniform(-0.15, 0.15, 200), RNG.uniform(-0.15, 0.15, 200), np.zeros(200)])
    errors = []
    for h in (0.1, 0.05, 0.025):
        g = np.arange(-0.2, 0.2 + h / 2, h)
        x, y = np.meshgrid(g, g)
        nodes = np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)])
        m = RBFMap(nodes, probes, kernel, RADIUS[kernel])
        assert m.spanned == 2  # planar: the normal's polynomial term dropped
        errors.append(np.abs(m(field(nodes)) - field(probes)).max())
    assert errors[1] < 0.2 * errors[0] and errors[2] < 0.2 * errors[1], errors
    assert errors[2] < 1e-3


@pytest.mark.parametrize("kernel", ["thin-plate", "gaussian"])
def test_agrees_with_scipy_rbfinterpolator(kernel):
    """Same kernel, same linear polynomial: the interpolant equals scipy.interpolate.RBFInterpolator's (an
    independent implementation) to 1e-9 of the field."""
    f = np.cos(5 * CLOUD[:, 0]) + CLOUD[:, 1] * CLOUD[:, 2]
    ours = RBFMap(CLOUD, TARGETS, kernel, RADIUS[kernel])(f)
    eps = 1.0 if kernel == "thin-plate" else 1.0 / RADIUS[kernel]
    ref = RBFInterpolator(CLOUD, f, kernel="thin_plate_spline" if kernel == "thin-plate" else "gaussian",
                          epsilon=eps, degree=1)(TARGETS)
    np.testing.assert_allclose(ours, ref, rtol=0, atol=1e-9 * np.abs(f).max())


@pytest.mark.parametrize("kernel", KERNELS)
def test_collinear_and_planar_point_sets(kernel):
    """A straight spar is collinear, a skeleton planar: only the spanned polynomial terms are kept, and a
    field linear along the spanned directions is reproduced at targets off the line or plane (they see its
    projection)."""
    y = np.linspace(0.0, 0.25, 11)
    spar = np.column_stack([np.zeros_like(y), y, np.zeros_like(y)])
    off = np.column_stack([RNG.uniform(-0.1, 0.0, 30), RNG.uniform(0.0, 0.25, 30), RNG.uniform(-0.01, 0.01, 30)])
    m = RBFMap(spar, off, kernel, RADIUS[kernel])
    assert m.spanned == 1
    np.testing.assert_allclose(m(2.0 - 3.0 * y), 2.0 - 3.0 * off[:, 1], rtol=0, atol=1e-10)
    x, yy = np.meshgrid(np.linspace(-0.12, 0.0, 4), y)
    plate = np.column_stack([x.ravel(), yy.ravel(), np.zeros(x.size)])
    m = RBFMap(plate, off, kernel, RADIUS[kernel])
    assert m.spanned == 2
    np.testing.assert_allclose(m(1.0 + plate[:, 0] - plate[:, 1]), 1.0 + off[:, 0] - off[:, 1], rtol=0, atol=1e-10)
    centre, directions = spanned_directions(plate)
    assert abs(abs(directions[0] @ [0, 0, 1])) < 1e-12 and abs(directions[1] @ [0, 0, 1]) < 1e-12


def test_impossible_interpolation_is_refused():
    with pytest.raises(ValueError, match="coincide"):
        RBFMap(np.array([[0.0, 0, 0], [0.0, 0.1, 0], [0.0, 0.1, 0]]), TARGETS, "gaussian", 0.1)
    with pytest.raises(ValueError, match="unknown RBF kernel"):
        RBFMap(CLOUD, TARGETS, "multiquadric", 0.1)
    with pytest.raises(ValueError, match="radius"):
        RBFMap(CLOUD, TARGETS, "gaussian", 0.0)
    # a radius far beyond the points' extent makes every kernel flat over them (a hostile-file trial's 1e300 was
    # reported as coincident points); the points' own spacing decides what coincides
    for kernel in ("wendland-c2", "thin-plate", "gaussian"):
        with pytest.raises(ValueError, match="the kernel is flat over them"):
            RBFMap(CLOUD, TARGETS, kernel, 1e300)
    # one point: the constant alone, every target gets its value
    one = RBFMap(np.zeros((1, 3)), TARGETS, "wendland-c2", 0.1)
    np.testing.assert_allclose(one(np.array([2.5])), 2.5)


def test_wendland_is_compact_and_reports_uncovered_targets():
    """Wendland C2 vanishes beyond its radius and is C2 at it (phi(R) = phi'(R) = 0, phi(0) = 1); a target
    farther than R from every node follows the linear polynomial alone, which is reported. With a collinear spar the
    distances are measured along it (module docstring): a point 0.5 off the line is covered, and takes the weights
    of its station, bitwise; one beyond the spar's end is not."""
    from coupling.rbf import wendland_c2

    R = 0.12
    assert wendland_c2(np.array([0.0]), R)[0] == 1.0
    assert np.all(wendland_c2(np.array([R, 1.5 * R, 10.0]), R) == 0.0)
    h = 1e-6
    assert abs(wendland_c2(np.array([R - h]), R)[0]) < 1e-12  # (1 - q)^4 at the edge: flat to third order
    y = np.linspace(0.0, 1.0, 21)
    spar = np.column_stack([np.zeros_like(y), y, np.zeros_like(y)])
    m = RBFMap(spar, np.array([[0.0, 0.5, 0.0], [0.0, 0.5, 0.5], [0.0, 1.5, 0.0]]), "wendland-c2", R)
    assert m.uncovered == 1 and m.covering_radius == pytest.approx(0.5, abs=1e-15)  # the end's point, 0.5 beyond it
    np.testing.assert_array_equal(m.H[0], m.H[1])
    np.testing.assert_allclose(m(3.0 + 2.0 * y), [4.0, 4.0, 6.0], atol=1e-12)  # linear along the spar: exact
