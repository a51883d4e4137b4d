"""structure.kernels.CSR: the product A x of a fixed pattern, against scipy.sparse's own product of the same matrix
(one summation order against another: to 1e-13 of the largest term)."""

import numpy as np
import scipy.sparse as sp

from structure.kernels import CSR


def _check(product, A, x):
    np.testing.assert_allclose(product, A @ x, rtol=0.0, atol=1e-13 * (np.abs(A) @ np.abs(x)).max())


def test_a_full_pattern_is_multiplied_as_a_dense_array_with_its_data_replaced():
    rng = np.random.default_rng(5)
    n = 40
    A = sp.csr_matrix(np.ones((n, n)))  # every entry stored: the frame's pattern where a mapped mass couples all DOFs
    csr = CSR(A)
    assert csr.full
    x = rng.normal(size=n)
    for _ in range(2):
        data = rng.normal(size=n * n)  # the CSR order of a full pattern is the row-major dense order
        _check(csr.dot(x, data=data), sp.csr_matrix((data, A.indices, A.indptr), shape=(n, n)), x)


def test_a_fixed_matrix_drops_its_stored_zeros_and_keeps_its_product():
    """A beam's stiffness stored on the dense pattern of its mass matrix: its zeros are dropped (the sparse product),
    the product is the matrix's; a pattern missing one entry, or with its columns out of order, is not taken as
    dense."""
    rng = np.random.default_rng(6)
    n = 30
    K = sp.random(n, n, density=0.1, random_state=7, format="csr") + sp.identity(n)
    on_full = sp.csr_matrix((K.toarray().ravel(), np.tile(np.arange(n), n), np.arange(0, n * n + 1, n)), shape=(n, n))
    assert on_full.nnz == n * n  # its zeros stored
    fixed = CSR(on_full, fixed=True)
    assert not fixed.full and fixed.data.size == K.nnz and on_full.nnz == n * n  # the caller's matrix untouched
    x = rng.normal(size=n)
    _check(fixed.dot(x), K, x)
    missing = sp.csr_matrix(np.ones((n, n)))
    missing.data[7] = 0.0
    missing.eliminate_zeros()
    assert not CSR(missing).full
    _check(CSR(missing).dot(x), missing, x)
    unsorted = sp.csr_matrix((np.arange(1.0, n * n + 1), np.tile(np.arange(n)[::-1], n), np.arange(0, n * n + 1, n)),
                             shape=(n, n))
    assert not CSR(unsorted).full
    _check(CSR(unsorted).dot(x), unsorted, x)
