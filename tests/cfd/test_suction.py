"""Leading-edge suction efficiency (cfd.panel_loads, ``UVLMOptions.suction_efficiency``).

The model (DeLaurier 1993's suction efficiency eta_s with Polhamus's 1966 analogy) keeps eta_s
of the leading-edge suction, the in-plane forward force of the bound vortices, and turns the rest
normal to the surface. Checks on a steady flat rectangular wing of aspect ratio 16 at 8 degrees
(prescribed wake), where the circulation does not depend on eta_s (the correction is in the
loads), so the identities hold to what the chordwise bound segments carry in plane (their
Kutta-Joukowski force comes from the spanwise velocity, tip effects; tolerance 1e-3 of the force):

- eta_s = 1 is the attached flow bit for bit;
- eta_s = 0: no in-plane force is left, the resultant is normal to the plate (drag / lift =
  tan(alpha)), and the normal force has gained the attached flow's suction (Polhamus: the lost
  suction reappears as normal force, Polhamus 1966 eq. 5 with K_v = the suction's factor);
- eta_s = 0.5: half the suction stays in plane, half is added to the normal force.
Also: the attached flow's suction against lifting-line theory: the resultant of an elliptically
loaded flat wing is tilted back from the plate's normal by the induced incidence, so its
suction, the resultant's component along the plate, C_L sin(alpha) - C_Di cos(alpha) with
C_Di = C_L^2 / (pi AR) (Katz & Plotkin sec. 8.1); the rectangular wing's span efficiency is
slightly below 1 (more induced drag, less suction): measured 0.9 % below the elliptic value
(an audit: e = 0.927 accounts for it; the reference divided by cos(alpha), used until then, read
1.9 %); tolerance 2 %.
"""

import numpy as np
import pytest

from cfd.geometry import build_wing_lattice
from cfd.kinematics import freestream
from cfd.uvlm import UVLMOptions, UVLMSolver

pytestmark = pytest.mark.usefixtures("one_numba_thread")

U, RHO, ALPHA = 10.0, 1.225, np.radians(8.0)
S, C = 0.8, 0.1  # semi-span, chord: AR 16


def steady_force(eta=None, steps=120):
    wing = build_wing_lattice("rectangle", S, C, 4, 16, spacing="cosine")
    kw = {} if eta is None else {"suction_efficiency": eta}
    options = UVLMOptions(freestream=freestream(U, ALPHA), density=RHO, core_radius=1e-3, wake="prescribed",
                          shed_fraction=0.25, far_field_theta=0.0, symmetry=True, **kw)
    solver = UVLMSolver([(4, 16)], options)
    zero = np.zeros_like(wing)
    for _ in range(steps):
        result = solver.step([wing], [zero], 0.25 * C / U)
    return result


# plate axes: forward along the chord (body x), normal up (body -z); the plate lies in z = 0
T, N = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, -1.0])
LIFT, DRAG = np.array([np.sin(ALPHA), 0.0, -np.cos(ALPHA)]), np.array([-np.cos(ALPHA), 0.0, -np.sin(ALPHA)])


def test_suction_efficiency_one_is_the_attached_flow():
    a, b = steady_force(steps=30), steady_force(1.0, steps=30)
    assert np.array_equal(a.force, b.force) and np.array_equal(a.moment, b.moment)
    assert all(np.array_equal(x, y) for x, y in zip(a.vertex_forces, b.vertex_forces))


def test_lost_suction_turns_into_normal_force():
    attached, none, half = steady_force(), steady_force(0.0), steady_force(0.5)
    suction = float(attached.force @ T)
    scale = float(np.linalg.norm(attached.force))
    assert suction > 0.05 * scale  # a lifting flat plate pulls forward at its leading edge
    assert abs(none.force @ T) <= 1e-3 * scale
    assert none.force @ DRAG / (none.force @ LIFT) == pytest.approx(np.tan(ALPHA), rel=1e-3)
    assert none.force @ N == pytest.approx(attached.force @ N + suction, abs=1e-3 * scale)
    assert half.force @ T == pytest.approx(0.5 * suction, abs=1e-3 * scale)
    assert half.force @ N == pytest.approx(attached.force @ N + 0.5 * suction, abs=1e-3 * scale)
    # the attached suction against lifting-line theory (module docstring)
    q_area = 0.5 * RHO * U**2 * 2.0 * S * C
    cl = float(attached.force @ LIFT) / q_area
    aspect = 2.0 * S / C
    elliptic = cl * np.sin(ALPHA) - cl**2 / (np.pi * aspect) * np.cos(ALPHA)
    assert suction / q_area == pytest.approx(elliptic, rel=0.02)
    assert suction / q_area < elliptic  # the rectangle's span efficiency below 1


