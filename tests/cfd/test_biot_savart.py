"""Regularised Biot-Savart kernels against closed-form results."""

import numpy as np

import pytest

from cfd.biot_savart import (induced_velocity, lattice_ring_influence, lattice_strengths, lattice_velocity,
                             lattice_velocity_exact, lattice_velocity_serial)


def _soa(a, b):
    return (a[:, 0].copy(), a[:, 1].copy(), a[:, 2].copy(), b[:, 0].copy(), b[:, 1].copy(), b[:, 2].copy())


def test_finite_segment_matches_katz_plotkin_formula():
    """Far from the core the kernel is the singular law of K&P eq. 2.68 (finite straight segment).

    v = Gamma/(4 pi h) (cos beta1 - cos beta2) normal to the plane of the segment and the point.
    rc = 1e-8 m so the regularisation changes the result by (rc/h)^2 ~ 1e-16.
    """
    a = np.array([[0.0, -0.3, 0.0]])
    b = np.array([[0.0, 0.7, 0.0]])
    p = np.array([[0.4, 0.1, 0.0]])  # in the plane z = 0, distance h = 0.4 from the line
    v = induced_velocity(p, *_soa(a, b), np.array([2.0]), 1e-8, False)[0]
    h = 0.4
    cos1 = 0.4 / np.hypot(0.4, 0.4)  # angle at A between AB and AP
    cos2 = -0.6 / np.hypot(0.6, 0.4)  # angle at B between AB and BP
    expected = 2.0 / (4 * np.pi * h) * (cos1 - cos2)
    # segment along +y, point at +x: (dl x r) along y x x = -z
    np.testing.assert_allclose(v, [0.0, 0.0, -expected], rtol=1e-12, atol=1e-15)


def test_core_is_scully_vortex():
    """At distance h from the middle of a long segment: v = Gamma/(2 pi) h / (h^2 + rc^2) (module docstring)."""
    # half-length 100 m: the finite-length correction h^2 / (2 L^2) < 1e-7; longer segments
    # lose digits in |r1||r2| + r1.r2 (cancellation), which is why the check stops there
    a = np.array([[0.0, -100.0, 0.0]])
    b = np.array([[0.0, 100.0, 0.0]])
    rc = 0.01
    for h in (0.002, 0.01, 0.05):
        v = induced_velocity(np.array([[h, 0.0, 0.0]]), *_soa(a, b), np.array([1.0]), rc, False)[0]
        np.testing.assert_allclose(-v[2], h / (h * h + rc * rc) / (2 * np.pi), rtol=1e-6)
    # on the segment and at its end points the velocity is zero, not NaN
    on = induced_velocity(np.array([[0.0, 0.0, 0.0], [0.0, 100.0, 0.0]]), *_soa(a, b), np.array([1.0]), rc, False)
    assert np.all(on == 0.0)



def test_core_seen_from_a_vertex_of_a_chain_is_narrower():
    """Van Garrel's cut-off (module docstring): at a vertex of a straight chain (two long segments meeting at the
    point's foot) the swirl is Scully's vortex of radius rc / sqrt(2), not rc: the model as it is, pinned so that a
    change of it is deliberate (1e-5: the segments' finite length L changes it by h / L)."""
    joint = np.zeros((1, 3))
    a = np.array([[0.0, -1e4, 0.0], [0.0, 0.0, 0.0]])
    b = np.array([[0.0, 0.0, 0.0], [0.0, 1e4, 0.0]])
    rc = 0.01
    for h in (0.0025, 0.01, 0.02):
        v = induced_velocity(np.array([[h, 0.0, 0.0]]), *_soa(a, b), np.ones(2), rc, False)[0]
        np.testing.assert_allclose(-v[2], h / (h * h + 0.5 * rc * rc) / (2 * np.pi), rtol=1e-5)
    assert np.all(induced_velocity(joint, *_soa(a, b), np.ones(2), rc, False) == 0.0)

