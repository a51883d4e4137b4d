"""Case -> solver inputs: the one translation of each case section into the leaves' objects.

Every stage and job builds its solvers through these functions, so the lattice, the
flapping law and the beam model of a case are the same wherever they are used:

- :func:`wing_kinematics`: [kinematics] -> ``cfd.kinematics.WingKinematics`` (the flap and
  feathering laws that move the lattice, the beam frame and the multi-body wings);
- :func:`wing_lattice`: [wing] -> the right wing's vortex lattice (wing frame);
- :func:`rod_poisson`, :func:`rod_section`: a [structure] rod -> ``structure.sections``;
- :func:`case_skeleton`: [structure] rods meshed on the lattice -> the skeleton arrays;
- :func:`build_beam_model`: [structure] and the meshed skeleton -> ``structure.model.BeamModel``.

Only light modules are imported here (no numba), so `fsi check` and the geometry stage
start quickly.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from cfd.geometry import build_tail_lattice, build_wing_lattice
from cfd.kinematics import FourierMotion, WingKinematics
from structure.model import BeamModel, ElementProperties, attached_masses, build_model
from structure.sections import Material, circular, general, rectangle

from .errors import CaseError, UserError


def wing_kinematics(case) -> WingKinematics:
    """The prescribed motion of the right wing from [kinematics] (and [wing] root_position).

    phi(t): the Fourier series when coefficients are given, else flap_mean + flap_amplitude
    sin(2 pi f t); theta(t) = pitch_amplitude sin(2 pi f t + pitch_phase) about the axis at
    pitch_axis_chord_fraction of the root chord behind the leading edge.
    """
    k = case.kinematics
    f = k.frequency_hz
    if k.flap_fourier_cos_deg or k.flap_fourier_sin_deg:
        flap = FourierMotion(f, k.flap_mean, tuple(k.flap_fourier_cos), tuple(k.flap_fourier_sin))
    else:
        flap = FourierMotion.sinusoid(f, k.flap_amplitude, k.flap_mean)
    return WingKinematics(
        flap=flap,
        pitch=FourierMotion.sinusoid(f, k.pitch_amplitude, 0.0, k.pitch_phase),
        pitch_axis_x=-k.pitch_axis_chord_fraction * case.wing.root_chord,
        root_position=tuple(float(v) for v in case.wing.root_position),
    )


def wing_lattice(case) -> np.ndarray:
    """Right-wing lattice vertices (wing frame) from the [wing] section."""
    w = case.wing
    try:
        return build_wing_lattice(
            w.planform,
            w.semi_span,
            w.root_chord,
            w.chordwise_panels,
            w.spanwise_panels,
            spacing=w.spacing,
            chordwise_spacing=w.chordwise_spacing,
            mesh_path=str(case.resolve_path(w.mesh_file)) if w.mesh_file else None,
            mesh_planform=w.mesh_outline,
        )
    except (ValueError, OSError) as error:
        raise UserError(f"wing.mesh_file: cannot use {w.mesh_file}: {error}") from None


def tail_lattice(case) -> np.ndarray | None:
    """Right-half tail vertices (nc + 1, ns + 1, 3) in the solver's body axes (the frame of the wing's pose: origin
    at the body reference point, [wing] root_position the hinge), or None without [tail]. The tail's root leading
    edge is at (x_root + x, 0, z_root + z) for [tail] position (x, 0, z) from the wing-root leading edge, and its
    chord is turned nose up by the incidence about the body y axis through that point."""
    t = case.tail
    if t is None:
        return None
    local = build_tail_lattice(0.5 * t.span, t.chord, t.tip, t.sweep, t.chordwise_panels, t.spanwise_panels, t.spacing)
    root = np.asarray(case.wing.root_position, dtype=float)
    origin = np.array([root[0], 0.0, root[2]]) + np.asarray(t.position, dtype=float)
    c, s = np.cos(t.incidence), np.sin(t.incidence)
    turn = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # about +y: +x -> -z, the leading edge up
    return origin + local @ turn.T


def rod_poisson(material, warn=None, where: str = "") -> float:
    """Poisson's ratio for the shear coefficient: given, or E/(2G) - 1 when that is a physical value (else 0.3)."""
    if material.poisson is not None:
        return float(material.poisson)
    nu = material.E / (2.0 * material.G) - 1.0
    if -1.0 < nu <= 0.5:
        return nu
    if warn is not None:
        warn(
            f"{where}.material: E/(2G) - 1 = {nu:.3g} is no Poisson's ratio (an orthotropic rod); "
            f"the shear coefficient uses nu = 0.3 (set `poisson` to choose)"
        )
    return 0.3


