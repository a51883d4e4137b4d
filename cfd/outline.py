"""Vortex lattice of a wing given by its planform outline (a closed polyline of points).

Used for measured planforms such as the rounded-tip wing of Yeo et al. (2011). The
outline is a polyline of (x, y) points in the wing frame (x forward, y outboard, metres)
running from the root leading edge out along the leading edge to the tip (the point of
largest y) and back along the trailing edge to the root. At each spanwise station the
leading and trailing edges are interpolated linearly along their branches; chordwise
vertices divide the local chord uniformly (or by cosine spacing). Same index
convention as ``cfd.geometry.build_wing_lattice``: (nc + 1, ns + 1, 3), i from the
leading to the trailing edge, j from the root to the tip.
"""

from __future__ import annotations

import numpy as np

from .geometry import chordwise_stations, spanwise_stations


def split_outline(points: np.ndarray):
    """(y, x_le), (y, x_te) branches, each sorted by increasing y, of an outline polyline (given open or closed: a last
    point equal to the first is dropped). A straight tip (several points at the largest y) belongs to neither branch:
    the leading edge ends at its first point and the trailing edge at its last, so the tip chord is kept (with one
    branch ending where the other does, the tip chord came out zero: found in a review)."""
    p = np.asarray(points, dtype=float)
    if len(p) > 2 and np.array_equal(p[0], p[-1]):
        p = p[:-1]
    at_tip = np.flatnonzero(p[:, 1] == p[:, 1].max())
    le = p[: at_tip[0] + 1]
    te = p[at_tip[-1]:][::-1]
    le = le[np.argsort(le[:, 1], kind="stable")]
    te = te[np.argsort(te[:, 1], kind="stable")]
    return le, te


def outline_lattice(points: np.ndarray, chordwise_panels: int, spanwise_panels: int,
                    spacing: str = "cosine", chordwise_spacing: str = "uniform") -> np.ndarray:
    """Flat lattice vertices (nc + 1, ns + 1, 3) [m] of the outline (see the module docstring).

    ``spacing = "cosine"`` places the spanwise stations at y = s sin(pi j / (2 ns)),
    clustered at the (rounded) tip where the chord changes fastest.
    """
    le, te = split_outline(points)
    y_root = max(le[0, 1], te[0, 1])
    y_tip = le[-1, 1]
    y = y_root + (y_tip - y_root) * spanwise_stations(spanwise_panels, spacing)
    x_le = np.interp(y, le[:, 1], le[:, 0])
    x_te = np.interp(y, te[:, 1], te[:, 0])
    xi = chordwise_stations(chordwise_panels, chordwise_spacing)
    v = np.zeros((chordwise_panels + 1, spanwise_panels + 1, 3))
    v[:, :, 0] = x_le[None, :] + xi[:, None] * (x_te - x_le)[None, :]
    v[:, :, 1] = y[None, :]
    return v


def yeo2011_outline(csv_path) -> np.ndarray:
    """Outline (x, y) [m] in the wing frame from the Yeo 2011 planform CSV.

    The CSV has columns [spanwise, chordwise] in millimetres, origin at the trailing-edge
    root, chordwise positive from the trailing edge toward the leading edge; the root
    chord is 72 mm, so x = (chordwise - 72 mm) puts the origin at the root leading edge.
    """
    d = np.loadtxt(csv_path, delimiter=",")
    root_chord_mm = d[0, 1]
    return np.column_stack([(d[:, 1] - root_chord_mm) * 1e-3, d[:, 0] * 1e-3])
