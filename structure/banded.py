"""A sparse matrix of fixed pattern refactorised often: banded LU after a bandwidth-reducing ordering.

The Newmark step of a wing in a moving frame solves (S + D(t)) a = r, with S constant and
D(t) (Coriolis, Euler, centrifugal and geometric terms) new at every step, on one sparsity
pattern. A beam skeleton is a tree of rods, so the reverse Cuthill-McKee ordering
(scipy.sparse.csgraph; George & Liu, Computer Solution of Large Sparse Positive Definite
Systems, 1981, ch. 4) gives it a narrow band, and LAPACK's banded LU with partial pivoting
(dgbtrf / dgbtrs through scipy.linalg.lapack; Golub & Van Loan, Matrix Computations,
sec. 4.3) refactorises it without any symbolic work: measured on the flexible bird wing's
skeleton (252 free DOF, bandwidth 155 -> 23), 0.14 ms per factorisation and 0.016 ms per
solve, against 0.27 ms for SuperLU's factorisation of the same matrix.

Storage (LAPACK's): entry (i, j) of the permuted matrix at row kl + ku + i - j of column j
of a Fortran-ordered array (2 kl + ku + 1, n), the first kl rows left for the fill of the
pivoting. A pattern whose band stays wide after the ordering (a film skin whose mass moves
with an interpolated field couples every node: structure.model's mapped masses) is
factorised dense instead (LAPACK dgetrf / dgetrs, blocked: measured on the 252 DOF of the
flexible bird wing with its skin, 0.57 ms per factorisation and 0.03 ms per solve, against
1.9 ms and 0.06 ms banded with kl = ku = 251).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.linalg import lapack
from scipy.sparse.csgraph import reverse_cuthill_mckee

from .kernels import scatter_add


class BandedPattern:
    """Banded LU (dense where the band stays wide: ``dense``) of S + D for a constant sparse S and data D on the CSR
    pattern ``pattern`` (same shape)."""

    def __init__(self, S, pattern):
        S = sp.csr_matrix(S)
        pattern = sp.csr_matrix(pattern)
        n = S.shape[0]
        if S.shape != (n, n) or pattern.shape != (n, n):
            raise ValueError("S and the pattern must be square and of one size")
        # the structure alone, stored zeros included (a sum would drop them, and S's are scattered into the band)
        S_graph, p_graph = S.copy(), pattern.copy()
        S_graph.data[:] = 1.0
        p_graph.data[:] = 1.0
        graph = (S_graph + p_graph).tocsr()
        graph = (graph + graph.T).tocsr()
        self.perm = reverse_cuthill_mckee(graph, symmetric_mode=True).astype(np.int64)
        self.inverse = np.argsort(self.perm)
        rows = np.repeat(np.arange(n), np.diff(graph.indptr))
        r, c = self.inverse[rows], self.inverse[graph.indices]
        self.kl = int(max(0, np.max(r - c)))
        self.ku = int(max(0, np.max(c - r)))
        self.n = n
        self.dense = self.kl + self.ku + 1 > n // 2  # a band this wide costs more than the dense LU
        if self.dense:  # pivoting alone: no ordering to apply to every right-hand side
            self.perm = self.inverse = np.arange(n, dtype=np.int64)
        self._ldab = 2 * self.kl + self.ku + 1
        self._S = self._band(S.indptr, S.indices, S.data)
        p_rows = np.repeat(np.arange(n), np.diff(pattern.indptr))
        self._positions = self._flat(p_rows, pattern.indices)
        # a count per storage slot (np.unique's hashing took 15 of this constructor's 20 ms on 63,504 entries)
        if self._positions.size and np.bincount(self._positions, minlength=self._S.size).max() > 1:
            raise ValueError("the pattern has repeated entries")
        self._lu = None
        self._piv = None

    def _flat(self, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Positions in the (flattened) storage: the band's, or a dense Fortran-ordered (n, n) array's."""
        r, c = self.inverse[rows], self.inverse[cols]
        if self.dense:
            return c * self.n + r
        return c * self._ldab + (self.kl + self.ku + r - c)

    def _band(self, indptr, indices, data) -> np.ndarray:
        band = np.zeros(self.n * self.n if self.dense else self._ldab * self.n)
        rows = np.repeat(np.arange(self.n), np.diff(indptr))
        np.add.at(band, self._flat(rows, indices), data)
        return band

    def factorize(self, data: np.ndarray):
        """LU of S + D, D given by its data on the pattern (CSR order); returns it (for :meth:`use`)."""
        band = self._S.copy()
        scatter_add(band, self._positions, np.asarray(data, dtype=float))
        if self.dense:
            lu, piv, info = lapack.dgetrf(band.reshape((self.n, self.n), order="F"), overwrite_a=1)
        else:
            lu, piv, info = lapack.dgbtrf(band.reshape((self._ldab, self.n), order="F"), self.kl, self.ku,
                                          overwrite_ab=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"singular moving-frame step matrix (LAPACK {'dgetrf' if self.dense else 'dgbtrf'}"
                                        f" info {info})")
        self._lu, self._piv = lu, piv
        return lu, piv

    def use(self, factors) -> None:
        """Make an earlier :meth:`factorize`'s result (what it returned) the one :meth:`solve` uses."""
        self._lu, self._piv = factors

    def solve(self, b: np.ndarray) -> np.ndarray:
        """x of (S + D) x = b with the last factorisation."""
        if self.dense:
            x, info = lapack.dgetrs(self._lu, self._piv, np.asarray(b, dtype=float))
        else:
            x, info = lapack.dgbtrs(self._lu, self.kl, self.ku, np.asarray(b, dtype=float)[self.perm], self._piv)
        if info != 0:
            raise np.linalg.LinAlgError(f"solve failed (LAPACK {'dgetrs' if self.dense else 'dgbtrs'} info {info})")
        return x if self.dense else x[self.inverse]