def rod_section(rod, poisson: float):
    """structure.sections.Section of a case rod with a geometric section (circular, hollow, rectangle)."""
    s = rod.section
    if s.shape == "circular":
        return circular(s.diameter, poisson)
    if s.shape == "hollow":
        return circular(s.diameter, poisson, inner_diameter=s.inner_diameter)
    return rectangle(s.width, s.height, poisson)


def rod_properties(rod, warn=None, where: str = "") -> ElementProperties:
    """One element's ElementProperties of a case rod: from its geometric section and material, or the
    stiffnesses and inertias of a 'general' section as given."""
    s = rod.section
    if s.shape == "general":
        section = general(EA=s.EA, EIy=s.EIy, EIz=s.EIz, GJ=s.GJ, GAy=s.GAy, GAz=s.GAz, mass=s.mass_per_length,
                          torsional_inertia=s.torsional_inertia, bending_inertia=s.bending_inertia or (0.0, 0.0),
                          cg=s.cg_offset)
        return ElementProperties.uniform(1, section)
    nu = rod_poisson(rod.material, warn, where)
    m = rod.material
    return ElementProperties.from_sections([rod_section(rod, nu)], [Material(E=m.E, G=m.G, density=m.density)],
                                           np.zeros(1, int))


def rod_mass_per_length(rod) -> float:
    """Mass per unit length of a case rod [kg/m]."""
    return float(rod_properties(rod).mass[0])


def case_skeleton(case, lattice: np.ndarray) -> dict:
    """The meshed skeleton of [structure] rods on the right wing's lattice (the skin lumped from its panels),
    as the arrays of geometry/skeleton.npz (structure.skeleton.Skeleton fields)."""
    from cfd.geometry import panel_areas, panel_centroids, panel_quadrature
    from structure.skeleton import build_skeleton

    rods = case.structure.rods
    problems = rods_off_the_planform(case, lattice)
    if problems:  # one line each, as the case's own problems (a user's trial met them joined by "; ")
        raise CaseError(case.source or "case", problems)
    points, areas = panel_quadrature(lattice)
    sk = build_skeleton([np.asarray(r.points, dtype=float) for r in rods], [r.elements for r in rods],
                        panel_centroids(lattice), panel_areas(lattice), case.structure.skin_areal_density,
                        skin_points=points, skin_areas=areas)
    return {"nodes": sk.nodes, "elements": sk.elements, "element_rod": sk.element_rod,
            "node_skin_mass": sk.node_skin_mass, "root_nodes": sk.root_nodes, "skin_points": sk.skin_points,
            "skin_mass": sk.skin_mass}


PLANFORM_MARGIN = 0.05
"""How far a rod point may lie beyond the lattice's leading or trailing edge at its spanwise station, in local chords,
besides the edge's change in x over the lattice intervals beside the point (the most by which a curved planform's
edge can pass outside the lattice's straight one there: a review found 4 uniform panels of the bird wing refusing its
tip batten) and 1e-3 of the semi-span (the tip): a spar on the leading edge must pass."""


