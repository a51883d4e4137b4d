"""Beam spline: the weights that attach each aerodynamic point to a single chain of rods, station by station.

A wing whose skeleton is one spar cranked or curved in the wing's plane, with no rods across the chord, cannot be
interpolated by an RBF over the skeleton's nodes: the RBF spans the plane the spar spans, so it reproduces every
point of the chord in that plane, and the blend of the nodes' rigid links cancels the chordwise arm
(sum_n H_an theta x (x_a - x_n) = theta x (x_a - sum_n H_an x_n) = 0 for a uniform twist theta; coupling.transfer):
the spar's twist no longer turns the chords (the same with projected links beside a clamped root batten, whose
plane holds the chords; fsi.builders refuses both). A spar bent out of that plane (a gull wing) keeps its chords
off the RBF's plane and its twist, and may use either. The beam spline attaches every point to the chain at its own
spanwise station instead, as a rib would attach a chord to the spar:

    s_a = x_a . e,    the station along the span axis e (the wing frame's y),
    p_a = (1 - xi) x_i + xi x_j,    H_ai = 1 - xi,  H_aj = xi,   xi = (s_a - s_i) / (s_j - s_i),

with (i, j) the chain's element whose stations enclose s_a; a point beyond the chain's ends takes its end
node alone (weight 1: the end's rigid link). coupling.transfer then carries each node's rotation on the arm
from the chain (links = "projected": d_a = x_a - p_a, the chord's rigid arm from its station's point on the
spar; links = "nodal": the arm from each of the two nodes). A rigid motion of the chain is reproduced
exactly (the nodes' displacements are linear along a straight element, and a crank lies on a node), so the
lattice moves rigidly and the transposed loads keep the total force and moment; a uniform twist theta turns
every chord by theta about the spar, the straight spar's rigid-link result, now for any shape of the chain.

The attachment is along streamwise strips (the arms lie in planes s = constant, normal to the span axis),
which is how a swept or cranked wing's ribs usually run. Between two nodes the displacement is linear in the
station: the beam's own (cubic) deflection between its nodes is not followed, an error of at most h^2 / 8 times
the curvature on elements of length h (for a cantilever under a tip load, 3 / (8 N^2) of the tip deflection on N
elements: 0.375 % on 10; tests/coupling/test_beam_spline.py), which falls with the elements. MSC Nastran's
SPLINE2 is a beam spline of the same kind (an interpolation along the elastic axis with rigid arms), with its
arms normal to the axis.

The chain is the skeleton's elements off the clamped root (fsi.builders: the root batten that lies on the
root chord is clamped and carries nothing); they must form one path of strictly increasing station from the
root to the tip. A branched skeleton (battens across the chord) is the RBF's to interpolate between its rods,
and is refused here with the node where it branches. Units: m.

Example (a spar cranked aft over its outer half; the chord at y = 0.75 m takes the two nodes around it)::

    >>> import numpy as np
    >>> nodes = np.array([[0.0, 0.0, 0.0], [0.0, 0.5, 0.0], [-0.15, 1.0, 0.0]])
    >>> H = beam_spline_weights(nodes, np.array([[0, 1], [1, 2]]), np.array([[-0.3, 0.75, 0.0]]))
    >>> H.round(3).tolist()
    [[0.0, 0.5, 0.5]]
"""

from __future__ import annotations

import numpy as np


