"""Assembly of the skeleton model: sparse matrices, masses, constraints, damping."""

import numpy as np
import pytest

from beams import blended_links, link_maps, straight_rod
from structure.modal import solve_modes
from structure.model import (ElementProperties, attached_masses, build_model, element_dofs, modal_damping,
                             rayleigh_coefficients, rayleigh_damping)
from structure.newmark import Newmark
from structure.sections import Material, circular
from structure.skeleton import build_skeleton

CARBON = Material(E=1.2e11, G=5e9, density=1600.0)


def _skeleton():
    """Spar and two battens meeting it (shared nodes), skin lumped from a panel grid (lead's skeleton mesher)."""
    rods = [np.array([[0.0, 0.0, 0.0], [0.0, 0.2, 0.0]]), np.array([[0.0, 0.0, 0.0], [-0.08, 0.1, 0.0]]),
            np.array([[0.0, 0.1, 0.0], [-0.05, 0.18, 0.0]])]
    xc, yc = np.meshgrid(np.linspace(-0.07, -0.01, 4), np.linspace(0.01, 0.19, 8))
    centroids = np.stack([xc, yc, 0 * xc], axis=-1)
    areas = np.full(xc.shape, 0.02 * 0.025)
    return build_skeleton(rods, [8, 5, 4], centroids, areas, 0.03)


def test_assembly_equals_direct_summation_and_conserves_mass():
    """Sparse assembly = dense sum of the element matrices over their DOFs (the definition of assembly);
    rigid translation kinetic energy gives rod mass sum(rho A L) plus the lumped skin mass."""
    sk = _skeleton()
    sections = [circular(2e-3, 0.3), circular(1e-3, 0.3), circular(1e-3, 0.3)]
    props = ElementProperties.from_sections(sections, [CARBON] * 3, sk.element_rod)
    model = build_model(sk.nodes, sk.elements, props, node_mass=sk.node_skin_mass, clamped=sk.root_nodes)
    d = element_dofs(model.elements)
    K = np.zeros((model.n_dof, model.n_dof))
    for e in range(len(model.elements)):
        K[np.ix_(d[e], d[e])] += model.k_el[e]
    assert np.allclose(model.K.toarray(), K, rtol=0, atol=1e-12 * np.abs(K).max())
    assert np.allclose(model.K_free.toarray(), K[np.ix_(model.free, model.free)], rtol=0, atol=1e-12 * np.abs(K).max())
    rod_mass = sum(s.area * CARBON.density * L for s, L in zip(sections, sk.rod_lengths(3)))
    R = model.rigid_body_vectors()
    for k in range(3):
        assert R[:, k] @ (model.M @ R[:, k]) == pytest.approx(rod_mass + sk.node_skin_mass.sum(), rel=1e-12)
    assert model.total_mass() == pytest.approx(rod_mass + sk.node_skin_mass.sum(), rel=1e-12)
    # shared nodes: the skeleton is one connected frame, so the clamped model has no zero mode
    assert model.free.size == 6 * (model.n_nodes - sk.root_nodes.size)
    assert solve_modes(model.K_free, model.M_free, 1).eigenvalues[0] > 1.0


def test_invalid_models_are_refused():
    sec = circular(1e-3, 0.3)
    props = ElementProperties.uniform(1, sec, CARBON)
    nodes = np.array([[0.0, 0, 0], [0, 0.1, 0], [0, 0.2, 0]])
    with pytest.raises(ValueError, match="every node"):
        build_model(nodes, np.array([[0, 1]]), props)
    with pytest.raises(ValueError, match="zero-length"):
        build_model(nodes[:2] * 0, np.array([[0, 1]]), props)
    with pytest.raises(ValueError):
        ElementProperties(*([np.array([-1.0])] * 7), np.zeros((1, 3)), np.zeros((1, 2)))


def test_rayleigh_damping_free_decay():
    """Rayleigh damping a M + b K with zeta at omega_1 and omega_3: a free vibration in mode 1 decays as
    exp(-zeta omega_1 t) (Clough & Penzien 1993, Rayleigh damping); Newmark average acceleration adds no numerical
    damping, so the measured ratio is zeta within 1 %."""
    model = straight_rod(0.2, 10, circular(1e-3, 0.3), CARBON)
    modes = solve_modes(model.K_free, model.M_free, 4)
    w1, w3 = modes.omega[0], modes.omega[2]
    zeta = 0.03
    a, b = rayleigh_coefficients(zeta, w1, w3)
    assert a / (2 * w3) + b * w3 / 2 == pytest.approx(zeta, rel=1e-12)
    C = rayleigh_damping(model, a, b)
    dt = 2 * np.pi / w1 / 200
    integ = Newmark(model.M_free, model.K_free, dt, C=C, u0=modes.shapes[:, 0])
    phi = modes.shapes[:, 0]
    n = 800
    for _ in range(n):
        integ.step()
    q = phi @ (model.M_free @ integ.u)
    qd = phi @ (model.M_free @ integ.v)
    wd = w1 * np.sqrt(1 - zeta**2)
    # amplitude of the damped free vibration, sqrt(q^2 + ((qd + zeta w q) / wd)^2) = exp(-zeta w t)
    amp = np.hypot(q, (qd + zeta * w1 * q) / wd)
    measured = -np.log(amp) / (w1 * n * dt)
    assert measured == pytest.approx(zeta, rel=1e-2)