def rods_off_the_planform(case, lattice: np.ndarray) -> list[str]:
    """Rod points ahead of the wing's leading edge or behind its trailing edge at their spanwise station (wing frame,
    x forward: the lattice's edge rows interpolated in y), beyond PLANFORM_MARGIN: the skin does not reach them, and
    the transfer would extrapolate the lattice's motion from them (the span is checked with the case,
    fsi.case._rod_problems; a user's trial found a batten 44 mm behind the trailing edge accepted)."""
    y_le, x_le = lattice[0, :, 1], lattice[0, :, 0]
    y_te, x_te = lattice[-1, :, 1], lattice[-1, :, 0]
    slack = 1e-3 * case.wing.semi_span

    def sag(y, ys, xs):  # the edge's change in x over the intervals beside y
        i = int(np.clip(np.searchsorted(ys, y), 1, ys.size - 1))
        return float(np.abs(np.diff(xs[max(i - 2, 0):i + 2])).max())

    problems = []
    for k, rod in enumerate(case.structure.rods):
        for j, (x, y, z) in enumerate(np.asarray(rod.points, dtype=float)):
            le, te = np.interp(y, y_le, x_le), np.interp(y, y_te, x_te)
            margin = PLANFORM_MARGIN * abs(le - te) + slack
            if x > le + margin + sag(y, y_le, x_le) or x < te - margin - sag(y, y_te, x_te):
                edge, at = ("ahead of the leading edge", le) if x > le else ("behind the trailing edge", te)
                problems.append(f"structure.rods[{k}].points[{j}]: x = {x:g} m lies {edge} (x = {at:.4g} m at y = "
                                f"{y:g} m): rods lie within the wing's planform (wing frame, x forward from the root "
                                "leading edge)")
                continue
            surface = _surface_z(lattice, x, y)
            if abs(z - surface) > SURFACE_DISTANCE * case.wing.root_chord + slack:
                problems.append(f"structure.rods[{k}].points[{j}]: z = {z:g} m lies {abs(z - surface):.3g} m off the "
                                f"wing's surface (z = {surface:.3g} m there, wing frame, z down), more than "
                                f"{SURFACE_DISTANCE:g} of the root chord: rods lie in the wing (a user's trial's "
                                "batten "
                                "ended 0.3 m off an 8 cm chord)")
    return problems


SURFACE_DISTANCE = 0.25
"""How far from the wing's surface a rod point may lie, in root chords: a spar under the skin by its radius or a
cambered wing's rods pass; one far off would carry no skin and move the lattice by extrapolation."""


def _surface_z(lattice: np.ndarray, x: float, y: float) -> float:
    """The lattice surface's z [m] at (x, y) of the wing frame: each chordwise line interpolated to the station y, then
    along its x (the leading edge first: x falls along the chord)."""
    xs = np.array([np.interp(y, lattice[i, :, 1], lattice[i, :, 0]) for i in range(lattice.shape[0])])
    zs = np.array([np.interp(y, lattice[i, :, 1], lattice[i, :, 2]) for i in range(lattice.shape[0])])
    return float(np.interp(x, xs[::-1], zs[::-1]))


def load_skeleton(path) -> dict:
    """The arrays of geometry/skeleton.npz (structure.skeleton.Skeleton fields)."""
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def build_beam_model(case, skeleton: dict, warn=None) -> BeamModel:
    """The beam model of one (right) wing from the case's [structure] section and the meshed skeleton."""
    rods = case.structure.rods
    if not rods:
        raise UserError("structure.rods: model 'beam' needs at least one rod")
    root = np.asarray(skeleton["root_nodes"], int)
    if root.size == 0:
        raise UserError("structure.rods: no rod reaches the wing root (y = 0): the skeleton must be attached to the hinge")
    element_rod = np.asarray(skeleton["element_rod"], int)
    _require_connected(skeleton, root, element_rod, rods)
    per_rod = [rod_properties(rod, warn, f"structure.rods[{k}]") for k, rod in enumerate(rods)]
    props = ElementProperties.select(per_rod, element_rod)
    orientation = np.array([rods[r].orientation for r in element_rod], dtype=float)
    nodes = np.asarray(skeleton["nodes"], float)
    # the [structure] lumped masses at their own positions, attached rigidly to their nearest nodes (a mount); the
    # skin moved with the lattice, or on its nodes (structure.skeleton)
    masses = [(float(m.mass), np.asarray(m.position, float)) for m in case.structure.lumped_masses]
    node_mass, (first, second) = attached_masses(nodes, [m for m, _ in masses], [p for _, p in masses])
    mapped = None
    if case.structure.skin_mass == "nodes":
        node_mass = node_mass + np.asarray(skeleton["node_skin_mass"], float)
    elif np.any(np.asarray(skeleton["skin_mass"]) > 0.0):
        mapped = skin_masses(case, nodes, skeleton)
    try:
        return build_model(nodes, skeleton["elements"], props, orientation=orientation, node_mass=node_mass, clamped=root,
                           mass_moments=(first, second), mapped_masses=mapped)
    except ValueError as error:
        raise UserError(f"structure.rods: cannot build the beam model: {error}") from None


