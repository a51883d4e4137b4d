"""Sections [structure] and [coupling]."""

from __future__ import annotations

from typing import Annotated, Literal, Optional

import numpy as np
from pydantic import Field, model_validator

from .base import POSITION_LIMIT, Direction3, Position3, Section


class Material(Section):
    """Material of a rod (isotropic, linear elastic)."""

    E: float = Field(..., ge=1.0, le=1e18, description="Young's modulus [Pa]")
    G: float = Field(..., ge=1.0, le=1e18, description="shear modulus [Pa]")
    density: float = Field(..., ge=1e-3, le=1e6, description="density [kg/m^3]")
    poisson: Optional[float] = Field(
        None,
        gt=-1.0,
        le=0.5,
        description="Poisson's ratio for the shear coefficient (Cowper); default E/(2G) - 1, which is only meaningful for an isotropic material (give it for orthotropic carbon rods, e.g. 0.3) [-]",
    )


GENERAL_REQUIRED = ("EA", "EIy", "EIz", "GJ", "mass_per_length", "torsional_inertia")
GEOMETRIC_KEYS = ("diameter", "inner_diameter", "width", "height")
SHAPE_KEYS = {"circular": ("diameter",), "hollow": ("diameter", "inner_diameter"), "rectangle": ("width", "height")}
"""The dimensions each geometric shape takes: another one given is refused (a user's trial gave a tube's
inner_diameter without shape = 'hollow' and got the default solid rod, 2.3 times the mass, without a word)."""


