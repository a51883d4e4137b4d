"""Section [dynamics]: the multi-body flight simulation (body + massive flapping wings).

Everything the multi-body model needs that is not already in [flight] (speed, air density,
gravity), [kinematics] (flapping and feathering motion) and [wing] (planform, for the
quasi-steady loads) is here.  Wing data are those of the RIGHT (starboard) wing; the left
wing is its mirror image (y -> -y), DESIGN §3.  Equations: stability/multibody.py and
docs/multibody.md.
"""

from __future__ import annotations

from typing import Literal, Optional

import numpy as np
from pydantic import Field, model_validator

from .base import PathText, Section, Position3, Vector3

TRIANGLE_TOLERANCE = 1e-9
"""Relative slack of the triangle inequality I_a + I_b >= I_c: a thin plate or a rod meets it with equality."""


def inertia_problem(moments, products, key: str) -> str | None:
    """Why the inertia tensor of ``key`` (moments [Ixx, Iyy, Izz], products [Ixy, Ixz, Iyz] as integrals of x y dm)
    cannot belong to a rigid body, or None: its principal moments must be positive and each at most the sum
    of the other two (I_c = integral of (a^2 + b^2) dm <= I_a + I_b; Goldstein, Classical Mechanics, sec. 5.3)."""
    (ixx, iyy, izz), (ixy, ixz, iyz) = moments, products
    # stability.multibody.inertia_tensor's convention, written out: importing the solvers to check a case costs 0.4 s
    tensor = np.array([[ixx, -ixy, -ixz], [-ixy, iyy, -iyz], [-ixz, -iyz, izz]], dtype=float)
    principal = np.linalg.eigvalsh(tensor)
    if not principal[0] > 0.0:
        return (f"`{key}`: the principal moments of inertia {_listed(principal)} kg m^2 must be positive (check the "
                "moments and the products of inertia)")
    if principal[0] + principal[1] < principal[2] * (1.0 - TRIANGLE_TOLERANCE):
        return (f"`{key}`: the principal moments of inertia {_listed(principal)} kg m^2 violate the triangle "
                f"inequality (I1 + I2 = {principal[0] + principal[1]:.4g} < I3 = {principal[2]:.4g}): no rigid body "
                "has them; a thin plate has I3 = I1 + I2")
    return None


def _listed(values) -> str:
    return "[" + ", ".join(f"{v:.4g}" for v in values) + "]"


