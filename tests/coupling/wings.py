"""Helper of the coupling tests: a small flapping wing on a leading-edge spar, built from the leaves
(cfd, structure) and joined by coupling's adaptors, without case files."""

from __future__ import annotations

import numpy as np

from cfd.geometry import build_wing_lattice
from cfd.kinematics import WingKinematics, freestream, rigid_state
from cfd.uvlm import UVLMOptions, UVLMSolver
from coupling.beam import BeamStructure
from coupling.fluid import FlappingWing
from coupling.transfer import Transfer
from structure.frame import PrescribedFrame
from structure.model import ElementProperties, build_model, rayleigh_coefficients, rayleigh_damping
from structure.modal import solve_modes
from structure.newmark import Newmark
from structure.sections import Material, circular

SPAN, CHORD = 0.15, 0.06


def spar_model(diameter=2e-3, E=120e9, density=1600.0, elements=8, spar_x=0.0, skin_mass=0.0, n_lattice=None):
    """A straight spar along y at x = spar_x (wing frame), clamped at the root, with an optional mass
    per node (a light skin)."""
    y = np.linspace(0.0, SPAN, elements + 1)
    nodes = np.column_stack([np.full_like(y, spar_x), y, np.zeros_like(y)])
    mat = Material(E=E, G=E / 2.6, density=density)
    props = ElementProperties.uniform(elements, circular(diameter, 0.3), mat)
    node_mass = np.full(len(nodes), skin_mass)
    return build_model(nodes, np.column_stack([np.arange(elements), np.arange(1, elements + 1)]), props,
                       node_mass=node_mass, clamped=[0])


class FlappingSparWing:
    """The coupled pieces of a small flapping wing (rectangle SPAN x CHORD, 3 x 6 panels)."""

    def __init__(self, model, velocity=5.0, alpha=np.radians(4.0), frequency=10.0, amplitude=0.5, rho=1.225,
                 steps_per_cycle=20, damping=0.02, wake="prescribed", nc=3, ns=6, kinematics=None, added_mass=False):
        self.lattice = build_wing_lattice("rectangle", SPAN, CHORD, nc, ns, "uniform", "uniform")
        self.kinematics = kinematics or WingKinematics.sinusoid(frequency, amplitude)
        self.dt = self.kinematics.period / steps_per_cycle
        self.steps_per_cycle = steps_per_cycle
        self.model = model
        options = UVLMOptions(freestream=freestream(velocity, alpha), density=rho, core_radius=1e-3, wake=wake,
                              shed_fraction=0.25, far_field_theta=0.0, symmetry=True,
                              max_wake_rows=2 * steps_per_cycle)
        self.solver = UVLMSolver([(nc, ns)], options)
        kin = self.kinematics
        self.fluid = FlappingWing(self.solver, self.lattice, self.dt, lambda t: kin.pose(t).rotation,
                                  lambda t, d, r: rigid_state(kin.pose(t), self.lattice + d, r),
                                  lambda x, v: ([x], [v]))
        a = b = 0.0
        if damping > 0:
            w = solve_modes(model.K_free, model.M_free, 2).omega
            a, b = rayleigh_coefficients(damping, w[0], w[1])
        self.damping_matrix = rayleigh_damping(model, a, b) if damping > 0 else None
        self.frame = PrescribedFrame(kin.pose)
        points = self.lattice.reshape(-1, 3)
        self.transfer = Transfer(model.nodes, points, "wendland-c2", 0.06, fixed=points[:, 1] <= 1e-9)
        self.integrator = Newmark.for_model(model, self.dt, damping=self.damping_matrix, motion=self.frame)
        # added_mass: the structure's steps take the lattice's apparent mass (coupling.beam)
        self.structure = BeamStructure(self.integrator, self.transfer,
                                       added_mass=self.fluid.apparent_mass() if added_mass else None)

    def structure_only(self) -> Newmark:
        """A second integrator of the same skeleton and frame motion, without aerodynamic loads."""
        return Newmark.for_model(self.model, self.dt, damping=self.damping_matrix, motion=self.frame)