class RodSection(Section):
    """Cross-section of a rod: a geometric shape (with the rod's material), or 'general' (resultants given)."""

    shape: Literal["circular", "hollow", "rectangle", "general"] = Field(
        "circular", description="solid circle, hollow circle (tube), rectangular strip, or 'general': the stiffnesses and inertias given directly (no material)")
    diameter: Optional[float] = Field(None, ge=1e-6, le=10.0, description="outer diameter (circular, hollow) [m]")
    inner_diameter: Optional[float] = Field(None, ge=1e-6, le=10.0, description="inner diameter (hollow) [m]")
    width: Optional[float] = Field(None, ge=1e-6, le=10.0, description="width, in the wing plane (rectangle) [m]")
    height: Optional[float] = Field(None, ge=1e-6, le=10.0, description="thickness, normal to the wing plane (rectangle) [m]")
    EA: Optional[float] = Field(None, ge=1e-12, le=1e20, description="axial stiffness (general) [N]")
    EIy: Optional[float] = Field(None, ge=1e-12, le=1e20, description="bending stiffness about local y', deflection along z' (the wing normal by default: flapwise) (general) [N m^2]")
    EIz: Optional[float] = Field(None, ge=1e-12, le=1e20, description="bending stiffness about local z', deflection along y' (chordwise) (general) [N m^2]")
    GJ: Optional[float] = Field(None, ge=1e-12, le=1e20, description="torsional stiffness (general) [N m^2]")
    GAy: Optional[float] = Field(None, ge=1e-12, le=1e20, description="shear stiffness k G A along y' (general; default rigid in shear) [N]")
    GAz: Optional[float] = Field(None, ge=1e-12, le=1e20, description="shear stiffness k G A along z' (general; default rigid in shear) [N]")
    mass_per_length: Optional[float] = Field(None, ge=1e-9, le=1e6, description="mass per unit length (general) [kg/m]")
    torsional_inertia: Optional[float] = Field(
        None, ge=1e-15, le=1e6, description="torsional mass moment of inertia per unit length about the elastic axis, I_alpha (general) [kg m]")
    bending_inertia: Optional[list[Annotated[float, Field(ge=0.0, le=1e6)]]] = Field(
        None, min_length=2, max_length=2,
        description="rotary inertia of bending per unit length about the centre of mass, [i_y', i_z'] (general; default [0, 0]): a section spread along the chord has i_z', about the wing normal, close to its torsional inertia about the centre of mass, and with it the flapping rate's propeller moment softens the torsion (structure/frame.py) [kg m]")
    cg_offset: list[Annotated[float, Field(ge=-POSITION_LIMIT, le=POSITION_LIMIT)]] = Field(
        [0.0, 0.0], min_length=2, max_length=2,
        description="centre of mass from the elastic axis (the rod line) in the local [y', z'] axes (general): x' runs from the rod's first point to its next, y' = orientation x x' and z' = x' x y', so with the default orientation a rod listed root to tip has y' aft and z' down (listed tip to root, y' forward) [m]")

    @model_validator(mode="after")
    def _dimensions(self):
        if self.shape == "general":
            missing = [k for k in GENERAL_REQUIRED if getattr(self, k) is None]
            if missing:
                raise ValueError(f"a general section needs {', '.join('`' + k + '`' for k in missing)}")
            if self.bending_inertia is not None and any(v < 0.0 for v in self.bending_inertia):
                raise ValueError("`bending_inertia` must be non-negative")
            offset2 = self.cg_offset[0] ** 2 + self.cg_offset[1] ** 2
            if self.torsional_inertia < self.mass_per_length * offset2:
                raise ValueError("`torsional_inertia` about the elastic axis must be at least mass_per_length x the "
                                 "squared distance of the centre of mass from it (parallel-axis theorem)")
            given = [k for k in GEOMETRIC_KEYS if getattr(self, k) is not None]
            if given:
                raise ValueError(f"a general section takes no {', '.join(given)}")
            return self
        extra = [k for k in GENERAL_REQUIRED + ("GAy", "GAz", "bending_inertia") if getattr(self, k) is not None]
        if extra or self.cg_offset != [0.0, 0.0]:
            raise ValueError(f"{', '.join(extra + (['cg_offset'] if self.cg_offset != [0.0, 0.0] else []))}: "
                             f"only for shape = 'general'")
        foreign = [k for k in GEOMETRIC_KEYS if getattr(self, k) is not None and k not in SHAPE_KEYS[self.shape]]
        if foreign:
            hint = {"inner_diameter": "a tube is shape = 'hollow'", "width": "a strip is shape = 'rectangle'",
                    "height": "a strip is shape = 'rectangle'", "diameter": "a round rod is shape = 'circular' or "
                                                                            "'hollow'"}[foreign[0]]
            raise ValueError(f"{', '.join('`' + k + '`' for k in foreign)}: not a dimension of shape = "
                             f"'{self.shape}'{' (the default)' if 'shape' not in self.model_fields_set else ''}, which "
                             f"takes {', '.join('`' + k + '`' for k in SHAPE_KEYS[self.shape])}; {hint}")
        if self.shape in ("circular", "hollow") and self.diameter is None:
            raise ValueError(f"a {self.shape} section needs `diameter`")
        if self.shape == "hollow":
            if self.inner_diameter is None:
                raise ValueError("a hollow section needs `inner_diameter`")
            if self.inner_diameter >= self.diameter:
                raise ValueError("`inner_diameter` must be smaller than `diameter`")
        if self.shape == "rectangle" and (self.width is None or self.height is None):
            raise ValueError("a rectangle section needs `width` and `height`")
        return self


