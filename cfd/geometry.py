"""Wing planforms and the vortex-lattice mesh of one wing.

A lattice is an array of vertices of shape (nc + 1, ns + 1, 3): index i runs
chordwise from the leading edge (i = 0) to the trailing edge (i = nc), index j
spanwise from the root (j = 0) to the tip (j = ns). Panels are the quadrilaterals
between neighbouring vertices.

Wing frame of the right wing (DESIGN.md §3, axes parallel to the body axes when
the flapping angle is zero): origin at the root leading edge (the hinge),
x forward, y outboard (to starboard), z down. All lengths in metres.

Planforms (semi-span s, root chord c, eta = y / s):

- ``rectangle``: leading edge x = 0, trailing edge x = -c; area s c.
- ``ellipse``: elliptic chord c sqrt(1 - eta^2) on a straight, unswept
  quarter-chord line (the wing of elliptic loading in lifting-line theory);
  area pi s c / 4.
- ``quarter-ellipse``: straight leading edge x = 0, elliptic trailing edge
  x = -c sqrt(1 - eta^2) (the bird-like wing of the reference study); area pi s c / 4.
- ``mesh``: a cambered user surface (STL/OBJ/PLY read with trimesh): the flat
  lattice of an outline planform (default ``quarter-ellipse``) is projected onto
  the surface along z, see :func:`project_onto_mesh`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

from .vectors import cross

PLANFORMS = ("rectangle", "ellipse", "quarter-ellipse", "mesh")
SPACINGS = ("uniform", "cosine")


def spanwise_stations(spanwise_panels: int, spacing: str) -> np.ndarray:
    """Non-dimensional spanwise stations eta in [0, 1] (root to tip).

    ``cosine`` is a half-cosine (sine) distribution eta_j = sin(pi j / (2 ns)),
    which clusters stations towards the tip where an elliptic chord varies
    fastest (the chord's derivative is singular at eta = 1).
    """
    j = np.arange(spanwise_panels + 1) / spanwise_panels
    if spacing == "uniform":
        return j
    if spacing == "cosine":
        eta = np.sin(0.5 * np.pi * j)
        eta[-1] = 1.0
        return eta
    raise ValueError(f"unknown spacing {spacing!r}; expected one of {SPACINGS}")


def chordwise_stations(chordwise_panels: int, spacing: str) -> np.ndarray:
    """Non-dimensional chordwise stations xi in [0, 1] (leading to trailing edge).

    ``cosine`` is the full-cosine distribution xi_i = (1 - cos(pi i / nc)) / 2,
    clustered at both edges.
    """
    i = np.arange(chordwise_panels + 1) / chordwise_panels
    if spacing == "uniform":
        return i
    if spacing == "cosine":
        xi = 0.5 * (1.0 - np.cos(np.pi * i))
        xi[0], xi[-1] = 0.0, 1.0
        return xi
    raise ValueError(f"unknown spacing {spacing!r}; expected one of {SPACINGS}")


def planform_edges(planform: str, eta: np.ndarray, root_chord: float) -> tuple[np.ndarray, np.ndarray]:
    """Leading- and trailing-edge x (m, forward positive) at the stations eta."""
    c = root_chord
    if planform == "rectangle":
        return np.zeros_like(eta), np.full_like(eta, -c)
    shape = np.sqrt(np.clip(1.0 - eta**2, 0.0, None))
    if planform == "ellipse":
        x_quarter = -0.25 * c
        return x_quarter + 0.25 * c * shape, x_quarter - 0.75 * c * shape
    if planform in ("quarter-ellipse", "mesh"):
        return np.zeros_like(eta), -c * shape
    raise ValueError(f"unknown planform {planform!r}; expected one of {PLANFORMS}")


def planform_strips(planform: str, eta_edges: np.ndarray, root_chord: float) -> tuple[np.ndarray, np.ndarray]:
    """(mean chord (n,) [m], area-weighted quarter-chord x (n,) [m, forward positive]) of the spanwise strips between
    the stations ``eta_edges`` (n + 1,), exact: with s(eta) = sqrt(1 - eta^2), int s = (eta s + asin eta) / 2 and
    int s^2 = eta - eta^3 / 3 (a strip's chord at its middle overstates a quarter-ellipse's area by 0.12 % on 20
    strips, its tip strip most)."""
    eta = np.clip(np.asarray(eta_edges, dtype=float), 0.0, 1.0)
    width = np.diff(eta)
    c = root_chord
    if planform == "rectangle":
        return np.full(width.shape, c), np.full(width.shape, -0.25 * c)
    if planform not in ("ellipse", "quarter-ellipse", "mesh"):
        raise ValueError(f"unknown planform {planform!r}; expected one of {PLANFORMS}")
    shape = np.sqrt(1.0 - eta**2)
    s1 = np.diff(0.5 * (eta * shape + np.arcsin(eta)))  # int s over each strip
    chord = c * s1 / width
    if planform == "ellipse":  # the quarter-chord line is straight
        return chord, np.full(width.shape, -0.25 * c)
    s2 = np.diff(eta - eta**3 / 3.0)  # int s^2: the quarter chord at -c s / 4, weighted by the chord c s
    return chord, -0.25 * c * s2 / s1


def exact_planform_area(planform: str, semi_span: float, root_chord: float) -> float:
    """Exact area (m^2) of one wing: s c for a rectangle, pi s c / 4 for the elliptic ones (a 'mesh' wing's
    outline is one of these: pass its ``mesh_outline``)."""
    if planform == "rectangle":
        return semi_span * root_chord
    if planform in ("ellipse", "quarter-ellipse"):
        return 0.25 * np.pi * semi_span * root_chord
    raise ValueError(f"no closed-form area for planform {planform!r}; expected 'rectangle', 'ellipse' or "
                     "'quarter-ellipse'")


def build_wing_lattice(
    planform: str,
    semi_span: float,
    root_chord: float,
    chordwise_panels: int,
    spanwise_panels: int,
    spacing: str = "uniform",
    chordwise_spacing: str = "uniform",
    mesh_path: str | None = None,
    mesh_planform: str = "quarter-ellipse",
) -> np.ndarray:
    """Vertices (nc + 1, ns + 1, 3) of the right wing in its wing frame (m).

    For ``planform = "mesh"`` the flat lattice of ``mesh_planform`` is projected
    along z onto the surface in ``mesh_path`` (camber), see :func:`project_onto_mesh`.
    """
    eta = spanwise_stations(spanwise_panels, spacing)
    xi = chordwise_stations(chordwise_panels, chordwise_spacing)
    outline = mesh_planform if planform == "mesh" else planform
    x_le, x_te = planform_edges(outline, eta, root_chord)
    vertices = np.zeros((chordwise_panels + 1, spanwise_panels + 1, 3))
    vertices[:, :, 0] = x_le[None, :] + xi[:, None] * (x_te - x_le)[None, :]
    vertices[:, :, 1] = semi_span * eta[None, :]
    if planform == "mesh":
        if mesh_path is None:
            raise ValueError("planform 'mesh' needs a mesh file")
        vertices = project_onto_mesh(vertices, mesh_path)
    return vertices


def mean_camber(vertices: np.ndarray) -> float:
    """The lattice's mean camber [-]: on each spanwise vertex column the offset along z of its vertices from the
    straight line joining its leading- and trailing-edge vertices, integrated over the chord by the trapezoid rule
    (m_j [m], the offset's mean over the chord), and over the span as sum_s w_s (m_j + m_j+1) / sum_s w_s (c_j +
    c_j+1) over the strips s between columns j and j + 1 (width w_s, chords c_j): a camber line of height h in
    proportion to every chord gives its mean, 2 h / 3 for a parabola, on any planform and spacing (the rule's error
    apart). Positive toward +z, down in the wing frame (z down), so a wing cambered as birds' and ornithopters' wings
    are (its mid-chord above the chord line) has a negative one; 0 for a flat lattice or one of a single chordwise
    panel. A surface, not a solid: a closed, thick mesh projects the lattice onto its lowest face.
    ``vertices`` (nc + 1, ns + 1, 3) [m]."""
    v = np.asarray(vertices, dtype=float)
    if v.shape[0] < 3 or v.shape[1] < 2:
        return 0.0
    le, te = v[0], v[-1]
    chord_line = te - le
    chord2 = np.einsum("jk,jk->j", chord_line[:, :2], chord_line[:, :2])
    s = np.einsum("ijk,jk->ij", v[:, :, :2] - le[None, :, :2], chord_line[:, :2]) / np.where(
        chord2 > 0.0, chord2, 1.0)[None, :]
    offset = v[:, :, 2] - (le[None, :, 2] + s * chord_line[None, :, 2])
    mean_offset = np.sum(0.5 * (offset[1:] + offset[:-1]) * np.diff(s, axis=0), axis=0)  # m_j [m]
    chord = np.sqrt(chord2)
    width = np.abs(np.diff(0.5 * (le[:, 1] + te[:, 1])))
    area = np.sum(width * (chord[1:] + chord[:-1]))
    if area <= 0.0:
        return 0.0
    return float(np.sum(width * (mean_offset[1:] + mean_offset[:-1])) / area)


def build_tail_lattice(semi_span: float, root_chord: float, tip_chord: float, sweep: float, chordwise_panels: int,
                       spanwise_panels: int, spacing: str = "uniform") -> np.ndarray:
    """Vertices (nc + 1, ns + 1, 3) of the right half of a flat trapezoidal surface (a horizontal tail) in its own
    frame: root leading edge at the origin, x forward (the trailing edge at negative x), y along the span [m].

    The leading edge runs back by tan(sweep) per unit span (sweep [rad], tips aft positive); the chord varies
    linearly from root_chord to tip_chord; uniform chordwise stations.
    """
    eta = spanwise_stations(spanwise_panels, spacing)
    xi = chordwise_stations(chordwise_panels, "uniform")
    y = semi_span * eta
    x_le = -np.tan(sweep) * y
    chord = root_chord + (tip_chord - root_chord) * eta
    vertices = np.zeros((chordwise_panels + 1, spanwise_panels + 1, 3))
    vertices[:, :, 0] = x_le[None, :] - xi[:, None] * chord[None, :]
    vertices[:, :, 1] = y[None, :]
    return vertices


SURFACE_FORMATS = ("stl", "obj", "ply")
"""The surface files read (:func:`read_surface`), by their suffix."""

SURFACE_MAX_BYTES = 256 * 2**20
"""The largest surface file read [bytes]: a binary STL of 5 million triangles."""

SURFACE_MAX_COORDINATE = 1e3
"""The largest vertex coordinate of a surface [m]: a wing's is below a metre or so."""


def read_surface(path):
    """The triangulated surface in an STL, OBJ or PLY file (trimesh), read from its bytes alone: trimesh also reads
    archives and formats that name other files (zip, glTF buffers, an OBJ's materials), which a wing's surface does
    not need and which would make a shared case read what it does not show. ValueError naming what is wrong with a
    file of another suffix, larger than SURFACE_MAX_BYTES, without faces of positive area, or with a vertex that is
    not finite or beyond SURFACE_MAX_COORDINATE."""
    import io
    import warnings

    import trimesh

    path = Path(path)
    kind = path.suffix.lower().lstrip(".")
    if kind not in SURFACE_FORMATS:
        raise ValueError(f"a surface file is STL, OBJ or PLY (its suffix .stl, .obj or .ply), not "
                         f"{path.suffix or path.name!r}")
    size = path.stat().st_size
    if size > SURFACE_MAX_BYTES:
        raise ValueError(f"{size / 2**20:.0f} MiB is larger than the {SURFACE_MAX_BYTES / 2**20:.0f} MiB read")
    with warnings.catch_warnings(), np.errstate(all="ignore"):  # overflows of absurd vertices: refused below
        warnings.simplefilter("ignore", RuntimeWarning)
        mesh = trimesh.load(io.BytesIO(path.read_bytes()), file_type=kind, force="mesh")
    vertices = np.asarray(mesh.vertices, dtype=float)
    if len(mesh.faces) == 0 or not np.all(np.isfinite(vertices)):
        raise ValueError("no surface (no faces, or vertices that are not finite)")
    if np.abs(vertices).max() > SURFACE_MAX_COORDINATE:
        raise ValueError(f"a vertex lies {np.abs(vertices).max():.3g} m from the origin, beyond the "
                         f"{SURFACE_MAX_COORDINATE:g} m of a wing (metres, wing frame)")
    if not float(mesh.area) > 0.0:
        raise ValueError("no surface (no faces of positive area)")
    return mesh


MESH_EDGE_TOLERANCE = 0.01
"""The largest distance, as a share of the lattice's size (the diagonal of its extent in x and y), from a lattice
vertex outside a mesh surface to the surface's nearest point: a surface that ends on the outline's edge misses its
edge vertices by round-off, or by its triangles' chords on a curved edge."""
MESH_SCALE_LIMIT = 10.0
"""A mesh surface more than this many times the lattice's size across is refused: a surface in mm (1000 times)."""
_WING_FRAME = ("wing frame, metres: x forward from the root leading edge, the trailing edge at x = -root_chord, y from "
               "the root to the tip, z down")


def surface_scale_problem(mesh, size: float) -> str | None:
    """Why a surface (:func:`read_surface`) is no wing of ``size`` [m] across (the diagonal of its extent in x and y):
    it spans more than MESH_SCALE_LIMIT times that (a surface in mm); None otherwise."""
    mesh_size = float(np.hypot(*np.ptp(mesh.vertices[:, :2], axis=0)))
    if mesh_size > MESH_SCALE_LIMIT * size:
        return (f"the surface spans {mesh_size:.4g} across in x and y, {mesh_size / size:.3g} times the wing's "
                f"{size:.4g} m: give it in metres ({_WING_FRAME})")
    return None


def project_onto_mesh(vertices: np.ndarray, mesh_path: str) -> np.ndarray:
    """Project lattice vertices along the z axis onto a triangulated surface.

    The surface (:func:`read_surface`: STL, OBJ or PLY) is given in the wing
    frame in metres. Each vertex keeps its (x, y) and takes the z of the surface
    point straight above or below it; a vertex whose vertical line misses the
    surface (outside its outline, within MESH_EDGE_TOLERANCE of the lattice's size) takes the z of the closest surface
    point. ValueError where the surface misses the lattice by more (a surface beside the planform, or covering part of
    it, gave a flat or a silently extended wing: a user's trial), or spans many times the wing (a surface in mm).
    """
    import trimesh  # local import: only the mesh planform needs it

    mesh = read_surface(mesh_path)
    points = vertices.reshape(-1, 3).copy()
    size = float(np.hypot(*np.ptp(points[:, :2], axis=0)))
    problem = surface_scale_problem(mesh, size)
    if problem:
        raise ValueError(problem)
    z_span = float(np.ptp(mesh.vertices[:, 2])) + float(np.ptp(points[:, :2])) + 1.0
    origins = points.copy()
    origins[:, 2] = mesh.vertices[:, 2].min() - z_span
    directions = np.tile([0.0, 0.0, 1.0], (len(points), 1))
    locations, index_ray, _ = mesh.ray.intersects_location(origins, directions, multiple_hits=False)
    hit = np.zeros(len(points), dtype=bool)
    if len(index_ray):  # (no hit at all: trimesh's locations come back one-dimensional)
        points[index_ray, 2] = np.asarray(locations).reshape(-1, 3)[:, 2]
        hit[index_ray] = True
    if not hit.all():
        closest, _, _ = trimesh.proximity.closest_point(mesh, points[~hit])
        off = np.hypot(*(closest[:, :2] - points[~hit, :2]).T)
        if off.max() > MESH_EDGE_TOLERANCE * size:
            raise ValueError(f"{int(np.sum(off > MESH_EDGE_TOLERANCE * size))} of {len(points)} lattice vertices lie "
                             f"outside the surface seen along z (the farthest {off.max():.3g} m from it): the surface "
                             f"must cover the [wing] planform ({_WING_FRAME})")
        points[~hit, 2] = closest[:, 2]
    return points.reshape(vertices.shape)


def mirror_left(vertices: np.ndarray) -> np.ndarray:
    """The left wing of a mirrored pair: y negated, spanwise index reversed.

    With the reversal, j increases along +y on both wings, so the left wing runs
    from its tip (j = 0) to its root (j = ns) and panel normals keep the same
    orientation (``panel_area_vectors`` points to -z, up, on both wings when flat).
    """
    left = vertices[:, ::-1, :].copy()
    left[:, :, 1] *= -1.0
    return left


def panel_corners(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Corners (a, b, c, d) of every panel, each (nc, ns, 3).

    a = leading-edge inboard, b = leading-edge outboard, c = trailing-edge
    outboard, d = trailing-edge inboard (inboard/outboard by index j).
    """
    a = vertices[:-1, :-1]
    b = vertices[:-1, 1:]
    c = vertices[1:, 1:]
    d = vertices[1:, :-1]
    return a, b, c, d


def panel_area_vectors(vertices: np.ndarray) -> np.ndarray:
    """Area vectors (nc, ns, 3) of the panels: half the cross product of the diagonals.

    For a planar quadrilateral its magnitude is the exact area; for a warped one it
    is the area of the projection on the mean plane. The direction is
    (c - a) x (b - d), which points to -z (up) for a flat wing with the index
    conventions of this module.
    """
    a, b, c, d = panel_corners(vertices)
    return 0.5 * cross(c - a, b - d)


def collocation_normals(vertices: np.ndarray) -> np.ndarray:
    """Unit normals (nc, ns, 3) of the surface at the collocation points (three-quarter chord, mid-span of each
    panel), oriented as panel_area_vectors. The chordwise tangent there is interpolated between the panels' mid-span
    chord directions, each the surface's direction at its panel's mid-chord to second order, so the normal is the
    camber line's at the three-quarter point (the 1/4-3/4 rule's boundary condition, exact lift for a parabolic camber
    line on any panels: James 1972; the panel's own diagonals give its mid-chord slope, a lift error of 1/N of the
    camber's on N uniform panels); extrapolated on the trailing-edge panel. A loop kernel: every solve of a step asks
    for it (numpy's small-array calls took 88 us on a 6 x 12 wing)."""
    return _collocation_normals(np.ascontiguousarray(vertices, dtype=np.float64))


@njit(cache=True, error_model="numpy")
def _collocation_normals(v):
    nc, ns = v.shape[0] - 1, v.shape[1] - 1
    out = np.empty((nc, ns, 3))
    unit = np.empty((nc, 3))
    length = np.empty(nc)
    for j in range(ns):
        for i in range(nc):  # the mid-span chord directions of the strip's panels
            sq = 0.0
            for k in range(3):
                d = 0.5 * (v[i + 1, j, k] + v[i + 1, j + 1, k]) - 0.5 * (v[i, j, k] + v[i, j + 1, k])
                unit[i, k] = d
                sq += d * d
            length[i] = np.sqrt(sq)
            for k in range(3):
                unit[i, k] /= length[i]
        for i in range(nc):
            t = np.empty(3)
            if nc == 1:
                for k in range(3):
                    t[k] = unit[i, k]
            elif i < nc - 1:  # the 3/4 point: a quarter panel behind the mid-chord, the next one half of each further
                w = 0.25 * length[i] / (0.5 * (length[i] + length[i + 1]))
                for k in range(3):
                    t[k] = unit[i, k] + w * (unit[i + 1, k] - unit[i, k])
            else:
                w = 0.25 * length[i] / (0.5 * (length[i - 1] + length[i]))
                for k in range(3):
                    t[k] = unit[i, k] + w * (unit[i, k] - unit[i - 1, k])
            s = np.empty(3)  # the three-quarter chord line, inboard to outboard
            for k in range(3):
                s[k] = (v[i, j + 1, k] + 0.75 * (v[i + 1, j + 1, k] - v[i, j + 1, k])) - (
                    v[i, j, k] + 0.75 * (v[i + 1, j, k] - v[i, j, k]))
            n0 = s[1] * t[2] - s[2] * t[1]
            n1 = s[2] * t[0] - s[0] * t[2]
            n2 = s[0] * t[1] - s[1] * t[0]
            # oriented as the panel's area vector (c - a) x (b - d)
            ca = v[i + 1, j + 1] - v[i, j]
            bd = v[i, j + 1] - v[i + 1, j]
            a0, a1, a2 = ca[1] * bd[2] - ca[2] * bd[1], ca[2] * bd[0] - ca[0] * bd[2], ca[0] * bd[1] - ca[1] * bd[0]
            scale = np.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
            if n0 * a0 + n1 * a1 + n2 * a2 < 0.0:
                scale = -scale
            out[i, j, 0] = n0 / scale
            out[i, j, 1] = n1 / scale
            out[i, j, 2] = n2 / scale
    return out


def panel_areas(vertices: np.ndarray) -> np.ndarray:
    """Panel areas (nc, ns) in m^2."""
    return np.linalg.norm(panel_area_vectors(vertices), axis=-1)


def sharpest_crease(vertices: np.ndarray) -> tuple[float, tuple[int, int]]:
    """(the largest angle [deg] between the normals of two neighbouring panels (chordwise or spanwise), one panel
    (i, j) of that pair) of a lattice (nc + 1, ns + 1, 3): 0 for a flat or gently curved surface, beyond 90 where the
    surface folds over between them. Panels of no area (below 1e-9 of the median panel's), which have no normal, are
    passed over; (0, (0, 0)) for a single panel, (nan, (0, 0)) for vertices that are not finite."""
    vertices = np.asarray(vertices, dtype=float)
    if not np.all(np.isfinite(vertices)):
        return float("nan"), (0, 0)
    area = panel_area_vectors(vertices)
    size = np.linalg.norm(area, axis=-1)
    valid = size > 1e-9 * np.median(size)
    normal = area / np.where(valid, size, 1.0)[..., None]
    worst, where = 0.0, (0, 0)
    for axis in (0, 1):
        if normal.shape[axis] < 2:
            continue
        pair = (slice(None, -1), slice(None)) if axis == 0 else (slice(None), slice(None, -1))
        other = (slice(1, None), slice(None)) if axis == 0 else (slice(None), slice(1, None))
        cosine = np.einsum("ijk,ijk->ij", normal[pair], normal[other])
        angle = np.where(valid[pair] & valid[other], np.arccos(np.clip(cosine, -1.0, 1.0)), 0.0)
        k = np.unravel_index(int(np.argmax(angle)), angle.shape)
        if angle[k] > worst:
            worst, where = float(angle[k]), (int(k[0]), int(k[1]))
    return float(np.degrees(worst)), where


def panel_centroids(vertices: np.ndarray) -> np.ndarray:
    """Mean of the four corners of every panel (nc, ns, 3)."""
    a, b, c, d = panel_corners(vertices)
    return 0.25 * (a + b + c + d)


def panel_quadrature(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(points (nc, ns, 4, 3) [m], areas (nc, ns, 4) [m^2]): the 2 x 2 Gauss-Legendre points of every panel's
    bilinear surface x(u, v) = (1-u)(1-v) a + u(1-v) b + u v c + (1-u) v d and the area each stands for, |x_u x
    x_v| / 4 there, scaled so that a panel's four sum to :func:`panel_areas` (on a planar panel they do to round-off).
    On a planar panel the Jacobian is linear in u and v, so the rule integrates 1, x and x x^T over the panel exactly:
    point masses there carry a uniform film's mass, first moment and inertia (a mass at the mean of the corners alone
    missed a tapered wing's pitch inertia by 0.84 %, a review). On a warped panel the areas are those of its
    projection on the mean plane (panel_areas), and the moments are off by about the warp squared (2e-4 at a warp
    of 5 % of the chord, 0.7 % at 30 %)."""
    a, b, c, d = panel_corners(vertices)
    g = 0.5 * (1.0 + np.array([-1.0, 1.0]) / np.sqrt(3.0))
    points, jacobians = [], []
    for v in g:
        for u in g:
            x = (1 - u) * (1 - v) * a + u * (1 - v) * b + u * v * c + (1 - u) * v * d
            x_u = (1 - v) * (b - a) + v * (c - d)
            x_v = (1 - u) * (d - a) + u * (c - b)
            points.append(x)
            jacobians.append(np.linalg.norm(cross(x_u, x_v), axis=-1))
    points, jacobians = np.stack(points, axis=-2), np.stack(jacobians, axis=-1)
    total = jacobians.sum(axis=-1, keepdims=True)
    areas = jacobians * np.divide(panel_areas(vertices)[..., None], total, out=np.zeros_like(total), where=total > 0)
    return points, areas


def quarter_chord_centre(vertices: np.ndarray) -> np.ndarray:
    """Strip-area-weighted mean of the quarter-chord points (3,) of a lattice (nc + 1, ns + 1, 3) [m]: the
    aerodynamic centre of thin-airfoil strip theory (each strip's lift, in proportion to its area, at its quarter
    chord), the point the tail arm of a tail-volume coefficient is measured from."""
    quarter = vertices[0] + 0.25 * (vertices[-1] - vertices[0])  # (ns + 1, 3)
    mid = 0.5 * (quarter[1:] + quarter[:-1])
    strip = panel_areas(vertices).sum(axis=0)
    return (strip[:, None] * mid).sum(axis=0) / strip.sum()


def planform_properties(vertices: np.ndarray) -> dict[str, float]:
    """Area, span, aspect ratio and mean aerodynamic chord of the mirrored pair.

    One wing's lattice is given. Area S is that of both wings (2 x lattice area);
    span b = 2 x semi-span (root at the symmetry plane); AR = b^2 / S; the mean
    aerodynamic chord MAC = (2 / S) * integral_0^s c(y)^2 dy, integrated strip by
    strip (trapezoidal in c^2).
    """
    areas = panel_areas(vertices)
    area_one = float(areas.sum())
    y = vertices[0, :, 1]
    chord = np.linalg.norm(vertices[0, :, :] - vertices[-1, :, :], axis=-1)
    semi_span = float(y.max() - y.min())
    integral_c2 = float(np.sum(0.5 * (chord[1:] ** 2 + chord[:-1] ** 2) * np.diff(y)))
    area = 2.0 * area_one
    span = 2.0 * semi_span
    return {
        "wing_area": area,
        "area_per_wing": area_one,
        "span": span,
        "semi_span": semi_span,
        "aspect_ratio": span**2 / area,
        "mean_aerodynamic_chord": integral_c2 / area_one,
        "root_chord": float(chord[0]),
    }
