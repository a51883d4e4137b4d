"""Lattice geometry against exact planform areas (rectangle s c; ellipse and
quarter-ellipse pi s c / 4 per wing)."""

from __future__ import annotations

import numpy as np
import pytest

from cfd.geometry import (
    build_wing_lattice,
    exact_planform_area,
    mirror_left,
    panel_area_vectors,
    panel_areas,
    planform_properties,
    sharpest_crease,
)

DEFAULT_NC, DEFAULT_NS = 6, 20  # the [wing] defaults (fsi/case/wing.py)


@pytest.mark.parametrize("planform", ["rectangle", "ellipse", "quarter-ellipse"])
@pytest.mark.parametrize("spacing", ["uniform", "cosine"])
def test_area_within_half_a_percent_at_default_panels(planform, spacing):
    s, c = 0.25, 0.12
    area = panel_areas(build_wing_lattice(planform, s, c, DEFAULT_NC, DEFAULT_NS, spacing)).sum()
    # Inscribed quadrilaterals under-estimate a curved edge; 0.5 % is the bound.
    assert abs(area / exact_planform_area(planform, s, c) - 1.0) < 5e-3


def test_exact_area_refuses_a_planform_without_a_closed_form():
    with pytest.raises(ValueError, match="'mesh'"):  # a mesh wing's area is its outline's (mesh_outline)
        exact_planform_area("mesh", 0.25, 0.12)


@pytest.mark.parametrize("planform", ["ellipse", "quarter-ellipse"])
@pytest.mark.parametrize("spacing, order", [("uniform", 1.4), ("cosine", 1.9)])
def test_area_converges_with_refinement(planform, spacing, order):
    """Uniform stations converge as h^1.5 (the chord's sqrt singularity at the tip);
    half-cosine stations as h^2 (the singularity is mapped away)."""
    errors = []
    for ns in (10, 20, 40, 80):
        area = panel_areas(build_wing_lattice(planform, 0.3, 0.1, 4, ns, spacing)).sum()
        errors.append(abs(area / exact_planform_area(planform, 0.3, 0.1) - 1.0))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > order), rates


def test_rectangle_is_exact_and_properties():
    v = build_wing_lattice("rectangle", 0.15, 0.08, 3, 7)
    props = planform_properties(v)
    assert props["wing_area"] == pytest.approx(2 * 0.15 * 0.08, rel=1e-14)
    assert props["aspect_ratio"] == pytest.approx(0.3**2 / (2 * 0.15 * 0.08), rel=1e-14)
    assert props["mean_aerodynamic_chord"] == pytest.approx(0.08, rel=1e-14)


def test_elliptic_mean_aerodynamic_chord():
    # MAC of an elliptic chord distribution: 8 c / (3 pi).
    v = build_wing_lattice("quarter-ellipse", 0.25, 0.12, 4, 80, "cosine")
    assert planform_properties(v)["mean_aerodynamic_chord"] == pytest.approx(8 * 0.12 / (3 * np.pi), rel=1e-3)


def test_mirror_keeps_panel_orientation_and_area():
    right = build_wing_lattice("quarter-ellipse", 0.25, 0.12, 4, 8, "cosine")
    left = mirror_left(right)
    assert np.all(left[:, :, 1] <= 0) and np.all(np.diff(left[0, :, 1]) > 0)
    assert np.all(panel_area_vectors(right)[..., 2] < 0) and np.all(panel_area_vectors(left)[..., 2] <= 0)
    assert panel_areas(left).sum() == pytest.approx(panel_areas(right).sum(), rel=1e-14)


def test_mesh_planform_projects_onto_a_cambered_surface(tmp_path):
    """A parabolic camber z = -k x (x + c) sampled as a triangle mesh: projected
    vertices take the surface height (linear interpolation inside a triangle,
    so the error is bounded by the mesh's sampling error)."""
    trimesh = pytest.importorskip("trimesh")
    c, s, k = 0.1, 0.2, 0.5
    x = np.linspace(-c * 1.05, 0.005, 61)
    y = np.linspace(-0.005, s * 1.02, 41)
    X, Y = np.meshgrid(x, y, indexing="ij")
    Z = -k * X * (X + c)
    verts = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    idx = np.arange(X.size).reshape(X.shape)
    faces = np.vstack([
        np.column_stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()]),
        np.column_stack([idx[:-1, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()]),
    ])
    path = tmp_path / "camber.stl"
    trimesh.Trimesh(verts, faces).export(path)
    v = build_wing_lattice("mesh", s, c, 4, 6, mesh_path=str(path), mesh_planform="rectangle")
    exact = -k * v[..., 0] * (v[..., 0] + c)
    dx = x[1] - x[0]
    assert np.max(np.abs(v[..., 2] - exact)) < k * dx**2  # interpolation error of a parabola
    assert np.max(np.abs(v[..., 2])) > 0.5 * k * c**2 / 4


