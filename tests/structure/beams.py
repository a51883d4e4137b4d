"""Helpers of the structure tests: straight rods and classification of modes."""

from __future__ import annotations

import numpy as np

from structure.model import ElementProperties, build_model
from structure.sections import Material, Section


def straight_rod(length: float, count: int, section: Section, material: Material, axis=(0.0, 1.0, 0.0),
                 clamped=(0,), orientation=(0.0, 0.0, 1.0), node_mass=None, origin=(0.0, 0.0, 0.0)):
    """A rod of `count` equal elements from origin along `axis`, clamped at node 0 by default."""
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    s = np.linspace(0.0, length, count + 1)
    nodes = np.asarray(origin, float) + s[:, None] * axis[None, :]
    elements = np.column_stack([np.arange(count), np.arange(1, count + 1)])
    return build_model(nodes, elements, ElementProperties.uniform(count, section, material), orientation=orientation,
                       node_mass=node_mass, clamped=clamped)


def dof_fraction(model, shapes: np.ndarray, components) -> np.ndarray:
    """Mass-weighted fraction of each mode (columns of reduced shapes) in the given nodal DOF components."""
    M = model.M_free
    full_mask = np.zeros((model.n_nodes, 6), bool)
    full_mask[:, list(components)] = True
    mask = model.restrict(full_mask.astype(float)) > 0.5
    Mphi = M @ shapes
    part = np.einsum("ij,ij->j", np.where(mask[:, None], shapes, 0.0), np.where(mask[:, None], Mphi, 0.0))
    return part / np.einsum("ij,ij->j", shapes, Mphi)


def eb_cantilever_modes(count):
    """Euler-Bernoulli clamped-free modes Y_i(x) = cosh - cos - s_i (sinh - sin), beta_i L (Blevins table 8-1)."""
    from scipy.optimize import brentq

    roots = [brentq(lambda b: np.cos(b) * np.cosh(b) + 1, (i + 0.5) * np.pi - 1, (i + 0.5) * np.pi + 1) for i in range(count)]
    out = []
    for bl in roots:
        s = (np.cosh(bl) + np.cos(bl)) / (np.sinh(bl) + np.sin(bl))
        out.append((bl, lambda x, bl=bl, s=s: np.cosh(bl * x) - np.cos(bl * x) - s * (np.sinh(bl * x) - np.sin(bl * x))))
    return out


def link_maps(nodes, positions, links):
    """Maps (p, 3, 6n) of points moved by a blend of rigid links to nodes: x_p = sum_n w_pn (u_n + theta_n x
    (p - x_n)), ``links`` a list per point of (node, weight) pairs whose weights sum to one (as the load transfer's
    rows, coupling.transfer): any rigid motion of the nodes moves the points rigidly."""
    maps = np.zeros((len(positions), 3, 6 * len(nodes)))
    for k, (p, pairs) in enumerate(zip(positions, links)):
        for node, w in pairs:
            r = p - nodes[node]
            maps[k, :, 6 * node:6 * node + 3] += w * np.eye(3)
            maps[k, :, 6 * node + 3:6 * node + 6] -= w * np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
    return maps


def blended_links(nodes, positions, rng):
    """Per point, random positive weights summing to one on its three nearest nodes (for :func:`link_maps`)."""
    links = []
    for p in positions:
        near = np.argsort(np.linalg.norm(nodes - p, axis=1))[:3]
        w = rng.uniform(0.2, 1.0, 3)
        links.append(list(zip(near, w / w.sum())))
    return links
