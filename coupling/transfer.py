"""Load and displacement transfer between the beam skeleton and the aerodynamic lattice.

Displacements (structure -> aero). A beam node n moves by u_n and turns by the small
rotation theta_n (its six DOFs). Every node predicts the motion of an aerodynamic point
x_a as a rigid link, u_n + theta_n x (x_a - x_n), and the RBF weights H_an
(``coupling.rbf``, rows summing to one) blend the predictions:

    u_a = sum_n H_an [ u_n + theta_n x (x_a - x_n) ]
        = (H u)_a + (H theta)_a x x_a - (H (theta x x))_a.

The rotations are carried: a wing whose only member is a leading-edge spar twists with
it (the trailing edge moves by theta x chord). A rigid motion of the skeleton (u_n = U +
Theta x (x_n - o), theta_n = Theta) gives every node the same prediction U + Theta x
(x_a - o), so the lattice moves rigidly, exactly, for any H whose rows sum to one — also
for degenerate (planar, collinear) skeletons, where H reproduces only the spanned
directions. Velocities follow from the nodal velocities by the same linear map.

Projected links (``links = "projected"``; a beam spline's rigid arms from its axis, as in MSC
Nastran's SPLINE2, here from the skeleton's plane too): the link starts at the point's image in
the skeleton, x^_a = sum_n H_an x_n (the RBF's interpolant of the node positions: the point's
projection onto the skeleton's plane, or onto its line for a single straight spar, wherever the
nodes lie in it exactly, as the bundled skeletons' do), and every node's rotation acts on the same
arm d_a = x_a - x^_a:

    u_a = sum_n H_an [ u_n + theta_n x (x_a - x^_a) ].

A rigid motion gives U + Theta x (x^_a - o) + Theta x (x_a - x^_a), rigid again, exactly, for any
H whose rows sum to one (a skeleton with a slight dihedral included). A flat lattice in a planar
skeleton's plane has d_a = 0 and follows the nodes' translations alone: the skin spans the rods
like a film, a rod's torsion moves none of it and its loads reach the rods as forces (the nodal
links hold it to each rod like a plate, so the skin's loads twist the thin battens,
docs/verification.md); a single straight spar's twist still turns its chords (d_a is the
chordwise offset). A skeleton spanning three directions reproduces every point (d_a = 0): its
rotations move the lattice through the translations they cause elsewhere only. Where the lattice
stations coincide with a spar's nodes the two links are the same operator.

Beam spline (``mapping = "beam-spline"``, coupling.beam_spline): for a skeleton that is a single chain of
rods along the span (a spar cranked or curved in the wing's plane with no rods across the chord, whose twist the
RBF cannot carry: docs/verification.md), H attaches each point to the chain at its spanwise station, linearly
between the two nodes around it, and the links above carry the rotations from there; rows sum to one, so all
that follows holds for it too.

Loads (aero -> structure) are the transpose: the force F_a at x_a gives every node
H_an F_a and the moment H_an (x_a - x_n) x F_a (H_an d_a x F_a with projected links),

    F_n = (H^T F)_n,    M_n = (H^T (x x F))_n - x_n x F_n,

so the virtual work is conserved by construction (sum_a F_a . u_a = sum_n F_n . u_n +
M_n . theta_n), and with rows of H summing to one the total force and the total
moment about any point are those of the aerodynamic loads (with projected links the forces'
moment about the nodes is that of F_a at sum_n H_an x_n = x^_a, the links' adds d_a x F_a).
Loads on clamped nodes are reacted by the hinge.

Both directions are one matrix T (3m x 6n), built once: row block a, column block n is
H_an [I, -[x_a - x_n]x] (H_an [I, -[d_a]x] with projected links), so x = T q for the nodal
vector q and the nodal loads are T^T F
(a product each way, instead of three products, two cross products and a scatter per call;
a coupled step calls them about ten times). Displacements are computed from the rows of the
distinct points (``distinct_operator``) and copied to coincident ones, which so move as one,
bitwise, whatever the matrix product's blocking.

Points attached to the clamped root (``fixed``: the lattice's root chord on a clamped
root batten) do not deflect, and their loads go straight to the root, where the hinge reacts
them (they are not transferred: coupling.beam.BeamStructure.last_loads puts them on the
nearest clamped node for the record): the rows of those points are zero in both directions, so
the virtual work stays conserved, and force and moment are conserved for the loads on the other
points.
Without it the interpolated field would move the root chord slightly, and with the wing
pair mirrored at y = 0 the root chord and its image would no longer lie on one line: their
bound vortices, a hair's breadth apart, would induce arbitrarily large velocities.
Units: m, rad, N, N m; all vectors in the wing frame.
Example::

    >>> import numpy as np
    >>> spar = np.column_stack([np.zeros(5), np.linspace(0.0, 0.2, 5), np.zeros(5)])
    >>> t = Transfer(spar, np.array([[-0.1, 0.2, 0.0]]), "thin-plate", 0.1)
    >>> u = np.zeros((5, 6)); u[:, 4] = 0.01                  # the spar twisted by 0.01 rad about y
    >>> t.displacements(u).round(6).tolist()                  # the trailing edge 0.1 m aft moves down
    [[0.0, 0.0, 0.001]]
"""

from __future__ import annotations

import numpy as np

from .beam_spline import beam_spline_weights
from .rbf import RBFMap


LINKS = ("nodal", "projected")
MAPPINGS = ("rbf", "beam-spline")