def test_modal_damping_is_diagonal_with_the_given_ratios():
    """C = M Phi diag(2 zeta_i omega_i) Phi^T M: Phi^T C Phi = diag(2 zeta_i omega_i) (Clough & Penzien 1993, modal damping)."""
    model = straight_rod(0.2, 6, circular(1e-3, 0.3), CARBON)
    modes = solve_modes(model.K_free, model.M_free, 5)
    zeta = np.array([0.01, 0.02, 0.03, 0.04, 0.05])
    C = modal_damping(model.M_free, modes.shapes, modes.omega, zeta)
    G = modes.shapes.T @ C @ modes.shapes
    assert np.allclose(G, np.diag(2 * zeta * modes.omega), atol=1e-9 * G.max())


def _point_masses():
    """Five point masses near the _skeleton() nodes, off them in every direction (skin panels, a sensor)."""
    rng = np.random.default_rng(7)
    return rng.uniform(1e-4, 5e-4, 5), np.column_stack([rng.uniform(-0.08, 0.0, 5), rng.uniform(0.0, 0.2, 5),
                                                        rng.uniform(-0.01, 0.01, 5)])


def _rigid_mass_matrix(masses, positions):
    """6 x 6 rigid-body mass matrix about the origin of point masses (translations, rotations): [[m I, -[mc]x],
    [[mc]x, sum m (|p|^2 I - p p^T)]], summed directly (the independent reference)."""
    out = np.zeros((6, 6))
    for m, p in zip(masses, positions):
        T = np.hstack([np.eye(3), -np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])])
        out += m * T.T @ T  # u_p = t + theta x p
    return out


def test_attached_point_masses_keep_their_mass_centre_and_inertia():
    """Point masses attached rigidly to their nearest nodes (structure.model.attached_masses, mass_moments of
    build_model) give the model their exact rigid-body mass matrix about any point: total mass, first moment and
    inertia tensor (R^T M R of the rigid-body vectors, less the rods' own, against the direct sum over the masses,
    to round-off). Lumped on the nodes instead, the first moment and the inertia are those of the nodes."""
    sk = _skeleton()
    props = ElementProperties.from_sections([circular(2e-3, 0.3)] * 3, [CARBON] * 3, sk.element_rod)
    masses, positions = _point_masses()
    node_mass, moments = attached_masses(sk.nodes, masses, positions)
    bare = build_model(sk.nodes, sk.elements, props)
    model = build_model(sk.nodes, sk.elements, props, node_mass=node_mass, mass_moments=moments)
    lumped = build_model(sk.nodes, sk.elements, props, node_mass=node_mass)
    for origin in ((0.0, 0.0, 0.0), (-0.03, 0.12, 0.01)):
        R = bare.rigid_body_vectors(origin)
        expected = _rigid_mass_matrix(masses, positions - np.asarray(origin))
        added = R.T @ (model.M @ R) - R.T @ (bare.M @ R)
        np.testing.assert_allclose(added, expected, rtol=0, atol=1e-14)
        assert np.abs(R.T @ (lumped.M @ R) - R.T @ (bare.M @ R) - expected).max() > 1e-6  # on the nodes: not so
    assert node_mass.sum() == pytest.approx(masses.sum(), rel=1e-14)


