"""Sparse finite-element model of a beam skeleton: stiffness, mass, constraints, damping.

Inputs are plain arrays (nodes, two-node elements, per-element section and
material properties, orientation vectors, lumped nodal masses, clamped nodes),
so the package stays a leaf: the pipeline translates its case file into them.

Global DOFs: 6 per node, node-major, [ux, uy, uz, rx, ry, rz] in the model
frame (the wing frame): DOF 6 n + c.  Clamped nodes lose all six DOFs; the
"free" DOFs are the others, and the reduced matrices act on them.

Assembly is done once per sparsity pattern (:class:`Pattern`), so further
matrices with the same connectivity (geometric stiffness, split mass
operators) are assembled by a single ``bincount`` into aligned data arrays.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import scipy.sparse as sp

from . import timoshenko as tim
from .sections import Material, Section, SectionProperties

DOF_PER_NODE = 6


@dataclass(frozen=True)
class ElementProperties:
    """Per-element section resultants (structure.sections.SectionProperties), (m,) arrays, SI units.

    EA [N]; EIy, EIz, GJ [N m^2]; GAy, GAz [N] shear stiffnesses (inf: rigid in shear);
    mass [kg/m]; inertia (m, 3) [kg m] about the centre of mass; cg (m, 2) [m] centre of
    mass (y', z') from the elastic axis.
    """

    EA: np.ndarray
    EIy: np.ndarray
    EIz: np.ndarray
    GJ: np.ndarray
    GAy: np.ndarray
    GAz: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    cg: np.ndarray

    def __post_init__(self):
        for name in ("EA", "EIy", "EIz", "GJ", "GAy", "GAz", "mass"):
            value = np.asarray(getattr(self, name), float)
            finite_needed = name not in ("GAy", "GAz")
            if value.ndim != 1 or np.any(~(value > 0)) or (finite_needed and np.any(~np.isfinite(value))):
                raise ValueError(f"element property {name} must be a 1-D array of positive numbers")
            object.__setattr__(self, name, value)
        m = self.EA.shape[0]
        inertia = np.asarray(self.inertia, float)
        cg = np.asarray(self.cg, float)
        if inertia.shape != (m, 3) or np.any(~np.isfinite(inertia)) or np.any(inertia < 0):
            raise ValueError("element property inertia must be (m, 3) finite and non-negative")
        if cg.shape != (m, 2) or np.any(~np.isfinite(cg)):
            raise ValueError("element property cg must be (m, 2) finite")
        if any(getattr(self, n).shape != (m,) for n in ("EIy", "EIz", "GJ", "GAy", "GAz", "mass")):
            raise ValueError("element properties must all have one value per element")
        object.__setattr__(self, "inertia", inertia)
        object.__setattr__(self, "cg", cg)

    @property
    def count(self) -> int:
        return int(self.EA.shape[0])

    @property
    def has_offsets(self) -> bool:
        """Whether any centre of mass lies off its elastic axis."""
        return bool(np.any(self.cg != 0.0))

    @classmethod
    def select(cls, groups: Sequence["ElementProperties"], index: np.ndarray) -> "ElementProperties":
        """Properties of elements whose group number is index (m,), from one single-element
        ElementProperties per group (e.g. one per rod)."""
        index = np.asarray(index, int)
        names = ("EA", "EIy", "EIz", "GJ", "GAy", "GAz", "mass", "inertia", "cg")
        return cls(**{n: np.concatenate([getattr(g, n)[:1] for g in groups])[index] for n in names})

    @classmethod
    def from_section_properties(cls, sections: Sequence[SectionProperties], index: np.ndarray) -> "ElementProperties":
        """Properties of elements whose group (e.g. rod) number is index (m,), one SectionProperties per group."""
        index = np.asarray(index, int)

        def pick(name):
            return np.asarray([getattr(s, name) for s in sections], float)[index]

        return cls(EA=pick("EA"), EIy=pick("EIy"), EIz=pick("EIz"), GJ=pick("GJ"), GAy=pick("GAy"), GAz=pick("GAz"),
                   mass=pick("mass"), inertia=pick("inertia"), cg=pick("cg"))

    @classmethod
    def from_sections(cls, sections: Sequence[Section], materials: Sequence[Material], index: np.ndarray) -> "ElementProperties":
        """Properties of elements whose group (e.g. rod) number is index (m,), from one section/material per group."""
        return cls.from_section_properties([SectionProperties.from_geometry(s, m) for s, m in zip(sections, materials)],
                                           index)

    @classmethod
    def uniform(cls, count: int, section: Section | SectionProperties, material: Material | None = None) -> "ElementProperties":
        """count elements of one section (geometric with its material, or given resultants)."""
        props = section if isinstance(section, SectionProperties) else SectionProperties.from_geometry(section, material)
        return cls.from_section_properties([props], np.zeros(count, int))


class Pattern:
    """Sparsity pattern of element matrices on a subset of DOFs, for repeated fast assembly.

    dofs: (m, 12) global DOFs of each element; keep: (k,) the global DOFs kept
    (in order; they become rows/columns 0..k-1); entries touching other DOFs are dropped;
    coupled: global DOFs that all couple with each other (one dense block: those of the
    mapped masses, :func:`build_model`), or None. The diagonal is always part of the pattern.
    """

    def __init__(self, dofs: np.ndarray, n_dof: int, keep: np.ndarray, coupled: np.ndarray | None = None):
        keep = np.asarray(keep, int)
        self.size = int(keep.size)
        self.map = -np.ones(n_dof, dtype=np.int64)
        self.map[keep] = np.arange(self.size)
        local = self.map[dofs]  # (m, 12)
        rows = np.broadcast_to(local[:, :, None], local.shape + (12,)).reshape(-1)
        cols = np.broadcast_to(local[:, None, :], local.shape + (12,)).reshape(-1)
        self._valid = (rows >= 0) & (cols >= 0)
        n = self.size
        keys = rows[self._valid] * n + cols[self._valid]
        diag = np.arange(n, dtype=np.int64) * (n + 1)
        block = np.zeros(0, np.int64)
        if coupled is not None:
            c = self.map[np.asarray(coupled, np.int64)]
            c = c[c >= 0]
            block = (c[:, None] * n + c[None, :]).ravel()
        self.keys, inverse = np.unique(np.concatenate([keys, diag, block]), return_inverse=True)
        self._inverse = inverse[: keys.size]
        self.nnz = int(self.keys.size)
        self.indices = (self.keys % n).astype(np.int32) if n else np.zeros(0, np.int32)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(self.keys // n if n else [], minlength=n))]).astype(np.int32)

    def data(self, element_matrices: np.ndarray) -> np.ndarray:
        """Data array (nnz,) of the assembled element matrices (m, 12, 12)."""
        values = element_matrices.reshape(-1)[self._valid]
        return np.bincount(self._inverse, weights=values, minlength=self.nnz)

    @property
    def element_positions(self) -> np.ndarray:
        """The sorted data positions (k,) of the elements' entries."""
        return np.unique(self._inverse)

    def element_index(self, positions: np.ndarray) -> np.ndarray:
        """For sorted data positions holding every element entry (:attr:`element_positions` or more), the index in
        them of each kept element entry: what :meth:`data_on` takes."""
        return position_index(positions, self._inverse, "every element entry")

    def data_on(self, element_matrices: np.ndarray, positions: np.ndarray, index: np.ndarray) -> np.ndarray:
        """``data(element_matrices)[positions]`` without the full array (``index``: :meth:`element_index` of the
        positions), which a dense block of mapped masses makes large (63,504 entries on the flexible bird wing, of which
        the elements' occupy 4,392: 15 MB for the full arrays of the frame's 30 rod terms, against 1 MB)."""
        values = element_matrices.reshape(-1)[self._valid]
        return np.bincount(index, weights=values, minlength=positions.size)

    def positions(self, rows_global: np.ndarray, cols_global: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Data positions of entries given by global DOFs (only those kept); returns (positions, mask of kept)."""
        r = self.map[np.asarray(rows_global, int)]
        c = self.map[np.asarray(cols_global, int)]
        ok = (r >= 0) & (c >= 0)
        keys = r[ok] * self.size + c[ok]
        pos = np.searchsorted(self.keys, keys)
        if np.any(pos >= self.nnz) or np.any(self.keys[np.minimum(pos, self.nnz - 1)] != keys):
            raise ValueError("entry outside the sparsity pattern")
        return pos, ok

    def matrix(self, data: np.ndarray) -> sp.csr_matrix:
        """CSR matrix with this pattern and the given data."""
        return sp.csr_matrix((data, self.indices, self.indptr), shape=(self.size, self.size))


@dataclass(frozen=True)
class BeamModel:
    """Assembled beam model (wing frame).

    nodes (n, 3) m; elements (m, 2); lengths (m,) m; frames (m, 3, 3) element
    rotation matrices (rows = local axes); props: ElementProperties;
    node_mass (n,) lumped masses, kg, attached rigidly to the nodes with their first moments
    node_first_moment (n, 3) [kg m] and second moments node_second_moment (n, 3, 3) [kg m^2],
    sum m r and sum m r r^T of the point masses at r from the node (zero: at the node); clamped (k,) node indices;
    free (nf,) free global DOFs; K, M full (6n x 6n) CSR; K_free, M_free reduced
    to the free DOFs (same ``pattern``); element matrices in global axes:
    k_el, mt_el (translational mass), mr_el (rotary mass), kg_el (geometric
    stiffness per unit axial force); mapped_mass (p,) [kg], mapped_position (p, 3) [m],
    mapped_map (p, 3, 6n): point masses whose displacement is mapped_map[k] @ q (build_model).
    """

    nodes: np.ndarray
    elements: np.ndarray
    lengths: np.ndarray
    frames: np.ndarray
    props: ElementProperties
    node_mass: np.ndarray
    clamped: np.ndarray
    free: np.ndarray
    K: sp.csr_matrix
    M: sp.csr_matrix
    K_free: sp.csr_matrix
    M_free: sp.csr_matrix
    pattern: Pattern
    k_el: np.ndarray
    mt_el: np.ndarray
    mr_el: np.ndarray
    kg_el: np.ndarray
    node_first_moment: np.ndarray
    node_second_moment: np.ndarray
    mapped_mass: np.ndarray | None = None
    mapped_position: np.ndarray | None = None
    mapped_map: np.ndarray | None = None

    def __post_init__(self):
        if self.mapped_mass is None:  # no mapped masses: empty arrays of the right shapes
            object.__setattr__(self, "mapped_mass", np.zeros(0))
            object.__setattr__(self, "mapped_position", np.zeros((0, 3)))
            object.__setattr__(self, "mapped_map", np.zeros((0, 3, self.n_dof)))

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_dof(self) -> int:
        return DOF_PER_NODE * self.n_nodes

    @property
    def element_dofs(self) -> np.ndarray:
        return element_dofs(self.elements)

    def total_mass(self) -> float:
        """Rod mass (sum of mass per length x L) plus lumped and mapped masses, kg."""
        return float(self.rod_mass() + np.sum(self.node_mass) + np.sum(self.mapped_mass))

    def rod_mass(self) -> float:
        """Mass of the beams alone (sum of mass per length x L), kg."""
        return float(np.sum(self.props.mass * self.lengths))

    def restrict(self, full: np.ndarray) -> np.ndarray:
        """Free-DOF part of a full vector ((n, 6) or (6n,)) -> (nf,)."""
        return np.asarray(full, float).reshape(-1)[self.free]

    def expand(self, reduced: np.ndarray) -> np.ndarray:
        """Full nodal array (n, 6) [or (n, 6, k) for (nf, k)] from free-DOF values; clamped DOFs are 0."""
        reduced = np.asarray(reduced)
        out = np.zeros((self.n_dof,) + reduced.shape[1:], dtype=reduced.dtype)
        out[self.free] = reduced
        return out.reshape((self.n_nodes, DOF_PER_NODE) + reduced.shape[1:])

    def rigid_body_vectors(self, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
        """Full DOF vectors (6n, 6) of unit rigid translations x, y, z and rotations about x, y, z through origin."""
        return rigid_body_vectors(self.nodes, origin)

    def axial_forces(self, displacements: np.ndarray) -> np.ndarray:
        """Element axial forces N = EA/L (u_b - u_a) . x' (tension positive), N, from full displacements (n, 6)."""
        u = np.asarray(displacements, float).reshape(self.n_nodes, DOF_PER_NODE)[:, :3]
        du = u[self.elements[:, 1]] - u[self.elements[:, 0]]
        return self.props.EA / self.lengths * np.einsum("mi,mi->m", self.frames[:, 0, :], du)


def element_dofs(elements: np.ndarray) -> np.ndarray:
    """Global DOFs (m, 12) of two-node elements."""
    e = np.asarray(elements, int)
    base = DOF_PER_NODE * e[:, :, None] + np.arange(DOF_PER_NODE)[None, None, :]
    return base.reshape(e.shape[0], 12)


def rigid_body_vectors(nodes: np.ndarray, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """(6n, 6): translations e_x, e_y, e_z; rotations theta e_k about origin (u = e_k x (r - origin), rotation e_k)."""
    nodes = np.asarray(nodes, float)
    r = nodes - np.asarray(origin, float)
    n = nodes.shape[0]
    out = np.zeros((n, DOF_PER_NODE, 6))
    for k in range(3):
        e = np.zeros(3)
        e[k] = 1.0
        out[:, k, k] = 1.0
        out[:, :3, 3 + k] = np.cross(e, r)
        out[:, 3 + k, 3 + k] = 1.0
    return out.reshape(DOF_PER_NODE * n, 6)


def build_model(
    nodes: np.ndarray,
    elements: np.ndarray,
    props: ElementProperties,
    orientation=(0.0, 0.0, 1.0),
    node_mass: np.ndarray | None = None,
    clamped: Sequence[int] = (),
    mass_moments: tuple[np.ndarray, np.ndarray] | None = None,
    mapped_masses: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> BeamModel:
    """Assemble K and M (scipy.sparse CSR) of a skeleton of Timoshenko elements.

    nodes (n, 3) m; elements (m, 2) node indices; props per element;
    orientation: (3,) or (m, 3) vectors in each element's local x'-z' plane
    (default: the wing normal, so z' is the flapping-bending direction);
    node_mass (n,) kg lumped at each node (skin, lumped masses); mass_moments: their
    first and second moments about the node, (sum m r (n, 3) [kg m], sum m r r^T (n, 3, 3)
    [kg m^2]) for point masses at r from it, rigidly attached (:func:`attached_masses`);
    None: every mass at its node. A point mass at r moves with u + theta x r =
    [I, -[r]x] q, so its node block of M is m [[I, -[r]x], [[r]x, |r|^2 I - r r^T]]
    (summed: [[m I, -[s]x], [[s]x, tr(S) I - S]] with s, S the moments); clamped: nodes
    whose six DOFs are fixed (the root); mapped_masses: (masses (p,) [kg], positions (p, 3) [m],
    maps (p, 3, 6n)), point masses whose displacement is a linear map of the nodal DOFs, x_k = maps[k] @ q
    (a film skin moved with the interpolated field that moves the aerodynamic lattice: fsi.builders), so that
    their kinetic energy 1/2 sum m_k |maps[k] q'|^2 gives M the consistent sum m_k maps[k]^T maps[k] (one
    dense block over the DOFs the maps touch). A map that moves a point rigidly with its node,
    [I, -[r]x] on that node's DOFs, is the rigid attachment of ``mass_moments``.
    """
    nodes = np.asarray(nodes, float)
    elements = np.asarray(elements, np.int64)
    n = nodes.shape[0]
    if nodes.ndim != 2 or nodes.shape[1] != 3:
        raise ValueError("nodes must be (n, 3)")
    if elements.ndim != 2 or elements.shape[1] != 2 or elements.size == 0:
        raise ValueError("elements must be a non-empty (m, 2) array")
    if elements.min() < 0 or elements.max() >= n:
        raise ValueError("element node index out of range")
    if props.count != elements.shape[0]:
        raise ValueError("one set of element properties per element is needed")
    node_mass = np.zeros(n) if node_mass is None else np.asarray(node_mass, float)
    if node_mass.shape != (n,) or np.any(node_mass < 0):
        raise ValueError("node_mass must be (n,) and non-negative")
    first, second = (np.zeros((n, 3)), np.zeros((n, 3, 3))) if mass_moments is None else (
        np.asarray(mass_moments[0], float), np.asarray(mass_moments[1], float))
    if first.shape != (n, 3) or second.shape != (n, 3, 3):
        raise ValueError("mass_moments must be ((n, 3), (n, 3, 3))")
    if np.any(np.bincount(elements.ravel(), minlength=n) == 0):
        raise ValueError("every node must belong to an element")
    if mapped_masses is None:
        mapped = (np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3, DOF_PER_NODE * n)))
    else:
        mapped = tuple(np.asarray(a, float) for a in mapped_masses)
        k = mapped[0].shape[0]
        if (mapped[0].shape != (k,) or mapped[1].shape != (k, 3) or mapped[2].shape != (k, 3, DOF_PER_NODE * n)
                or np.any(mapped[0] < 0) or not all(np.all(np.isfinite(a)) for a in mapped)):
            raise ValueError("mapped_masses must be finite ((p,) non-negative, (p, 3), (p, 3, 6n))")
    p = props
    lengths, frames = tim.local_frames(nodes[elements[:, 0]], nodes[elements[:, 1]], orientation)
    phi_y, phi_z = tim.shear_parameters(lengths, p.EIy, p.EIz, p.GAy, p.GAz)
    k_el = tim.to_global(tim.stiffness_local(lengths, p.EA, p.EIy, p.EIz, p.GJ, p.GAy, p.GAz), frames)
    mt_loc, mr_loc = tim.mass_local(lengths, p.mass, p.inertia, p.cg, phi_y, phi_z)
    mt_el = tim.to_global(mt_loc, frames)
    mr_el = tim.to_global(mr_loc, frames)
    kg_el = tim.to_global(tim.geometric_stiffness_local(lengths, phi_y, phi_z), frames)

    n_dof = DOF_PER_NODE * n
    clamped = np.unique(np.asarray(clamped, np.int64))
    fixed = np.zeros(n_dof, bool)
    if clamped.size:
        fixed[(DOF_PER_NODE * clamped[:, None] + np.arange(DOF_PER_NODE)).ravel()] = True
    free = np.flatnonzero(~fixed)
    dofs = element_dofs(elements)

    coupled = mapped_dofs(mapped[2])
    full = Pattern(dofs, n_dof, np.arange(n_dof), coupled)
    red = Pattern(dofs, n_dof, free, coupled)
    maps = mapped[2][:, :, coupled]
    # sum m maps^T maps, one matrix product (einsum's path for it: 6.6 ms against 3.6 on the flexible bird wing)
    rows = (3 * maps.shape[0], maps.shape[2])
    mapped_block = (maps * mapped[0][:, None, None]).reshape(rows).T @ maps.reshape(rows)
    mapped_block = 0.5 * (mapped_block + mapped_block.T)  # symmetric to the last bit (the sum's order)
    translational = (DOF_PER_NODE * np.arange(n)[:, None] + np.arange(3)).ravel()
    lumped = np.repeat(node_mass, 3)
    offset_blocks = _offset_mass_blocks(first, second)  # (n, 6, 6): what the offsets add to m I
    offset_nodes = masses_off_nodes(first, second)

    def assemble(pattern: Pattern, element_matrices: np.ndarray, diagonal: np.ndarray | None = None) -> sp.csr_matrix:
        data = pattern.data(element_matrices)
        if diagonal is not None:
            pos, ok = pattern.positions(translational, translational)
            np.add.at(data, pos, diagonal[ok])
            if offset_nodes.size:
                pos, ok = node_block_positions(pattern, offset_nodes)
                np.add.at(data, pos, offset_blocks[offset_nodes].ravel()[ok])
            if coupled.size:
                pos, ok = block_positions(pattern, coupled)
                np.add.at(data, pos, mapped_block.ravel()[ok])
        return pattern.matrix(data)

    m_el = mt_el + mr_el
    return BeamModel(
        nodes=nodes,
        elements=elements,
        lengths=lengths,
        frames=frames,
        props=props,
        node_mass=node_mass,
        clamped=clamped,
        free=free,
        K=assemble(full, k_el),
        M=assemble(full, m_el, lumped),
        K_free=assemble(red, k_el),
        M_free=assemble(red, m_el, lumped),
        pattern=red,
        k_el=k_el,
        mt_el=mt_el,
        mr_el=mr_el,
        kg_el=kg_el,
        node_first_moment=first,
        node_second_moment=second,
        mapped_mass=mapped[0],
        mapped_position=mapped[1],
        mapped_map=mapped[2],
    )


def position_index(positions: np.ndarray, wanted: np.ndarray, what: str) -> np.ndarray:
    """The index in sorted data ``positions`` of each of the data positions ``wanted``; a ValueError naming ``what``
    where one is not among them."""
    index = np.minimum(np.searchsorted(positions, wanted), max(positions.size - 1, 0))
    if np.size(wanted) and (positions.size == 0 or np.any(positions[index] != wanted)):
        raise ValueError(f"the positions do not hold {what}")
    return index


def mapped_dofs(maps: np.ndarray) -> np.ndarray:
    """The global DOFs (c,) that mapped masses with ``maps`` (p, 3, 6n) move with (build_model)."""
    return np.flatnonzero(np.any(maps != 0.0, axis=(0, 1)))


def block_positions(pattern: Pattern, dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Data positions of the dense block ``dofs`` x ``dofs`` (row-major) in a pattern made with them coupled, and the
    mask of the entries it keeps (Pattern.positions)."""
    rows, cols = np.broadcast_arrays(dofs[:, None], dofs[None, :])
    return pattern.positions(rows.ravel(), cols.ravel())


def masses_off_nodes(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """The nodes (k,) whose lumped masses have first or second moments about them (build_model)."""
    return np.flatnonzero(np.any(first != 0.0, axis=1) | np.any(second != 0.0, axis=(1, 2)))


def node_block_positions(pattern: Pattern, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Data positions of the 6 x 6 blocks of ``nodes`` (k,) in a pattern, row-major per node, and the mask of the
    entries it keeps (Pattern.positions: a clamped node's are not)."""
    rows = DOF_PER_NODE * nodes[:, None, None] + np.arange(DOF_PER_NODE)[None, :, None]
    cols = DOF_PER_NODE * nodes[:, None, None] + np.arange(DOF_PER_NODE)[None, None, :]
    rows, cols = np.broadcast_arrays(rows, cols)
    return pattern.positions(rows.ravel(), cols.ravel())


def _offset_mass_blocks(first: np.ndarray, second: np.ndarray) -> np.ndarray:
    """(n, 6, 6): the node blocks of M that point masses off their nodes add to their m I (build_model):
    [[0, -[s]x], [[s]x, tr(S) I - S]]."""
    n = first.shape[0]
    blocks = np.zeros((n, DOF_PER_NODE, DOF_PER_NODE))
    sx = np.zeros((n, 3, 3))
    sx[:, 0, 1], sx[:, 0, 2], sx[:, 1, 2] = -first[:, 2], first[:, 1], -first[:, 0]
    sx -= np.swapaxes(sx, 1, 2)  # [s]x, antisymmetric
    blocks[:, :3, 3:] = -sx
    blocks[:, 3:, :3] = sx
    blocks[:, 3:, 3:] = np.trace(second, axis1=1, axis2=2)[:, None, None] * np.eye(3) - second
    return blocks


def nearest_nodes(nodes: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Index (p,) of the node nearest to each of ``points`` (p, 3) [m] (the first of equally near ones)."""
    return np.argmin(((points[:, None, :] - nodes[None, :, :]) ** 2).sum(axis=2), axis=1)


def attached_masses(nodes: np.ndarray, masses: np.ndarray, positions: np.ndarray):
    """Point masses (p,) [kg] at ``positions`` (p, 3) [m], each attached rigidly to its nearest node:
    (node_mass (n,), (first moments (n, 3), second moments (n, 3, 3))) about the nodes, as build_model takes
    them. The total mass, its first moment and its inertia about any point are those of the point masses."""
    nodes = np.asarray(nodes, float)
    masses = np.asarray(masses, float).reshape(-1)
    positions = np.asarray(positions, float).reshape(-1, 3)
    n = nodes.shape[0]
    if masses.size == 0:
        return np.zeros(n), (np.zeros((n, 3)), np.zeros((n, 3, 3)))
    nearest = nearest_nodes(nodes, positions)
    r = positions - nodes[nearest]
    node_mass = np.bincount(nearest, weights=masses, minlength=n)
    first = np.zeros((n, 3))
    second = np.zeros((n, 3, 3))
    np.add.at(first, nearest, masses[:, None] * r)
    np.add.at(second, nearest, masses[:, None, None] * r[:, :, None] * r[:, None, :])
    return node_mass, (first, second)


def rayleigh_coefficients(zeta: float, omega_1: float, omega_2: float) -> tuple[float, float]:
    """Rayleigh damping C = a M + b K with ratio zeta at omega_1 and omega_2 [rad/s].

    zeta_i = a / (2 omega_i) + b omega_i / 2 (Clough & Penzien, Dynamics of
    Structures, 2nd ed., 1993, Rayleigh damping): a = 2 zeta w1 w2 / (w1 + w2), b = 2 zeta / (w1 + w2).
    """
    if omega_1 <= 0 or omega_2 <= 0:
        raise ValueError("Rayleigh damping needs two positive frequencies")
    return 2.0 * zeta * omega_1 * omega_2 / (omega_1 + omega_2), 2.0 * zeta / (omega_1 + omega_2)


REPEATED_FREQUENCY_GAP = 0.05
"""Relative gap below which the two frequencies of a Rayleigh fit count as one (rayleigh_repeated)."""


def rayleigh_repeated(omega_1: float, omega_2: float) -> bool:
    """Whether two frequencies [rad/s] lie within REPEATED_FREQUENCY_GAP of each other: a Rayleigh fit on them is a =
    zeta w1, b = zeta / w1, which damps every higher mode far more than zeta (a round spar's flapwise and chordwise
    bending pair: 3.2 zeta at its second bending, 16 zeta at its eighth mode)."""
    return abs(omega_2 - omega_1) <= REPEATED_FREQUENCY_GAP * min(omega_1, omega_2)


def rayleigh_ratios(a: float, b: float, omega) -> np.ndarray:
    """Damping ratio zeta_i = a / (2 omega_i) + b omega_i / 2 of Rayleigh damping C = a M + b K at each natural
    frequency omega_i [rad/s] (Clough & Penzien 1993). Between the two frequencies it was set at the ratio is below
    zeta, beyond them above: where those two are close (a circular spar's flapwise and chordwise bending pair) the
    higher modes are damped much more than zeta (3.2 zeta at a cantilever's second bending mode, 6.27 omega_1)."""
    omega = np.asarray(omega, dtype=float)
    return a / (2.0 * omega) + 0.5 * b * omega


def rayleigh_damping(model: BeamModel, a: float, b: float) -> sp.csr_matrix:
    """Reduced damping matrix a M_free + b K_free [N s/m]."""
    return (a * model.M_free + b * model.K_free).tocsr()


def modal_damping(M: sp.spmatrix, shapes: np.ndarray, omegas: np.ndarray, zeta) -> np.ndarray:
    """Dense modal damping C = M Phi diag(2 zeta_i omega_i) Phi^T M for mass-normalised modes Phi (nf, k).

    Gives exactly zeta_i in the retained modes and none in the others (Clough &
    Penzien 1993, modal damping); dense, so for small models.
    """
    zeta = np.broadcast_to(np.asarray(zeta, float), np.shape(omegas))
    MPhi = M @ shapes
    return (MPhi * (2.0 * zeta * omegas)) @ MPhi.T