def test_mirror_image_equals_explicit_image_segments():
    """mirror=True equals adding the y-reflected segments with reversed circulation (1e-13)."""
    rng = np.random.default_rng(3)
    a = rng.normal(size=(50, 3))
    b = rng.normal(size=(50, 3))
    g = rng.normal(size=50)
    p = rng.normal(size=(20, 3))
    s = np.array([1.0, -1.0, 1.0])
    v_mirror = induced_velocity(p, *_soa(a, b), g, 1e-3, True)
    v_explicit = induced_velocity(p, *_soa(np.vstack([a, a * s]), np.vstack([b, b * s])), np.concatenate([g, -g]), 1e-3, False)
    np.testing.assert_allclose(v_mirror, v_explicit, rtol=0, atol=1e-13 * np.abs(v_explicit).max())


def test_exact_kernel_without_core():
    """rc = 0 (the wing's own segments at collocation points and bound-segment midpoints, cfd/uvlm.py):

    off the line the kernel is K&P eq. 2.68 itself (round-off, 1e-12); on the segment's own line
    (its midpoint, an end point, the extension where a neighbouring collinear segment's midpoint
    lies) the exact velocity is zero, and the kernel must return 0, not NaN (0/0 without a core).
    A segment in the symmetry plane y = 0 cancels with its image (a wing root chord on the plane).
    """
    a = np.array([[0.0, -0.3, 0.0]])
    b = np.array([[0.0, 0.7, 0.0]])
    v = induced_velocity(np.array([[0.4, 0.1, 0.0]]), *_soa(a, b), np.array([2.0]), 0.0, False)[0]
    expected = 2.0 / (4 * np.pi * 0.4) * (0.4 / np.hypot(0.4, 0.4) + 0.6 / np.hypot(0.6, 0.4))
    np.testing.assert_allclose(v, [0.0, 0.0, -expected], rtol=1e-12, atol=1e-15)
    on_line = np.array([[0.0, 0.2, 0.0], [0.0, -0.3, 0.0], [0.0, 0.7, 0.0], [0.0, 1.2, 0.0], [0.0, -5.0, 0.0]])
    out = induced_velocity(on_line, *_soa(a, b), np.array([2.0]), 0.0, False)
    assert np.all(out == 0.0)
    root = (np.array([[0.0, 0.0, 0.0]]), np.array([[-0.1, 0.0, 0.02]]))  # chordwise segment on y = 0
    p = np.array([[0.05, 0.3, -0.1], [-0.05, 0.0, 0.2]])
    v_pair = induced_velocity(p, *_soa(*root), np.array([1.0]), 0.0, True)
    v_one = induced_velocity(p, *_soa(*root), np.array([1.0]), 0.0, False)
    assert np.abs(v_pair).max() <= 1e-14 * np.abs(v_one).max()


# ------------------------------------------------------------------------- lattice kernels
def _random_lattice(rng, n_rows=7, n_cols=5):
    """A warped vertex grid (n_rows, n_cols, 3) and ring strengths (n_rows - 1, n_cols - 1)."""
    i, j = np.meshgrid(np.arange(n_rows), np.arange(n_cols), indexing="ij")
    grid = np.stack([0.02 * i, 0.03 * j + 0.01, np.zeros_like(i, dtype=float)], axis=-1)
    grid = grid + 0.004 * rng.normal(size=grid.shape)
    return grid, rng.normal(size=(n_rows - 1, n_cols - 1))


def _rings_as_segments(grid, gamma, rows=None, skip_side=None):
    """Four explicit segments per ring (no sharing), ring (i, j): (i,j)->(i,j+1)->(i+1,j+1)->(i+1,j)->(i,j).

    ``skip_side``: {row: side} leaves out side 0 (leading) or 2 (trailing) of that row's rings.
    """
    a, b, g = [], [], []
    for (i, j), gij in np.ndenumerate(gamma):
        if rows is not None and i not in rows:
            continue
        corners = [grid[i, j], grid[i, j + 1], grid[i + 1, j + 1], grid[i + 1, j]]
        for k in range(4):
            if skip_side is not None and skip_side.get(i) == k:
                continue
            a.append(corners[k])
            b.append(corners[(k + 1) % 4])
            g.append(gij)
    return np.array(a), np.array(b), np.array(g)


