"""Dense linear solve for the influence system (numba, serial).

Gaussian elimination with partial pivoting (Golub & Van Loan, Matrix Computations,
alg. 3.4.1). The UVLM systems are small (up to about a thousand unknowns) and solved
once per step; a serial kernel avoids the BLAS thread pool competing with the numba
thread pool of the Biot-Savart kernels (numpy.linalg.solve took 65 ms for n = 160 on a
busy 2-core machine, this takes about 1 ms).
"""

from numba import njit


@njit(cache=True, fastmath=False)
def solve(a, b):
    """x with a x = b for a square matrix a (n, n) and b (n,); a and b are not modified."""
    return solve_columns(a, b.copy().reshape(b.shape[0], 1))[:, 0]


@njit(cache=True, fastmath=False)
def solve_columns(a, b):
    """x with a x = b for a square matrix a (n, n) and right-hand sides b (n, k); a and b are not modified."""
    n = a.shape[0]
    k_cols = b.shape[1]
    m = a.copy()
    x = b.copy()
    for k in range(n):
        p = k
        big = abs(m[k, k])
        for i in range(k + 1, n):
            if abs(m[i, k]) > big:
                big = abs(m[i, k])
                p = i
        if big == 0.0:
            raise ValueError("singular influence matrix")
        if p != k:
            for j in range(n):
                t = m[k, j]
                m[k, j] = m[p, j]
                m[p, j] = t
            for c in range(k_cols):
                t = x[k, c]
                x[k, c] = x[p, c]
                x[p, c] = t
        inv = 1.0 / m[k, k]
        for i in range(k + 1, n):
            f = m[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, n):
                    m[i, j] -= f * m[k, j]
                for c in range(k_cols):
                    x[i, c] -= f * x[k, c]
    for c in range(k_cols):
        for k in range(n - 1, -1, -1):
            s = x[k, c]
            for j in range(k + 1, n):
                s -= m[k, j] * x[j, c]
            x[k, c] = s / m[k, k]
    return x