@pytest.mark.parametrize("closed", [False, True])
def test_an_outline_with_a_straight_tip_keeps_its_tip_chord(closed):
    """cfd.outline: a rectangle given as its outline (root LE, tip LE, tip TE, root TE; open or closed) is the
    rectangle's lattice: exact area s c and the tip column from the leading to the trailing edge (with the tip's two
    points in both branches the tip chord came out zero and the area 0.0175 instead of 0.02)."""
    from cfd.outline import outline_lattice

    s, c = 0.2, 0.1
    outline = np.array([[0.0, 0.0], [0.0, s], [-c, s], [-c, 0.0]] + ([[0.0, 0.0]] if closed else []))
    v = outline_lattice(outline, 2, 4, "uniform")
    assert panel_areas(v).sum() == pytest.approx(s * c, rel=1e-14)
    np.testing.assert_allclose(v[:, -1, 0], [0.0, -0.05, -0.1], atol=1e-15)
    np.testing.assert_allclose(v, build_wing_lattice("rectangle", s, c, 2, 4, "uniform"), atol=1e-15)


def test_the_sharpest_crease_is_the_angle_between_neighbouring_panels():
    """A flat lattice has no crease; folding it about a spanwise line by 30 degrees (the rows behind turned about the
    line) gives 30 between the two panels at the fold, and folding it back over itself by 150 gives 150 (beyond 90:
    the surface has folded over); the same about a chordwise line. Exact: the panels stay planar."""
    flat = build_wing_lattice("rectangle", 0.2, 0.1, 4, 6, "uniform", "uniform")
    assert sharpest_crease(flat)[0] == pytest.approx(0.0, abs=1e-6)

    def folded(lattice, angle_deg, axis):
        out = lattice.copy()
        a = np.radians(angle_deg)
        if axis == 0:  # rows behind row 2 turned about the spanwise line through row 2
            d = out[2:, :, 0] - out[2, :, 0]
            out[2:, :, 0], out[2:, :, 2] = out[2, :, 0] + d * np.cos(a), -d * np.sin(a)
        else:  # columns beyond column 3 turned about the chordwise line through column 3
            d = out[:, 3:, 1] - out[:, 3:4, 1]
            out[:, 3:, 1], out[:, 3:, 2] = out[:, 3:4, 1] + d * np.cos(a), d * np.sin(a)
        return out

    for axis, where in ((0, (1, 0)), (1, (0, 2))):
        for angle in (30.0, 150.0):
            crease, panel = sharpest_crease(folded(flat, angle, axis))
            assert crease == pytest.approx(angle, abs=1e-9)
            assert panel[axis] == where[axis]
    # a panel of no area has no normal and is passed over; vertices that are not finite give nan
    collapsed = folded(flat, 60.0, 0)
    collapsed[4] = collapsed[3]  # the last row of panels flattened to lines
    assert sharpest_crease(collapsed)[0] == pytest.approx(60.0, abs=1e-9)
    broken = folded(flat, 60.0, 0)
    broken[0, 0, 2] = np.nan
    assert np.isnan(sharpest_crease(broken)[0])


@pytest.mark.parametrize("edit, message", [
    (lambda X, Y, Z: (X + 0.105, Y, Z), "lattice vertices lie outside the surface"),  # CAD's x = 0..c, aft positive
    (lambda X, Y, Z: (X, 0.75 * Y, Z), "lattice vertices lie outside the surface"),  # 75 % of the semi-span
    (lambda X, Y, Z: (1e3 * X, 1e3 * Y, 1e3 * Z), "give it in metres"),  # in mm
])
def test_a_surface_that_misses_the_planform_is_refused(tmp_path, edit, message):
    """A user's trial: a surface beside the planform gave a flat wing (lift 1e-16 N), one over 75 % of the span was
    carried on to the tip, one in mm gave a tilted plate, each without a word. Refused now, naming the wing frame."""
    trimesh = pytest.importorskip("trimesh")
    c, s = 0.1, 0.2
    X, Y = np.meshgrid(np.linspace(-c, 0.0, 21), np.linspace(0.0, s, 21), indexing="ij")
    X, Y, Z = edit(X, Y, -0.5 * X * (X + c))
    idx = np.arange(X.size).reshape(X.shape)
    faces = np.vstack([np.column_stack([idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()]),
                       np.column_stack([idx[:-1, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()])])
    path = tmp_path / "wing.stl"
    trimesh.Trimesh(np.column_stack([X.ravel(), Y.ravel(), Z.ravel()]), faces).export(path)
    with pytest.raises(ValueError, match=message) as error:
        build_wing_lattice("mesh", s, c, 4, 6, mesh_path=str(path), mesh_planform="rectangle")
    assert "x forward from the root leading edge" in str(error.value)
    same = np.meshgrid(np.linspace(-c, 0.0, 21), np.linspace(0.0, s, 21), indexing="ij")  # the surface itself: kept
    exact = tmp_path / "exact.stl"
    trimesh.Trimesh(np.column_stack([same[0].ravel(), same[1].ravel(), (-0.5 * same[0] * (same[0] + c)).ravel()]),
                    faces).export(exact)
    assert np.all(np.isfinite(build_wing_lattice("mesh", s, c, 4, 6, mesh_path=str(exact), mesh_planform="rectangle")))