class Rod(Section):
    """One rod of the skeleton: a polyline in the wing frame meshed into beam elements."""

    name: str = Field(..., min_length=1, description="rod name")
    points: list[Position3] = Field(..., min_length=2, description="polyline vertices [x, y, z] in the wing frame [m]")
    section: RodSection = Field(..., description="cross-section")
    material: Optional[Material] = Field(None, description="material (every section shape but 'general')")
    elements: int = Field(8, ge=1, le=10000, description="beam elements along the rod")
    orientation: Direction3 = Field(
        [0.0, 0.0, 1.0],
        description="vector in the rod's local x'-z' plane, wing frame (default the wing normal: local z' is the flapping-bending direction and the thickness of a rectangular strip) [-]",
    )

    @model_validator(mode="after")
    def _material_for_geometric_sections(self):
        if self.section.shape != "general" and self.material is None:
            raise ValueError(f"a {self.section.shape} section needs `material`")
        if self.section.shape == "general" and self.material is not None:
            raise ValueError("a general section gives its stiffness and mass itself: no `material`")
        return self

    @model_validator(mode="after")
    def _no_zero_segments(self):
        for k, (a, b) in enumerate(zip(self.points[:-1], self.points[1:])):
            if sum((p - q) ** 2 for p, q in zip(a, b)) == 0.0:
                raise ValueError(f"points {k} and {k + 1} coincide")
        return self

    @model_validator(mode="after")
    def _orientation_across_the_rod(self):
        """The orientation fixes the section's axes, so it must point across every segment (the element frames would
        otherwise take global X instead, silently: a rectangle strip's modes moved from 20.20 to 18.72 Hz, a
        hostile-file trial)."""
        v = np.asarray(self.orientation, dtype=float)
        if not np.linalg.norm(v) > 0.0:
            raise ValueError("orientation = [0, 0, 0] points nowhere: give a vector across the rod (its local x'-z' "
                             "plane)")
        for k, (a, b) in enumerate(zip(self.points[:-1], self.points[1:])):
            d = np.asarray(b, dtype=float) - np.asarray(a, dtype=float)
            if np.linalg.norm(np.cross(v, d)) < ORIENTATION_MIN_SINE * np.linalg.norm(v) * np.linalg.norm(d):
                raise ValueError(f"orientation {list(self.orientation)} runs along the rod's segment from point {k} "
                                 f"to {k + 1}: give a vector across the rod (its local x'-z' plane)")
        return self


ORIENTATION_MIN_SINE = 1e-3
"""The smallest sine of the angle between a rod's orientation and its segments (Rod): 0.06 degrees."""


class LumpedMass(Section):
    """A point mass on the skeleton (a joint, a sensor) at its own position, rigidly mounted on the nearest node.

    Its offset from the node gives the node the mass's first and second moments (structure.model.attached_masses)."""

    mass: float = Field(..., gt=0.0, le=100.0, description="mass [kg]")
    position: Position3 = Field(..., description="position [x, y, z] in the wing frame [m]")


class Structure(Section):
    """[structure]: the wing structure."""

    model: Literal["rigid", "beam"] = Field("rigid", description="rigid wing, or Timoshenko-beam skeleton with a film skin")
    rods: list[Rod] = Field([], description="skeleton rods (model 'beam')")
    skin_areal_density: float = Field(0.0, ge=0.0, le=100.0, description="skin mass per unit area [kg/m^2]")
    skin_mass: Literal["interpolated", "nodes"] = Field(
        "interpolated", description="how the skin's mass moves: 'interpolated', the film's mass at four quadrature points per panel moved with the lattice by the [coupling] transfer of the nodes' displacements and rotations (its mass, first moment and inertia exact on planar panels), or 'nodes', each panel's mass on its nearest node (cruder)")
    damping: float = Field(0.0, ge=0.0, lt=1.0, description="structural damping ratio (Rayleigh, at the natural modes "
                                                            "damping_modes; the modes stage gives the ratio at every "
                                                            "mode)")
    damping_modes: list[Annotated[int, Field(ge=1, le=100)]] = Field(
        [1, 2], min_length=2, max_length=2,
        description="the two natural modes (1-based, in vacuo, not flapping) whose damping ratio Rayleigh damping "
                    "sets to `damping`: between their frequencies the ratio is below it, beyond them above; a round "
                    "spar's modes 1 and 2 share a frequency (its two bending planes), and [1, 3] then spans its first "
                    "bending to the next frequency (the modes stage warns)")
    lumped_masses: list[LumpedMass] = Field([], description="point masses on the skeleton (model 'beam')")
    modes: int = Field(10, ge=1, le=500, description="natural modes computed by the `modes` stage (model 'beam')")

    @model_validator(mode="after")
    def _beam_needs_rods(self):
        if self.model == "beam" and not self.rods:
            raise ValueError("model 'beam' needs at least one entry in `rods`")
        if self.damping_modes[0] == self.damping_modes[1]:
            raise ValueError("damping_modes: two different modes (Rayleigh damping is set at two frequencies)")
        return self