def test_an_attached_mass_is_a_mass_on_a_rigid_arm():
    """A mass 3 cm behind the tip of a clamped spar, attached to the tip node (mass_moments), vibrates as the same
    mass on the end of a short, stiff and nearly massless arm from the tip (an explicit element, 1e4 times
    stiffer): the first six natural frequencies agree within 1e-4 (measured 1.2e-5: the arm's own flexibility and
    mass); with the mass on the tip node instead the torsion-bending coupling is lost (measured: 2 % to a factor 3
    off, the mass's torsional inertia missing)."""
    spar = circular(2e-3, 0.3)
    n = 10
    nodes = np.column_stack([np.zeros(n + 1), np.linspace(0.0, 0.2, n + 1), np.zeros(n + 1)])
    elements = np.column_stack([np.arange(n), np.arange(1, n + 1)])
    mass, offset = 2e-3, np.array([-0.03, 0.0, 0.0])
    node_mass, moments = attached_masses(nodes, [mass], [nodes[-1] + offset])
    attached = build_model(nodes, elements, ElementProperties.uniform(n, spar, CARBON), node_mass=node_mass,
                           mass_moments=moments, clamped=[0])
    stiff = Material(E=1.2e15, G=5e13, density=1e-3)
    arm_nodes = np.vstack([nodes, nodes[-1] + offset])
    arm_elements = np.vstack([elements, [n, n + 1]])
    props = ElementProperties.from_sections([spar, spar], [CARBON, stiff], np.r_[np.zeros(n, int), 1])
    arm_mass = np.zeros(n + 2)
    arm_mass[-1] = mass
    arm = build_model(arm_nodes, arm_elements, props, orientation=(0.0, 0.0, 1.0), node_mass=arm_mass, clamped=[0])
    on_node = build_model(nodes, elements, ElementProperties.uniform(n, spar, CARBON), node_mass=node_mass, clamped=[0])
    f = [np.sqrt(solve_modes(m.K_free, m.M_free, 6).eigenvalues) for m in (attached, arm, on_node)]
    np.testing.assert_allclose(f[0], f[1], rtol=1e-4)
    assert np.abs(f[2] / f[1] - 1.0).max() > 0.03


def test_a_mapped_mass_moved_with_its_node_is_the_attached_mass():
    """Point masses given as mapped masses (build_model's mapped_masses) whose map is the rigid link to their nearest
    node, [I, -[r]x], are the rigidly attached masses of mass_moments (a second code path for the same kinetic
    energy): M, M_free and the natural frequencies agree to round-off."""
    from structure.model import nearest_nodes

    sk = _skeleton()
    props = ElementProperties.from_sections([circular(2e-3, 0.3)] * 3, [CARBON] * 3, sk.element_rod)
    masses, positions = _point_masses()
    node_mass, moments = attached_masses(sk.nodes, masses, positions)
    attached = build_model(sk.nodes, sk.elements, props, node_mass=node_mass, mass_moments=moments,
                           clamped=sk.root_nodes)
    nearest = nearest_nodes(sk.nodes, positions)
    maps = link_maps(sk.nodes, positions, [[(n, 1.0)] for n in nearest])
    mapped = build_model(sk.nodes, sk.elements, props, clamped=sk.root_nodes, mapped_masses=(masses, positions, maps))
    scale = abs(attached.M).max()
    assert abs(mapped.M - attached.M).max() < 1e-13 * scale and abs(mapped.M_free - attached.M_free).max() < 1e-13 * scale
    assert mapped.total_mass() == pytest.approx(attached.total_mass(), rel=1e-14)
    f = [solve_modes(m.K_free, m.M_free, 8).eigenvalues for m in (attached, mapped)]
    np.testing.assert_allclose(f[1], f[0], rtol=1e-10)


def test_masses_mapped_by_blended_rigid_links_keep_their_mass_centre_and_inertia():
    """Point masses moved by a blend of rigid links to several nodes (the skin moved with the interpolated field,
    fsi.builders.skin_masses): a rigid motion of the skeleton moves them rigidly, so the model's rigid-body mass
    matrix about any point has their exact mass, first moment and inertia (against the direct sum, to round-off),
    and M is symmetric, its added part positive semidefinite."""
    sk = _skeleton()
    props = ElementProperties.from_sections([circular(2e-3, 0.3)] * 3, [CARBON] * 3, sk.element_rod)
    masses, positions = _point_masses()
    rng = np.random.default_rng(3)
    links = blended_links(sk.nodes, positions, rng)
    bare = build_model(sk.nodes, sk.elements, props)
    model = build_model(sk.nodes, sk.elements, props, mapped_masses=(masses, positions,
                                                                      link_maps(sk.nodes, positions, links)))
    for origin in ((0.0, 0.0, 0.0), (-0.03, 0.12, 0.01)):
        R = bare.rigid_body_vectors(origin)
        added = R.T @ (model.M @ R) - R.T @ (bare.M @ R)
        np.testing.assert_allclose(added, _rigid_mass_matrix(masses, positions - np.asarray(origin)), rtol=0, atol=1e-14)
    added = (model.M - bare.M).toarray()
    assert np.abs(added - added.T).max() == 0.0 and np.linalg.eigvalsh(added).min() > -1e-15
    with pytest.raises(ValueError, match="mapped_masses"):
        build_model(sk.nodes, sk.elements, props, mapped_masses=(masses, positions, np.zeros((5, 3, 7))))
