"""structure.banded: the banded LU of S + D after the reverse Cuthill-McKee ordering.

Reference: a direct sparse solve (scipy.sparse.linalg.spsolve, SuperLU) of the same matrix;
the two are different factorisations of one well-conditioned matrix, so they agree to a
few hundred ulps (tolerance 1e-12 relative).
"""

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.sparse.linalg import spsolve

from structure.banded import BandedPattern


def _scrambled_chain(n: int, seed: int):
    """A symmetric positive definite tridiagonal-block matrix (a chain of 3-DOF nodes) with its DOFs numbered
    at random (wide band until reordered), and a non-symmetric pattern matrix on its pattern."""
    rng = np.random.default_rng(seed)
    blocks = n // 3
    A = sp.lil_matrix((n, n))
    for b in range(blocks):
        i = slice(3 * b, 3 * b + 3)
        A[i, i] = A[i, i] + np.eye(3) * 4.0
        if b + 1 < blocks:
            j = slice(3 * b + 3, 3 * b + 6)
            c = rng.normal(size=(3, 3)) * 0.3
            A[i, j] = c
            A[j, i] = c.T
    order = rng.permutation(n)
    S = sp.csr_matrix(A)[order][:, order]
    pattern = S.copy()
    pattern.data = rng.normal(size=pattern.nnz) * 0.2  # non-symmetric values (Coriolis-like)
    return S, pattern


def test_banded_solve_matches_sparse_direct_solve():
    S, pattern = _scrambled_chain(60, 1)
    banded = BandedPattern(S, pattern)
    coo = S.tocoo()
    assert np.abs(coo.row - coo.col).max() > 40  # scrambled: nearly full
    assert banded.kl <= 8 and banded.ku <= 8  # RCM recovers about the chain's band (5 in block order)
    b = np.random.default_rng(2).normal(size=60)
    for scale in (0.0, 1.0, -0.7):
        data = scale * pattern.data
        banded.factorize(data)
        A = (S + sp.csr_matrix((data, pattern.indices, pattern.indptr), shape=S.shape)).tocsc()
        np.testing.assert_allclose(banded.solve(b), spsolve(A, b), rtol=1e-12, atol=1e-12 * np.abs(b).max())


def test_a_pattern_that_stays_wide_is_factorised_dense():
    """A pattern that couples every DOF (a skin moved with an interpolated field, structure.model's mapped masses)
    keeps its band after the ordering: factorised dense (LAPACK dgetrf), with the same solutions as the direct
    sparse solve; the chain's narrow band stays banded."""
    S, pattern = _scrambled_chain(60, 3)
    rng = np.random.default_rng(4)
    coupling = rng.normal(size=(60, 5))
    S = (S + sp.csr_matrix(0.05 * coupling @ coupling.T)).tocsr()  # SPD, every DOF coupled with every other
    full = sp.csr_matrix(np.ones((60, 60)))
    dense = BandedPattern(S, full)
    assert dense.dense and not BandedPattern(*_scrambled_chain(60, 3)).dense
    b = rng.normal(size=60)
    for scale in (0.0, 1.0, -0.7):
        data = scale * rng.normal(size=full.nnz) * 0.01
        dense.factorize(data)
        A = (S + sp.csr_matrix((data, full.indices, full.indptr), shape=S.shape)).tocsc()
        np.testing.assert_allclose(dense.solve(b), spsolve(A, b), rtol=1e-12, atol=1e-12 * np.abs(b).max())
    with pytest.raises(np.linalg.LinAlgError):
        BandedPattern(sp.csr_matrix((60, 60)), full).factorize(np.zeros(full.nnz))


def test_banded_refuses_a_singular_matrix():
    S = sp.identity(6, format="csr")
    banded = BandedPattern(S, S)
    with pytest.raises(np.linalg.LinAlgError):
        banded.factorize(-np.ones(6))