class Coupling(Section):
    """[coupling]: fluid-structure coupling of a beam wing (coupling/): the schemes, the transfer, the acceleration.

    The default is the robust choice for light flapping wings: "strong" with IQN-ILS. The air's added mass of
    a membrane wing is comparable to its structure's, which makes "loose" unstable, and the "periodic" scheme
    loads the structure with a whole cycle of fixed aerodynamic loads, without the aerodynamic damping and added
    mass, so its iteration needs a heavy wing (mass ratio well below one) to converge.
    """

    scheme: Literal["periodic", "strong", "loose"] = Field(
        "strong", description="coupling scheme: 'loose' (one fluid and one structure solve per step), 'strong' "
                              "(sub-iterations per step to the tolerance), 'periodic' (whole-cycle iterations, as "
                              "the reference study: needs a heavy wing)")
    mapping: Literal["rbf", "beam-spline"] = Field(
        "rbf", description="load/displacement transfer (coupling/transfer.py): 'rbf', the RBF over the skeleton's "
        "nodes with their rotations carried by rigid links; 'beam-spline', each lattice point attached to a skeleton "
        "that is one chain of rods along the span (a spar cranked or curved in the wing's plane with no rods across "
        "the chord, whose twist the RBF cannot carry: refused with 'rbf') at its spanwise station, linearly between "
        "the two nodes around it (coupling/beam_spline.py; rbf_kernel and rbf_radius unused)")
    links: Literal["nodal", "projected"] = Field(
        "nodal", description="how a lattice point follows the skeleton (coupling/transfer.py): 'nodal', a rigid link "
                             "from every node, u_n + theta_n x (x_a - x_n), blended by the RBF (the skin held to each "
                             "rod like a plate: a rod's torsion turns the skin beside it, and the skin's loads twist "
                             "the rod); 'projected', a rigid link from the point's projection x^ on the skeleton's "
                             "plane (or line), u(x^) + theta(x^) x (x_a - x^), as a beam spline: under a planar "
                             "skeleton a flat lattice follows the nodes' translations alone (the skin spans the rods "
                             "like a film and twists none of them), a single straight spar's twist still turns its "
                             "chords; for a film over thin battens, 'projected' (nodal links let the skin's inertia "
                             "twist them: a trial's first mode 28.4 Hz nodal, 39.6 Hz projected, about 41 Hz by hand)")
    rbf_kernel: Literal["wendland-c2", "thin-plate", "gaussian"] = Field("wendland-c2", description="radial basis function")
    rbf_radius: float = Field(0.05, gt=0.0, description="support radius of the RBF (Wendland), shape length (Gaussian) [m]")
    acceleration: Literal["none", "constant", "aitken", "iqn-ils"] = Field("iqn-ils", description="convergence acceleration (coupling/acceleration.py)")
    added_mass: Literal["apparent", "none"] = Field(
        "apparent", description="'apparent': the strong scheme's structure steps take the lattice's apparent mass, "
                                "balanced by its load at the iterate (cfd/apparent_mass.py, coupling/beam.py): the "
                                "same coupled solution, in fewer sub-iterations on a membrane wing (on a single "
                                "spar heavier than the air, more); 'none': the plain fixed point. The loose and "
                                "periodic schemes do not use it")
    relaxation: float = Field(0.5, gt=0.0, le=1.0, description=(
        "relaxation factor of acceleration 'constant', the first one of 'aitken' and 'iqn-ils'; 'none' takes none "
        "(the plain fixed point)"))
    tolerance: float = Field(1e-4, gt=0.0, lt=1.0, description="relative residual of the coupling iteration (interface displacement)")
    max_iterations: int = Field(
        30, ge=1, le=1000, description="most sub-iterations per step ('strong'), or cycle iterations ('periodic')")