def test_a_swept_edges_lost_suction_is_its_whole_in_plane_force():
    """Polhamus's analogy on a swept edge: the suction acts normal to the edge, |P| = T / cos(Lambda) of its chordwise
    part T, and all of it turns normal at eta_s = 0 (cfd.panel_loads). A constant-chord flat wing swept back 45 degrees
    (AR 6, steady, prescribed wake; the rows of its lattice all parallel to the leading edge): the loads of eta_s = 0
    less the attached ones, summed over the wing without its image, have an in-plane part normal to the edge (as much
    spanwise as chordwise) and a normal part of the same size, sqrt(2) times the chordwise suction removed; to 1e-9 of
    it, as every segment's change is along the same two directions. (Turning only T, as before 2026-12-24, gave a normal
    gain of T and left the spanwise part in plane.)"""
    sweep = np.radians(45.0)
    span, chord = 0.3, 0.1
    wing = build_wing_lattice("rectangle", span, chord, 4, 12, spacing="uniform")
    wing[..., 0] -= np.tan(sweep) * wing[..., 1]  # rows swept back: x falls along y

    def per_wing(eta):
        options = UVLMOptions(freestream=freestream(U, ALPHA), density=RHO, core_radius=1e-3, wake="prescribed",
                              shed_fraction=0.25, far_field_theta=0.0, symmetry=True, suction_efficiency=eta)
        solver = UVLMSolver([(4, 12)], options)
        for _ in range(60):
            result = solver.step([wing], [np.zeros_like(wing)], 0.25 * chord / U)
        return result.vertex_forces[0].sum(axis=(0, 1))

    change = per_wing(0.0) - per_wing(1.0)
    removed_chordwise = -change @ T
    assert removed_chordwise > 0.0
    edge_normal = np.array([np.cos(sweep), np.sin(sweep), 0.0])  # in plane, normal to the rows, forward
    in_plane = change - (change @ N) * N
    np.testing.assert_allclose(in_plane, -np.linalg.norm(in_plane) * edge_normal, rtol=0.0,
                               atol=1e-9 * removed_chordwise)
    assert change @ N == pytest.approx(np.sqrt(2.0) * removed_chordwise, rel=1e-9)


@pytest.mark.parametrize("which", ["suction_efficiency_0", "separated"])
def test_no_in_plane_force_is_left_on_a_swept_segment(which):
    """cfd.panel_loads on a swept flat lattice (45 degrees), its spanwise segments alone carrying circulation: with
    eta_s = 0, or on strips shedding from their leading edge (``separated``), every spanwise segment's forward in-plane
    force (normal to the swept segment) is gone, and with eta_s = 0 its magnitude is in the normal force; before
    2026-12-24 the suction's spanwise part, T tan(Lambda), stayed in plane in both."""
    from cfd.geometry import panel_area_vectors, panel_centroids
    from cfd.panel_loads import panel_loads
    from cfd.uvlm import ring_lattice

    sweep = np.radians(45.0)
    wing = build_wing_lattice("rectangle", 0.3, 0.1, 4, 6, spacing="uniform")
    wing[..., 0] -= np.tan(sweep) * wing[..., 1]
    rings = ring_lattice(wing)
    nc, ns = 4, 6
    g_span = np.full((nc + 1, ns), 0.4)
    g_span[nc] = 0.0  # no tied wake ring
    g_chord = np.zeros((nc, ns + 1))
    vinf = U * np.array([np.cos(ALPHA), 0.0, -np.sin(ALPHA)])  # with these rings' sense: the suction forward

    def loads(eta, separated):
        return panel_loads(rings, np.zeros_like(rings), panel_area_vectors(wing), panel_centroids(wing), g_span,
                           g_chord, np.zeros((nc + 1, ns, 3)), np.zeros((nc, ns + 1, 3)), vinf, np.zeros((nc, ns)), RHO,
                           np.zeros(3), False, eta, np.full(ns, separated))

    attached = loads(1.0, False)[2]
    in_plane = attached - (attached @ N) * N
    assert in_plane @ T > 0.0 and abs(in_plane[1]) > 0.5 * abs(in_plane[0])  # forward, normal to the swept rows
    changed = loads(0.0, False)[2] if which == "suction_efficiency_0" else loads(1.0, True)[2]
    left = changed - (changed @ N) * N
    np.testing.assert_allclose(left, 0.0, atol=1e-12 * np.linalg.norm(attached))
    if which == "suction_efficiency_0":
        assert abs(changed @ N) == pytest.approx(abs(attached @ N) + np.linalg.norm(in_plane), rel=1e-12)
    else:
        assert changed @ N == pytest.approx(attached @ N, rel=1e-12)