class Transfer:
    """Displacement and load transfer between structure nodes (n, 3) and aerodynamic points (m, 3).

    kernel, radius: of the RBF (``coupling.rbf``); fixed: (m,) bool, points attached to the clamped
    root; links: "nodal" or "projected" (module docstring); mapping: "rbf", or "beam-spline" along the chain of
    ``elements`` (k, 2) (coupling.beam_spline; kernel and radius unused). The operator is built once per run.
    """

    def __init__(self, nodes: np.ndarray, points: np.ndarray, kernel: str, radius: float, fixed=None,
                 links: str = "nodal", mapping: str = "rbf", elements=None):
        if links not in LINKS:
            raise ValueError(f"unknown links {links!r}; expected one of {LINKS}")
        if mapping not in MAPPINGS:
            raise ValueError(f"unknown mapping {mapping!r}; expected one of {MAPPINGS}")
        if mapping == "beam-spline" and elements is None:
            raise ValueError("the beam spline needs the chain's elements")
        self.links = links
        self.mapping = mapping
        self.nodes = np.asarray(nodes, dtype=float)
        self.points = np.asarray(points, dtype=float)
        fixed = np.zeros(len(self.points), bool) if fixed is None else np.asarray(fixed, bool)
        # Coincident points (the lattice vertices of a zero-length tip chord) are one point here and get one
        # displacement, bitwise: computed apart they could differ by round-off (1e-19 m), and vertices that
        # near each other make the UVLM's exact kernel singular.
        unique, first, inverse = np.unique(self.points, axis=0, return_index=True, return_inverse=True)
        self._inverse = inverse.ravel()
        if np.any(fixed != fixed[first][self._inverse]):
            raise ValueError("coincident aerodynamic points must be all fixed or all free")
        self.fixed = fixed
        self._points = unique
        if mapping == "rbf":
            self.rbf = RBFMap(self.nodes, unique, kernel, radius)
            self._H = self.rbf.H.copy()
        else:
            self.rbf = None
            self._H = beam_spline_weights(self.nodes, elements, unique)
        self._H[fixed[first]] = 0.0
        self._T_distinct = self._operator(self._H, unique)
        self._T = self._T_distinct.reshape(len(unique), 3, -1)[self._inverse].reshape(3 * len(self.points), -1)

    def _operator(self, H: np.ndarray, points: np.ndarray) -> np.ndarray:
        """T (3p, 6n) of the module docstring for ``points`` (p, 3) and their weights H (p, n)."""
        if self.links == "nodal":
            d = points[:, None, :] - self.nodes[None, :, :]  # x_a - x_n (p, n, 3)
        else:  # x_a - x^_a, the same arm for every node (p, 1, 3)
            d = (points - H @ self.nodes)[:, None, :]  # (fixed points' rows: H = 0, so T = 0 too)
        T = np.zeros((len(points), 3, len(self.nodes), 6))
        for i in range(3):
            T[:, i, :, i] = H
        # -[d]x theta = theta x d: rows (0, 1, 2) of -skew(d) are (0, d_z, -d_y), (-d_z, 0, d_x), (d_y, -d_x, 0)
        T[:, 0, :, 4], T[:, 0, :, 5] = H * d[..., 2], -H * d[..., 1]
        T[:, 1, :, 3], T[:, 1, :, 5] = -H * d[..., 2], H * d[..., 0]
        T[:, 2, :, 3], T[:, 2, :, 4] = H * d[..., 1], -H * d[..., 0]
        return T.reshape(3 * len(points), 6 * len(self.nodes))

    @property
    def operator(self) -> np.ndarray:
        """T (3m, 6n): flattened point displacements = T @ flattened nodal [u, theta] (module docstring)."""
        return self._T

    @property
    def distinct_operator(self) -> tuple[np.ndarray, np.ndarray]:
        """(T_d (3p, 6n), index (m,)): T's rows of the p distinct points and each point's distinct point, so that
        x = (T_d q).reshape(p, 3)[index] gives coincident points one displacement bitwise (a matrix product with T's
        repeated rows need not: a BLAS kernel may round a block's rows and the remainder's differently)."""
        return self._T_distinct, self._inverse

    @property
    def H(self) -> np.ndarray:
        """The interpolation weights (m, n) of every aerodynamic point (zero rows at the fixed points)."""
        return self._H[self._inverse]

    @property
    def uncovered(self) -> int:
        """Aerodynamic points beyond the support of every node (compact kernels): linear polynomial only (none with
        the beam spline)."""
        return 0 if self.rbf is None else self.rbf.uncovered

    @property
    def covering_radius(self) -> float:
        """The smallest compact-kernel radius [m] that leaves no aerodynamic point uncovered (RBFMap)."""
        return 0.0 if self.rbf is None else self.rbf.covering_radius

    def displacements(self, nodal: np.ndarray) -> np.ndarray:
        """Displacements (m, 3) of the aerodynamic points from nodal (n, 6) [u (m), theta (rad)]; applied to
        nodal velocities (n, 6) it gives the points' velocities."""
        return (self._T_distinct @ np.asarray(nodal, dtype=float).reshape(-1)).reshape(-1, 3)[self._inverse]

    def loads(self, forces: np.ndarray) -> np.ndarray:
        """Nodal loads (n, 6) [force (N), moment (N m)] of forces (m, 3) at the aerodynamic points: the
        transpose of :meth:`displacements`."""
        return (np.asarray(forces, dtype=float).reshape(-1) @ self._T).reshape(-1, 6)
