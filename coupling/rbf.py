"""Radial-basis-function interpolation from the structure's points to the aerodynamic points.

A field f known at the structure points x_j (j = 1..n) is interpolated as

    s(x) = sum_j w_j phi(|x - x_j|) + c_0 + sum_k c_k (x - x_0) . e_k,

with the linear polynomial of the directions e_k the points span (x_0 their centroid),
and the weights from the saddle-point system (Wendland, Scattered Data Approximation,
2005, ch. 8; Beckert & Wendland 2001, Aerosp. Sci. Technol. 5, for fluid-structure
coupling):

    [ Phi  P ] [w]   [f]
    [ P^T  0 ] [c] = [0],     Phi_ij = phi(|x_i - x_j|),  P = [1, (x - x_0) . e_k].

The interpolation is linear in f: s(aero points) = H f, with the operator
H = [Phi_aj  P_a] A^-1 [I; 0] (aero points x structure points) built once
(:class:`RBFMap`). Because the constant and the linear terms are reproduced exactly,
every row of H sums to one and H reproduces every field linear in the spanned
directions — the property that makes rigid motions exact and loads through H^T
conservative (``coupling.transfer``).

Kernels (r distance, R the support radius or shape length, ``[coupling] rbf_radius``):

- ``wendland-c2``: phi = (1 - r/R)^4 (4 r/R + 1) for r < R, else 0 (Wendland 1995): compact
  support, positive definite in three dimensions; Phi is sparse (neighbours from
  ``scipy.spatial.cKDTree``, solved with ``scipy.sparse``);
- ``thin-plate``: phi = r^2 log r (Duchon 1977), conditionally positive definite of order 2,
  so the linear polynomial is required (as in ``scipy.interpolate.RBFInterpolator``);
- ``gaussian``: phi = exp(-(r/R)^2), positive definite.

Degenerate point sets: a wing skeleton is planar, a single straight spar collinear. The
directions the points span are found from the singular values of the centred
coordinates; the polynomial keeps only those (a collinear set: 1 and the coordinate along
the line), and the kernel's distances are measured in the same span: a target point is
projected onto the points' affine hull first. A collinear spar's weights then depend on the
coordinate along the spar alone, so a lattice point behind the spar follows the spar's section
at its station (coupling.transfer's rigid link adds the offset), and a pure bending of the spar
moves the chords without twisting them. With distances in space the weights varied along the
chord: a bending of the Goland wing's spar to 0.1 m at the tip twisted its chords by up to
3.3e-3 rad, a tenth of the bending slope, a coupling of bending into the aerodynamic incidence
that the structure does not have (found in a review, 2026-12-24). A planar skeleton under a flat
lattice in its plane is unchanged by the projection. Interpolation is impossible, and refused
with a ValueError, for coincident points and for fewer points than polynomial terms. Example::

    >>> import numpy as np
    >>> spar = np.column_stack([np.zeros(5), np.linspace(0.0, 1.0, 5), np.zeros(5)])
    >>> m = RBFMap(spar, np.array([[0.1, 0.35, 0.0]]), "wendland-c2", 0.6)
    >>> m.spanned, bool(np.isclose(m.H.sum(), 1.0))
    (1, True)
"""

from __future__ import annotations

import warnings

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.spatial import cKDTree

KERNELS = ("wendland-c2", "thin-plate", "gaussian")

RADIUS_MAX_EXTENTS = 1e3
"""The largest RBF radius (or shape length) in extents of the structure points: beyond it every kernel is flat over
them (Wendland's and the Gaussian's near 1, the thin-plate spline's -r^2 log R of rank 5) and the interpolation
singular; a radius of 1e300 was reported as coincident points (a hostile-file trial)."""


def wendland_c2(r: np.ndarray, radius: float) -> np.ndarray:
    """phi(r) = (1 - r/R)^4 (4 r/R + 1) for r < R, 0 beyond (Wendland 1995) [-]."""
    q = np.asarray(r, dtype=float) / radius
    return np.where(q < 1.0, (1.0 - q) ** 4 * (4.0 * q + 1.0), 0.0)


