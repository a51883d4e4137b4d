"""Small numba kernels of the time stepping: sparse matrix-vector product and LU substitution.

For the few-hundred-DOF models of a wing the cost of a time step is dominated
by call overhead, not arithmetic; these kernels work on the raw CSR / CSC
arrays so that a Newmark step costs a few tens of microseconds.

The LU factors are SuperLU's (scipy.sparse.linalg.splu), which satisfy
Pr A Pc = L U with Pr[perm_r[i], i] = 1 and Pc[i, perm_c[i]] = 1 (scipy
documentation of SuperLU); L has a unit diagonal stored explicitly.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from numba import njit


@njit(cache=True)
def csr_matvec(indptr, indices, data, x, out):
    """out = A x for A in CSR arrays."""
    n = indptr.size - 1
    for i in range(n):
        s = 0.0
        for k in range(indptr[i], indptr[i + 1]):
            s += data[k] * x[indices[k]]
        out[i] = s


@njit(cache=True)
def lu_substitute(l_ptr, l_idx, l_val, l_diag, u_ptr, u_idx, u_val, u_diag, perm_r, perm_c, b, out, work):
    """Solve A x = b from Pr A Pc = L U (CSC factors): forward with L, backward with U, then permute."""
    n = b.size
    for i in range(n):
        work[perm_r[i]] = b[i]
    for j in range(n):  # L y = Pr b, column-oriented
        yj = work[j] / l_val[l_diag[j]]
        work[j] = yj
        for k in range(l_ptr[j], l_ptr[j + 1]):
            r = l_idx[k]
            if r > j:
                work[r] -= l_val[k] * yj
    for j in range(n - 1, -1, -1):  # U z = y
        zj = work[j] / u_val[u_diag[j]]
        work[j] = zj
        for k in range(u_ptr[j], u_ptr[j + 1]):
            r = u_idx[k]
            if r < j:
                work[r] -= u_val[k] * zj
    for i in range(n):  # x = Pc z
        out[i] = work[perm_c[i]]


@njit(cache=True)
def combine_rows(coef, stack, used, out):
    """out[r] = sum_k coef[r, k] stack[k] over the rows k listed in used (the non-zero coefficients)."""
    nnz = stack.shape[1]
    for r in range(coef.shape[0]):
        for k in used:
            c = coef[r, k]
            if c != 0.0:
                row = stack[k]
                for j in range(nnz):
                    out[r, j] += c * row[j]


@njit(cache=True)
def scatter_add(out, positions, values):
    """out[positions[k]] += values[k] (positions distinct): a loop, where numpy's fancy-indexed += gathers, adds and
    scatters with checks (measured on 63,504 entries: 1.3 ms against 0.05 ms)."""
    for k in range(positions.size):
        out[positions[k]] += values[k]


@njit(cache=True)
def scatter3(free, u, v, a, out):
    """out[0, free] = u, out[1, free] = v, out[2, free] = a (out zeroed by the caller)."""
    for k in range(free.size):
        j = free[k]
        out[0, j] = u[k]
        out[1, j] = v[k]
        out[2, j] = a[k]


def _diagonal_positions(m: sp.csc_matrix) -> np.ndarray:
    n = m.shape[0]
    pos = np.full(n, -1, dtype=np.int64)
    cols = np.repeat(np.arange(n), np.diff(m.indptr))
    on_diag = np.flatnonzero(m.indices == cols)
    pos[cols[on_diag]] = on_diag
    if np.any(pos < 0):
        raise ValueError("singular factor: a zero pivot")
    return pos


class Factorized:
    """A sparse matrix factorised once by SuperLU, solved by the numba substitution kernel."""

    def __init__(self, A):
        from scipy.sparse.linalg import splu

        lu = splu(sp.csc_matrix(A))
        L = sp.csc_matrix(lu.L)
        U = sp.csc_matrix(lu.U)
        self._args = (
            L.indptr.astype(np.int64), L.indices.astype(np.int64), L.data, _diagonal_positions(L),
            U.indptr.astype(np.int64), U.indices.astype(np.int64), U.data, _diagonal_positions(U),
            lu.perm_r.astype(np.int64), lu.perm_c.astype(np.int64),
        )
        self.n = A.shape[0]
        self._work = np.empty(self.n)

    def solve(self, b: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        out = np.empty(self.n) if out is None else out
        lu_substitute(*self._args, np.ascontiguousarray(b, dtype=np.float64), out, self._work)
        return out


class CSR:
    """CSR arrays of a sparse matrix for the numba product (pattern fixed, data replaceable).

    ``fixed``: the data never change, so stored zeros are dropped (a beam's stiffness on the pattern it shares with
    a mass matrix that couples every DOF: structure.model's mapped masses). A pattern that holds every entry in
    row order is multiplied as the dense array it is (BLAS dgemv: measured on 252 DOF, 9 us against 68 us)."""

    def __init__(self, A, fixed: bool = False):
        A = sp.csr_matrix(A, copy=fixed)
        if fixed:
            A.eliminate_zeros()
        self.indptr = A.indptr.astype(np.int64)
        self.indices = A.indices.astype(np.int64)
        self.data = np.ascontiguousarray(A.data, dtype=np.float64)
        self.n = A.shape[0]
        n = self.n
        self.full = (A.shape == (n, n) and self.indices.size == n * n
                     and np.array_equal(self.indptr, n * np.arange(n + 1))
                     and np.array_equal(self.indices, np.tile(np.arange(n), n)))

    def dot(self, x: np.ndarray, out: np.ndarray | None = None, data: np.ndarray | None = None) -> np.ndarray:
        out = np.empty(self.n) if out is None else out
        data = self.data if data is None else data
        if self.full:
            return np.dot(data.reshape(self.n, self.n), x, out=out)
        csr_matvec(self.indptr, self.indices, data, x, out)
        return out