def _soa_grid(grid):
    flat = grid.reshape(-1, 3)
    return tuple(np.ascontiguousarray(flat[:, k]) for k in range(3))


@pytest.mark.parametrize("mirror", [False, True])
def test_lattice_kernel_equals_the_rings_segment_by_segment(mirror):
    """Shared segments with net strengths (lattice_strengths) equal four explicit segments per
    ring through the general kernel: superposition, so only round-off differs (1e-12)."""
    rng = np.random.default_rng(7)
    grid, gamma = _random_lattice(rng)
    g_s, g_c = lattice_strengths(gamma, grid.shape[1])
    pts = rng.normal(scale=0.1, size=(40, 3))
    a, b, g = _rings_as_segments(grid, gamma)
    expected = induced_velocity(pts, *_soa(a, b), g, 2e-3, mirror)
    for kernel in (lattice_velocity, lattice_velocity_serial):
        got = kernel(pts, *_soa_grid(grid), g_s, g_c, grid.shape[1], 0, 2e-3, 2e-3, mirror)
        np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_lattice_cores_by_row_and_exact_kernel_on_own_midpoints():
    """Rows below n_bound_rows take the bound core, the rest the wake core; the exact kernel
    (no core) gives a segment nothing at its own midpoint, like the general kernel with rc = 0."""
    rng = np.random.default_rng(8)
    grid, gamma = _random_lattice(rng)
    n_cols = grid.shape[1]
    g_s, g_c = lattice_strengths(gamma, n_cols)
    pts = rng.normal(scale=0.1, size=(30, 3))
    a, b, g = _segments_of(grid, g_s, g_c)
    bound = _bound_mask(grid.shape[0], n_cols, 3)
    expected = (induced_velocity(pts, *_soa(a[bound], b[bound]), g[bound], 5e-3, False)
                + induced_velocity(pts, *_soa(a[~bound], b[~bound]), g[~bound], 1e-3, False))
    got = lattice_velocity(pts, *_soa_grid(grid), g_s, g_c, n_cols, 3, 5e-3, 1e-3, False)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    # exact kernel on its own segment midpoints: a wing of two ring rows (vertex rows 0..2)
    wing = grid[:3]
    wg_s, wg_c = lattice_strengths(gamma[:2], n_cols)
    wa, wb, wgam = _segments_of(wing, wg_s, wg_c)
    mids = 0.5 * (wa + wb)
    exact = lattice_velocity_exact(mids, *_soa_grid(wing), wg_s, wg_c, n_cols, True)
    general = induced_velocity(mids, *_soa(wa, wb), wgam, 0.0, True)
    assert np.all(np.isfinite(exact))
    np.testing.assert_allclose(exact, general, rtol=0, atol=1e-12 * np.abs(general).max())


def _segments_of(grid, g_s, g_c):
    """The lattice's segments (spanwise then chordwise, vertex order) with their net strengths."""
    n_rows, n_cols = grid.shape[:2]
    flat = grid.reshape(-1, 3)
    a, b, g = [], [], []
    for v in range(n_rows * n_cols):
        if v % n_cols < n_cols - 1:
            a.append(flat[v]); b.append(flat[v + 1]); g.append(g_s[v])
        if v + n_cols < n_rows * n_cols:
            a.append(flat[v]); b.append(flat[v + n_cols]); g.append(g_c[v])
    return np.array(a), np.array(b), np.array(g)


def _bound_mask(n_rows, n_cols, n_bound_rows):
    """Same order as _segments_of: spanwise on rows < n_bound_rows, chordwise from rows < n_bound_rows - 1."""
    mask = []
    for v in range(n_rows * n_cols):
        row = v // n_cols
        if v % n_cols < n_cols - 1:
            mask.append(row < n_bound_rows)
        if v + n_cols < n_rows * n_cols:
            mask.append(row + 1 < n_bound_rows)
    return np.array(mask)