def thin_plate(r: np.ndarray, radius: float) -> np.ndarray:
    """phi(r) = r^2 log r (Duchon 1977); 0 at r = 0. ``radius`` only scales lengths (phi(r/R) differs from
    phi(r) by a multiple of r^2, which the interpolant absorbs: the result does not depend on it)."""
    r = np.asarray(r, dtype=float) / radius
    return np.where(r > 0.0, r * r * np.log(np.where(r > 0.0, r, 1.0)), 0.0)


def gaussian(r: np.ndarray, radius: float) -> np.ndarray:
    """phi(r) = exp(-(r/R)^2) [-]."""
    q = np.asarray(r, dtype=float) / radius
    return np.exp(-q * q)


_FUNCTIONS = {"wendland-c2": wendland_c2, "thin-plate": thin_plate, "gaussian": gaussian}


def spanned_directions(points: np.ndarray, tolerance: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """(centroid (3,), unit directions (k, 3)) of the affine hull of ``points`` (n, 3): the right singular
    vectors of the centred coordinates whose singular values exceed ``tolerance`` x the largest.

    A direction a thousand times thinner than the longest (a beam skeleton with a slight dihedral or a
    rounding-level kink) is dropped: its polynomial column would be near-singular against the kernel
    block and amplify noise. The kept directions still reproduce a constant and the linear field along
    the skeleton exactly; the rigid-link blending of coupling.transfer carries the rigid rotation."""
    points = np.asarray(points, dtype=float)
    centre = points.mean(axis=0)
    if points.shape[0] < 2:
        return centre, np.zeros((0, 3))
    _, s, vt = np.linalg.svd(points - centre, full_matrices=False)
    keep = s > tolerance * max(float(s[0]), 1e-300)
    return centre, vt[keep]


class RBFMap:
    """The interpolation operator H (n_aero, n_structure) from ``source`` points to ``target`` points.

    source (n, 3), target (m, 3) [m]; kernel one of KERNELS; radius [m]. ``H`` is dense (the
    inverse of the sparse Wendland system is not sparse); ``spanned`` the number of polynomial
    directions kept; ``uncovered`` the target points beyond the support of every source point
    (Wendland only: they follow the linear polynomial alone), and ``covering_radius`` [m] the smallest radius that
    leaves none (the largest distance from a target point to its nearest source point; 0 for the global kernels).
    """

    def __init__(self, source: np.ndarray, target: np.ndarray, kernel: str, radius: float):
        source = np.asarray(source, dtype=float)
        target = np.asarray(target, dtype=float)
        if kernel not in _FUNCTIONS:
            raise ValueError(f"unknown RBF kernel {kernel!r}; expected one of {KERNELS}")
        if not (radius > 0.0 and np.isfinite(radius)):
            raise ValueError(f"the RBF radius must be a positive length, got {radius!r}")
        if source.ndim != 2 or source.shape[1] != 3 or source.shape[0] == 0:
            raise ValueError("the RBF needs at least one structure point, given as (n, 3)")
        if not (np.all(np.isfinite(source)) and np.all(np.isfinite(target))):
            raise ValueError("RBF points must be finite")
        size = float(np.ptp(source, axis=0).max()) if source.shape[0] > 1 else radius
        if source.shape[0] > 1 and radius > RADIUS_MAX_EXTENTS * size:
            raise ValueError(f"the RBF radius {radius:g} m is more than {RADIUS_MAX_EXTENTS:g} times the structure "
                             f"points' extent ({size:g} m): the kernel is flat over them and their interpolation "
                             "singular; give a radius of the order of the points' spacing")
        tree = cKDTree(source)
        pairs = tree.query_pairs(1e-9 * size if source.shape[0] > 1 and size > 0.0 else 1e-9 * radius)
        if pairs:
            i, j = sorted(pairs)[0]
            raise ValueError(f"RBF interpolation is impossible: structure points {i} and {j} coincide at {source[i]}")
        centre, directions = spanned_directions(source)
        self.kernel, self.radius = kernel, float(radius)
        self.centre, self.directions = centre, directions
        self.spanned = int(directions.shape[0])
        n, n_poly = source.shape[0], 1 + self.spanned
        if n < n_poly:
            raise ValueError(f"RBF interpolation is impossible with {n} structure points for {n_poly} polynomial terms")
        P_s = self._polynomial(source)
        P_a = self._polynomial(target)
        if self.spanned < 3:  # the kernel's distances in the points' span, as the polynomial's (module docstring)
            target = self.project(target)
        if kernel == "wendland-c2":
            phi_ss = self._sparse_kernel(tree, tree, n, n)
            phi_as = self._sparse_kernel(cKDTree(target), tree, target.shape[0], n)
            self.ill_conditioned = None  # (a sparse LU of a compactly supported kernel: well-posed)
            self.uncovered = int(np.sum(np.asarray(abs(phi_as).sum(axis=1)).ravel() == 0.0))
            # the radius that would cover every target point: its largest distance to the nearest source point
            self.covering_radius = float(tree.query(target)[0].max()) if target.shape[0] else 0.0
            A = sp.bmat([[phi_ss, sp.csc_matrix(P_s)], [sp.csc_matrix(P_s.T), None]], format="csc")
            rhs = np.vstack([phi_as.toarray().T, P_a.T])
            try:
                X = spla.splu(A).solve(rhs)
            except RuntimeError as error:
                raise ValueError(f"RBF interpolation is impossible: singular system ({error})") from None
        else:
            f = _FUNCTIONS[kernel]
            phi_ss = f(np.linalg.norm(source[:, None, :] - source[None, :, :], axis=-1), radius)
            phi_as = f(np.linalg.norm(target[:, None, :] - source[None, :, :], axis=-1), radius)
            self.uncovered = 0  # global kernels reach every point; the farthest one's distance, for the caller
            self.covering_radius = float(tree.query(target)[0].max()) if target.shape[0] else 0.0
            A = np.block([[phi_ss, P_s], [P_s.T, np.zeros((n_poly, n_poly))]])
            try:
                # an ill-conditioned solve is kept (its weights may still interpolate well: the refinement tests'
                # Gaussians) and said in ``ill_conditioned``, not printed to the user (a user's trial saw scipy's)
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", la.LinAlgWarning)
                    X = la.solve(A, np.vstack([phi_as.T, P_a.T]), assume_a="sym")
                self.ill_conditioned = next((str(w.message) for w in caught
                                             if issubclass(w.category, la.LinAlgWarning)), None)
            except la.LinAlgError as error:
                raise ValueError(f"RBF interpolation is impossible: singular system ({error})") from None
        if not np.all(np.isfinite(X)):
            raise ValueError("RBF interpolation is impossible: the system is singular")
        self.H = np.ascontiguousarray(X[:n].T)

    def project(self, points: np.ndarray) -> np.ndarray:
        """The points (m, 3) projected onto the source points' affine hull (the spanned directions through their
        centroid) [m]; themselves for a source set spanning three directions."""
        points = np.asarray(points, dtype=float)
        if self.spanned == 3:
            return points.copy()
        return self.centre + ((points - self.centre) @ self.directions.T) @ self.directions

    def _polynomial(self, points: np.ndarray) -> np.ndarray:
        """[1, (x - x_0) . e_k] (m, 1 + k)."""
        return np.hstack([np.ones((points.shape[0], 1)), (points - self.centre) @ self.directions.T])

    def _sparse_kernel(self, rows: cKDTree, cols: cKDTree, n_rows: int, n_cols: int) -> sp.csc_matrix:
        # the "ndarray" form keeps the pairs at distance 0 (the diagonal, a target point on a node)
        d = rows.sparse_distance_matrix(cols, self.radius, output_type="ndarray")
        return sp.csc_matrix((wendland_c2(d["v"], self.radius), (d["i"], d["j"])), shape=(n_rows, n_cols))

    def __call__(self, values: np.ndarray) -> np.ndarray:
        """Interpolated values at the target points, H values ((n, ...) -> (m, ...))."""
        return np.tensordot(self.H, np.asarray(values, dtype=float), axes=1)