class Dynamics(Section):
    """[dynamics]: body + massive wings simulated in the time domain."""

    duration: float = Field(..., gt=0.0, le=1000.0, description="simulated time [s]")
    models: list[Literal["multibody", "single"]] = Field(
        ["multibody", "single"], min_length=1, max_length=2,
        description="models to run: 'multibody' (body + wings, inertial coupling) and/or 'single' "
                    "(one rigid 6-DOF body, wing mass lumped at the mean flap angle, no coupling terms) [-]",
    )
    method: Literal["DOP853", "Radau", "RK45"] = Field("DOP853", description="scipy.integrate.solve_ivp method [-]")
    rtol: float = Field(1e-8, gt=0.0, lt=1.0, description="relative tolerance of the integrator [-]")
    atol: float = Field(1e-10, gt=0.0, description="absolute tolerance of the integrator, in the units of each state component [m, -, m/s, rad/s]")
    samples_per_cycle: int = Field(50, ge=4, le=10000, description="output samples per flap cycle [-]")

    body_mass: float = Field(..., gt=0.0, le=1000.0, description="body mass, wings excluded [kg]")
    body_inertia: Vector3 = Field(..., description="body moments of inertia [Ixx, Iyy, Izz] about the body CG, body axes [kg m^2]")
    body_inertia_products: Vector3 = Field(
        [0.0, 0.0, 0.0], description="body products of inertia [Ixy, Ixz, Iyz] = [∫xy dm, ∫xz dm, ∫yz dm] about the body CG [kg m^2]"
    )
    wing_mass: float = Field(0.0, ge=0.0, le=1000.0, description="mass of one wing [kg]")
    wing_inertia: Vector3 = Field(
        [0.0, 0.0, 0.0], description="moments of inertia [Ixx, Iyy, Izz] of the right wing about its CG, wing axes [kg m^2]"
    )
    wing_inertia_products: Vector3 = Field(
        [0.0, 0.0, 0.0], description="products of inertia [Ixy, Ixz, Iyz] of the right wing about its CG, wing axes [kg m^2]"
    )
    wing_cg: Position3 = Field([0.0, 0.1, 0.0], description="right-wing CG in its wing frame, from the hinge (root leading edge) [m]")
    sweep_deg: float = Field(0.0, ge=-60.0, le=60.0, description="fixed sweep of each wing in its stroke plane, tip aft positive [deg]")
    hinge: Position3 = Field([0.0, 0.0, 0.0], description="right-wing hinge (root leading edge) in body axes from the body CG [m]")

    altitude: float = Field(0.0, ge=-1e4, le=1e5,
                            description="initial altitude, -z of the body CG in the inertial frame [m]")
    pitch_deg: float = Field(0.0, ge=-90.0, le=90.0, description="initial pitch angle theta [deg]")
    roll_deg: float = Field(0.0, ge=-180.0, le=180.0, description="initial roll angle phi [deg]")
    yaw_deg: float = Field(0.0, ge=-180.0, le=180.0, description="initial yaw angle psi [deg]")
    initial_velocity: Optional[Vector3] = Field(
        None, description="initial body-axis velocity [u, v, w] of the body CG [m/s]; default: flight.velocity along the horizontal"
    )
    initial_rates_deg: Vector3 = Field([0.0, 0.0, 0.0], description="initial body rates [p, q, r] [deg/s]")
    initial_motion_of: Literal["body", "vehicle"] = Field(
        "body",
        description="'body': initial velocity and rates are those of the body (the study's choice; the flapping wings "
                    "then add their own momentum); 'vehicle': they are the mean motion of the whole vehicle (the body's "
                    "are chosen so that the system has the momenta of the lumped rigid body) [-]",
    )

    loads: Literal["none", "table", "quasi-steady"] = Field("none", description="external (aerodynamic) load source [-]")
    load_table: Optional[PathText] = Field(
        None, description="CSV of body-axis loads against flap phase for loads 'table' (columns phase or phase_deg, and any of "
                          "Fx, Fy, Fz [N], Mx, My, Mz [N m]); relative to the case file [path]"
    )
    table_phase_shift_deg: float = Field(0.0, ge=-360.0, le=360.0, description="phase added to the flap phase before the table is read [deg]")
    table_moment_reference: Position3 = Field(
        [0.0, 0.0, 0.0], description="point the table moments are about, body axes from the body CG [m]"
    )
    strips: int = Field(20, ge=1, le=1000, description="blade-element strips per wing (loads 'quasi-steady') [-]")
    lift_slope: float = Field(6.283185307179586, gt=0.0, le=20.0, description="quasi-steady C_L = lift_slope sin(a) cos(a) [1/rad]")
    cd0: float = Field(0.05, ge=0.0, le=2.0, description="quasi-steady zero-lift drag coefficient [-]")
    cd90: float = Field(2.0, ge=0.0, le=5.0, description="quasi-steady C_D = cd0 + cd90 sin^2(a) [-]")

    @model_validator(mode="after")
    def _table_needs_file(self):
        if self.loads == "table" and not self.load_table:
            raise ValueError("loads 'table' needs `load_table` (a CSV file)")
        return self

    @model_validator(mode="after")
    def _rigid_body_inertias(self):
        problems = [inertia_problem(self.body_inertia, self.body_inertia_products, "body_inertia")]
        if self.wing_mass > 0.0:
            problems.append(inertia_problem(self.wing_inertia, self.wing_inertia_products, "wing_inertia"))
        elif any(self.wing_inertia) or any(self.wing_inertia_products):
            problems.append("`wing_inertia`: a wing of zero `wing_mass` has no inertia (give its mass, or zero inertia)")
        problems = [p for p in problems if p]
        if problems:
            raise ValueError("; ".join(problems))
        return self