def chain_nodes(nodes: np.ndarray, elements: np.ndarray, span_axis=(0.0, 1.0, 0.0)) -> np.ndarray:
    """The nodes of a single chain of elements (k, 2), ordered by increasing station along ``span_axis``; a
    ValueError naming the element or node where the elements repeat, branch, leave a gap, close a loop or do not
    advance along the span."""
    nodes = np.asarray(nodes, dtype=float)
    elements = np.asarray(elements, dtype=int).reshape(-1, 2)
    if elements.shape[0] == 0:
        raise ValueError("the beam spline needs at least one element off the clamped root")
    if elements.min() < 0 or elements.max() >= nodes.shape[0]:
        raise ValueError(f"an element refers to a node outside the {nodes.shape[0]} nodes given")
    pairs = np.sort(elements, axis=1)
    if np.any(pairs[:, 0] == pairs[:, 1]):
        raise ValueError(f"element {int(np.flatnonzero(pairs[:, 0] == pairs[:, 1])[0])} joins a node to itself")
    _, inverse, count = np.unique(pairs, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    twice = np.flatnonzero(count[inverse] > 1)
    if twice.size:
        a, b = np.flatnonzero(inverse == inverse[twice[0]])[:2]
        raise ValueError(f"elements {int(a)} and {int(b)} join the same nodes {int(pairs[a, 0])} and "
                         f"{int(pairs[a, 1])}")
    used = np.unique(elements)
    degree = np.bincount(elements.ravel(), minlength=nodes.shape[0])
    branch = np.flatnonzero(degree > 2)
    if branch.size:
        n = int(branch[0])
        raise ValueError(f"the skeleton branches at node {n}, {_point(nodes[n])}: the beam spline follows a single "
                         "chain of rods from the root to the tip (a skeleton with rods across the chord: use the RBF)")
    axis = np.asarray(span_axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    ends = [int(n) for n in used if degree[n] == 1]
    if not ends:
        raise ValueError("the skeleton's rods off the root close a loop: the beam spline follows a single chain of "
                         "rods from the root to the tip")
    start = min(ends, key=lambda n: float(nodes[n] @ axis))
    neighbours: dict[int, list[int]] = {int(n): [] for n in used}
    for a, b in elements:
        neighbours[int(a)].append(int(b))
        neighbours[int(b)].append(int(a))
    order, previous = [start], -1
    while True:  # walk from the innermost end: every node has at most two neighbours
        step = [n for n in neighbours[order[-1]] if n != previous]
        if not step:
            break
        previous = order[-1]
        order.append(step[0])
    if len(order) != used.size:
        apart = next(int(n) for n in used if n not in set(order))
        raise ValueError(f"the skeleton's rods off the root do not form one chain: node {apart}, "
                         f"{_point(nodes[apart])}, is not on the chain from node {start}, {_point(nodes[start])}; "
                         "the beam spline follows a single chain of rods from the root to the tip")
    order = np.array(order)
    station = nodes[order] @ axis
    back = np.flatnonzero(np.diff(station) <= 1e-9 * max(1.0, float(np.ptp(station))))
    if back.size:
        n = int(order[back[0] + 1])
        raise ValueError(f"the chain of rods does not advance along the span at node {n}, {_point(nodes[n])} (it "
                         "turns back or keeps its station): the beam spline attaches each chord to the chain at its "
                         "spanwise station, which must grow from the root to the tip")
    return order


def beam_spline_weights(nodes: np.ndarray, elements: np.ndarray, points: np.ndarray,
                        span_axis=(0.0, 1.0, 0.0)) -> np.ndarray:
    """Weights H (m, n) of the points (m, 3) on the nodes (n, 3) of the chain ``elements`` (module docstring):
    two per point, on the nodes whose stations enclose the point's, linear in the station; rows sum to one."""
    nodes = np.asarray(nodes, dtype=float)
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if not (np.all(np.isfinite(nodes)) and np.all(np.isfinite(points))):
        raise ValueError("the beam spline's nodes and points must be finite")
    order = chain_nodes(nodes, elements, span_axis)
    axis = np.asarray(span_axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    station = nodes[order] @ axis
    s = points @ axis
    k = np.clip(np.searchsorted(station, s, side="right") - 1, 0, order.size - 2)  # the element of each point
    xi = np.clip((s - station[k]) / (station[k + 1] - station[k]), 0.0, 1.0)  # beyond an end: that end's node
    H = np.zeros((points.shape[0], nodes.shape[0]))
    rows = np.arange(points.shape[0])
    np.add.at(H, (rows, order[k]), 1.0 - xi)
    np.add.at(H, (rows, order[k + 1]), xi)
    return H


def _point(x: np.ndarray) -> str:
    return "(" + ", ".join(f"{c:.4g}" for c in x) + ") m"