@pytest.mark.parametrize("tied", [False, True])
def test_ring_influence_matrix(tied):
    """Column r of lattice_ring_influence times gamma_r is the normal velocity of ring r; with
    ``tied`` the trailing-edge ring also owns the next (wake) ring row (the Kutta condition of
    cfd/uvlm.py), the shared segment cancelling. Against explicit rings, mirror on (1e-12)."""
    rng = np.random.default_rng(9)
    n_rows = 5 if tied else 4  # vertex rows: 3 ring rows on the wing (+ the tied wake row)
    grid, _ = _random_lattice(rng, n_rows=n_rows, n_cols=5)
    nc, ns = 3, 4
    gamma = rng.normal(size=(nc, ns))
    pts = rng.normal(scale=0.1, size=(12, 3))
    nrm = rng.normal(size=(12, 3))
    nrm /= np.linalg.norm(nrm, axis=1)[:, None]
    aic = lattice_ring_influence(pts, nrm, *_soa_grid(grid), 5, nc + 1, 0.0, 1e-3, tied, True)
    rings = np.concatenate([gamma, gamma[-1:]]) if tied else gamma
    # the trailing-edge ring and its tied ring share a segment with opposite strengths: left out
    a, b, g = _rings_as_segments(grid, rings, rows=range(nc), skip_side={nc - 1: 2} if tied else None)
    v = induced_velocity(pts, *_soa(a, b), g, 0.0, True)  # the wing: exact kernel
    if tied:
        a, b, g = _rings_as_segments(grid, rings, rows=[nc], skip_side={nc: 0})
        v += induced_velocity(pts, *_soa(a, b), g, 1e-3, True)  # the tied wake ring: wake core
    expected = np.einsum("ij,ij->i", v, nrm)
    np.testing.assert_allclose(aic @ gamma.ravel(), expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_aged_core_is_the_lamb_oseen_growth():
    """cfd.biot_savart.aged_regularisation: with no viscosity the cores are the fixed one; with viscosity nu and
    Squire's a1 a row of age t has the core rc^2 = rc0^2 + 4 alpha_L (nu + a1 |Gamma|) t (Lamb-Oseen with an eddy
    viscosity, Ramasamy & Leishman 2007), so a long straight wake segment induces the Scully profile
    Gamma / (2 pi) h / (h^2 + rc^2) of that core, at h = rc (the peak), 0.5 rc and 2 rc, to 1e-5 (the segment's
    finite length, 1200 core radii, leaves h^2 / (2 (L/2)^2) below 1e-5)."""
    from cfd.biot_savart import LAMB_OSEEN, aged_regularisation, lattice_regularisation, regularised_velocity

    # a lattice of two vertex rows (one spanwise segment per row, the second row 0.5 m behind and 'old')
    length, gamma, rc0, nu, a1, age = 4.0, 0.05, 1e-3, 1.5e-5, 6.5e-5, 0.2
    x = np.array([0.0, 0.0, -0.5, -0.5])
    y = np.array([-0.5 * length, 0.5 * length, -0.5 * length, 0.5 * length])
    z = np.zeros(4)
    g_s = np.array([0.0, 0.0, gamma, 0.0])  # only the old row's segment carries circulation
    g_c = np.zeros(4)
    ages = np.array([0.0, age])
    fixed = lattice_regularisation(x, y, z, 2, 0, rc0, rc0)
    still = aged_regularisation(x, y, z, 2, rc0, ages, g_s, g_c, 0.0, 0.0)
    np.testing.assert_array_equal(fixed[0], still[0])
    np.testing.assert_array_equal(fixed[1], still[1])
    eps = aged_regularisation(x, y, z, 2, rc0, ages, g_s, g_c, nu, a1)
    rc = np.sqrt(rc0**2 + 4.0 * LAMB_OSEEN * (nu + a1 * gamma) * age)
    assert rc > 2.5 * rc0  # 0.2 s of diffusion
    for h in (0.5 * rc, rc, 2.0 * rc):
        v = regularised_velocity(np.array([[-0.5, 0.0, h]]), x, y, z, g_s, g_c, *eps, 2, False)[0]
        expected = gamma / (2.0 * np.pi) * h / (h * h + rc * rc)
        assert abs(np.linalg.norm(v) - expected) <= 1e-5 * expected