def skin_masses(case, nodes: np.ndarray, skeleton: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The skin as mapped masses (structure.model.build_model): the masses at the panels' quadrature points
    (cfd.geometry.panel_quadrature: a uniform film's mass, first moment and inertia exact), moved by the load
    transfer's map of the nodal displacements and rotations ([coupling] mapping; coupling.transfer), the field that
    moves the aerodynamic lattice. The skin then moves as the surface whose loads it carries, its inertia loads reach
    the nodes as the aerodynamic loads do (the transpose), and under a rigid motion of the skeleton it moves rigidly
    (the transfer reproduces rigid motions exactly), so its rigid-body mass matrix is the film's."""
    points = np.asarray(skeleton["skin_points"], float).reshape(-1, 3)
    transfer = _transfer(case, nodes, skeleton["elements"], skeleton["root_nodes"], points, None,
                             "skin mass points",
                             "and the skin moves with the RBF (structure.skin_mass = \"interpolated\")",
                             ', or structure.skin_mass = "nodes" (which the skin takes from its nearest nodes; '
                             'the lattice points still need a radius that covers them, checked then)')
    return np.asarray(skeleton["skin_mass"], float), points, transfer.operator.reshape(len(points), 3, -1)


def _require_connected(skeleton: dict, root: np.ndarray, element_rod: np.ndarray, rods) -> None:
    """Refuse a skeleton with rods that no chain of elements joins to the clamped root: they would float
    free (a zero-stiffness mode), which the coupled run reports only as a diverging coupling."""
    elements = np.asarray(skeleton["elements"], int)
    n = len(skeleton["nodes"])
    graph = sp.coo_matrix((np.ones(len(elements)), (elements[:, 0], elements[:, 1])), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    attached = np.isin(label, label[root])
    loose = sorted({int(r) for e, r in zip(elements, element_rod) if not attached[e].all()})
    if loose:
        names = ", ".join(f"structure.rods[{k}] ({rods[k].name!r})" if getattr(rods[k], "name", "") else
                          f"structure.rods[{k}]" for k in loose)
        raise UserError(f"{names}: not connected to the clamped root through the other rods; a rod must end on "
                        "the root (y = 0) or on another rod's point")


def build_transfer(case, model: BeamModel, lattice: np.ndarray):
    """The load and deflection transfer (coupling.transfer) between the beam model's nodes and the lattice vertices,
    of [coupling] mapping, rbf_kernel / rbf_radius and links; UserError naming the key when it cannot work. The root
    chord lies on the clamped root (structure.skeleton: root nodes at y <= 1e-6): it does not deflect."""
    points = np.asarray(lattice, float).reshape(-1, 3)
    return _transfer(case, model.nodes, model.elements, model.clamped, points, points[:, 1] <= 1e-6,
                         "lattice points", "and would not follow the wing's deformation")


def off_root_elements(elements, root_nodes) -> np.ndarray:
    """The skeleton's elements (k, 2) with a node off the clamped root: a root batten on the root chord, all of whose
    nodes are clamped, is not one of them."""
    elements = np.asarray(elements, int).reshape(-1, 2)
    return elements[~np.isin(elements, np.asarray(root_nodes, int)).all(axis=1)]


CHORD_IN_HULL = 0.1
"""The share of the chordwise direction in the RBF's plane (:func:`_single_bent_chain`) above which a single chain
of rods loses its twist to the chords (a chord's arm off that plane is then 0.5 % shorter, sqrt(1 - 0.1^2)), and in
the chain's own nodes above which the nodal links' arms cancel."""


def _single_bent_chain(nodes: np.ndarray, elements: np.ndarray, root_nodes, links: str) -> bool:
    """Whether the skeleton's rods off the root form one chain along the span whose twist the RBF cannot carry to the
    chords (coupling.beam_spline). The RBF reproduces every point in the affine hull of the nodes (coupling.rbf), so
    where that hull is a plane or more holding the chordwise direction, the chords lie in it and the arms that carry
    the twist cancel: with projected links exactly (the arm from the point's image in the hull is zero), with nodal
    links wherever the chain's own nodes move along the chord (sum_n H_an theta_n x_n then follows theta x_a; a
    clamped root batten's nodes turn by nothing, and a spar along the span at x = 0 keeps its chords' own arms). A
    spar bent out of the wing's plane (a gull wing, a dihedral break, curved up) keeps its chords off the hull and
    its twist, and a straight spar, swept or not, is interpolated along its line. Measured on a 1 m spar under a 0.3
    m chord twisted by 0.01 y rad (tests/fsi/test_beam_spline_runs.py), the tip trailing edge keeps 0.2 to 26 % of
    the rigid link's 3e-3 m when the spar is cranked aft in the wing's plane, 64 to 97 % beside a root batten with
    nodal links (89 to 101 % for a swept straight spar), none with projected links beside a root batten; all of it,
    within 1 %, where this says no (docs/verification.md, "Transfer")."""
    from coupling.beam_spline import chain_nodes
    from coupling.rbf import spanned_directions

    chain = off_root_elements(elements, root_nodes)
    try:
        order = chain_nodes(nodes, chain)
    except ValueError:  # branched (rods across the chord) or not along the span: the RBF's case
        return False
    chord = np.array([1.0, 0.0, 0.0])
    hull = spanned_directions(nodes)[1]
    if hull.shape[0] < 2 or float(np.linalg.norm(hull @ chord)) <= CHORD_IN_HULL:
        return False
    if links == "projected":
        return True
    chain_line = spanned_directions(nodes[order])[1]
    return float(np.linalg.norm(chain_line @ chord)) > CHORD_IN_HULL


def _transfer(case, nodes: np.ndarray, elements, root_nodes, points: np.ndarray, fixed, what: str,
                  consequence: str, other: str = ""):
    """coupling.transfer.Transfer of [coupling] from ``nodes`` (the skeleton's ``elements``, clamped at
    ``root_nodes``) to ``points``, or a UserError naming the key: an impossible interpolation, a single chain of rods
    whose twist the RBF would lose (:func:`_single_bent_chain`), or points (``what``) beyond a compact kernel's
    support (``consequence``; ``other``: a second remedy)."""
    from coupling.transfer import Transfer

    cfg = case.coupling
    nodes = np.asarray(nodes, float)
    if cfg.mapping == "beam-spline":
        try:
            return Transfer(nodes, points, cfg.rbf_kernel, cfg.rbf_radius, fixed=fixed, links=cfg.links,
                            mapping="beam-spline", elements=off_root_elements(elements, root_nodes))
        except ValueError as error:
            raise UserError(f"coupling.mapping = \"beam-spline\": {error}") from None
    if _single_bent_chain(nodes, elements, root_nodes, cfg.links):
        raise UserError("coupling.mapping = \"rbf\": the skeleton's rods off the root form a single chain along the "
                        "span that "
                        + ("is cranked or curved in the wing's plane" if cfg.links == "nodal" else
                           "is cranked or curved in the wing's plane, or lies beside root rods with coupling.links = "
                           "\"projected\"")
                        + ", and the RBF would not carry its twist to the chords (docs/verification.md, \"Transfer\"); "
                        "set [coupling] mapping = \"beam-spline\" (each chord attached to the chain at its spanwise "
                        "station), or add rods across the chord")
    try:
        transfer = Transfer(nodes, points, cfg.rbf_kernel, cfg.rbf_radius, fixed=fixed, links=cfg.links)
    except ValueError as error:  # an impossible interpolation (too few or coincident skeleton nodes, a flat kernel)
        key = (f"coupling.rbf_radius = {cfg.rbf_radius:g} m" if "RBF radius" in str(error)
               else f"coupling.rbf_kernel = {cfg.rbf_kernel!r}")
        raise UserError(f"{key}: {error}") from None
    if cfg.rbf_kernel == "wendland-c2" and transfer.uncovered:
        raise UserError(f"coupling.rbf_radius = {cfg.rbf_radius:g} m: {transfer.uncovered} of {len(points)} {what} "
                        f"lie farther than that from every skeleton node {consequence} (measured within the "
                        f"skeleton's plane, or along it for a single straight spar); give a radius of at least the "
                        f"largest such distance, {transfer.covering_radius:.3g} m here (a few node spacings; about a "
                        f"chord across battens){other}")
    if cfg.rbf_kernel == "gaussian" and transfer.covering_radius > GAUSSIAN_REACH * cfg.rbf_radius:
        # the kernel has died away there: those points follow the linear polynomial alone (a user's trial's 1 mm
        # shape length lost half the lift without a word)
        raise UserError(f"coupling.rbf_radius = {cfg.rbf_radius:g} m: the Gaussian's shape length is under "
                        f"1/{GAUSSIAN_REACH:g} of the distance from some {what} to the nearest skeleton node "
                        f"({transfer.covering_radius:.3g} m), where its weight has died away; give at least "
                        f"{transfer.covering_radius / GAUSSIAN_REACH:.3g} m, or rbf_kernel = \"wendland-c2\"")
    gain = transfer_gain(transfer)
    if gain > TRANSFER_GAIN_LIMIT:
        solve = getattr(transfer.rbf, "ill_conditioned", None)
        raise UserError(f"coupling.rbf_kernel = {cfg.rbf_kernel!r}, rbf_radius = {cfg.rbf_radius:g} m: the "
                        f"interpolation is ill-conditioned{f' ({solve})' if solve else ''}: a "
                        f"{what[:-1] if what.endswith('s') else what}'s weights "
                        f"on the nodes' translations sum to {gain:.3g} in magnitude (a well-posed map's, as "
                        "Wendland's on the bundled bird wing, about 2.6), so the skeleton's motion would be amplified "
                        "into a crumpled lattice (a user's trial: a Gaussian of 0.05 m gave 8.8e3); a smaller "
                        "radius, or rbf_kernel = \"wendland-c2\"")
    return transfer


GAUSSIAN_REACH = 3.0
"""A Gaussian exp(-(r/e)^2) whose shape length e is under a third of a point's distance to the nearest node gives it
weights below 1e-4: the point follows the polynomial alone."""

TRANSFER_GAIN_LIMIT = 100.0
"""The largest sum of |weights| on the nodes' translations that a lattice point's map may take (Wendland's and the
thin-plate spline's on the bundled bird wing: 2.6 and 2.5; a Gaussian of 0.05 m there: 8.8e3)."""


def transfer_gain(transfer) -> float:
    """The largest sum over the nodes' translations of a point's |weights| in a transfer's operator (rigid
    translation's weights sum to 1; far above it the map amplifies the nodes' differences)."""
    operator = np.asarray(transfer.operator)
    points, nodes = operator.shape[0] // 3, operator.shape[1] // 6
    return float(np.abs(operator.reshape(points, 3, nodes, 6)[:, :, :, :3]).sum(axis=(2, 3)).max())
