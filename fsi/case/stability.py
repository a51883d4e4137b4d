"""Sections [trim], [derivatives] and [stability] (stages trim, derivatives, stability, sweep)."""

from __future__ import annotations

from typing import Annotated, Literal, Optional

from pydantic import Field, model_validator

from .base import Section

# Limits on the numbers of these sections, so that a slip of the pen (1e300) is a case error naming its key, not an
# overflow in a run: speeds as [flight] velocity's, angles within +-90 deg, pitch rates within +-100 rad/s, given
# derivatives within +-1e12 SI (a Boeing 747's Zw is -1e6 N s/m).
Speed = Annotated[float, Field(ge=-100.0, le=100.0)]
Angle = Annotated[float, Field(ge=-90.0, le=90.0)]
Rate = Annotated[float, Field(ge=-100.0, le=100.0)]
Derivative = Annotated[float, Field(ge=-1e12, le=1e12)]

DERIVATIVE_NAMES = ("Xu", "Xw", "Zu", "Zw", "Mu", "Mw")
PITCH_RATE_NAMES = ("Xq", "Zq", "Mq")


class Trim(Section):
    """[trim]: the equilibrium search (stability/trim.py).

    Equations and the unknowns they are solved for: X = 0 (thrust = drag) for the
    velocity, or for alpha when alpha is the only unknown; Z = -m g (lift = weight)
    for alpha when the mass is given; with mass = "from-lift" the weight is the mean
    lift at the solution. The tail moment cancels the mean pitching moment.
    """

    unknowns: list[Literal["velocity", "angle_of_attack", "tail_incidence"]] = Field(
        ["velocity"], min_length=1, max_length=3,
        description="trim unknowns: ['velocity'], ['angle_of_attack'] or both (both need mass = 'given', their "
                    "default), and 'tail_incidence' (M = 0 by the [tail]'s incidence, no tunable moment on top: tail = "
                    "false, the default with a [tail])")
    mass: Literal["from-lift", "given"] = Field(
        "from-lift", description="weight equals the mean lift (the study's tunable weight), or the [vehicle] mass is "
                                 "used; default 'given' where both the velocity and the angle of attack are unknowns "
                                 "(X = 0 and Z = -m g solved for both), 'from-lift' otherwise")
    given: bool = Field(
        False, description="take [flight] velocity, angle_of_attack_deg and [vehicle] mass as the trim state, "
                           "without aero runs (tail moment 0, the summary's residuals null: none was computed; for "
                           "given derivatives)")
    tail: bool = Field(True, description="a tunable tail supplies the moment that cancels the mean pitching moment; "
                                         "default true without a [tail] section, false with one (the [tail]'s own "
                                         "moment is in the runs)")
    velocity_bounds: list[Speed] = Field([0.5, 30.0], min_length=2, max_length=2, description="search bounds of the velocity [m/s]")
    angle_of_attack_bounds_deg: list[Angle] = Field([-10.0, 30.0], min_length=2, max_length=2, description="search bounds of alpha [deg]")
    tail_incidence_bounds_deg: list[Angle] = Field(
        [-20.0, 20.0], min_length=2, max_length=2, description="search bounds of the tail incidence, absolute [deg]; the search starts at the [tail] "
                                         "incidence, clipped to them")
    force_tolerance: float = Field(1e-3, gt=0.0, description="tolerance on the X (and Z) residual [N]")
    moment_tolerance: float = Field(1e-5, gt=0.0, description=(
        "tolerance on the M residual [N m] (met exactly by the tunable tail; by a [tail] incidence only to the runs' "
        "scatter: a trial's bird wing with a tail had cycle means of M scattering by 1e-3 N m, loosen it there)"))
    max_evaluations: int = Field(20, ge=1, le=1000, description="most force evaluations (aero runs)")
    scan_points: int = Field(5, ge=2, le=200, description=(
        "values scanned across the bounds of a single unknown, or of the velocity where Newton on two starts far from "
        "the equilibrium (run in parallel)"))
    fd_velocity_step: float = Field(0.05, gt=0.0, description="finite-difference step of the velocity for Newton (two unknowns) [m/s]")
    fd_alpha_step_deg: float = Field(0.25, gt=0.0, description="finite-difference step of alpha for Newton (two unknowns) [deg]")
    fd_incidence_step_deg: float = Field(0.5, gt=0.0, description="first step of the tail-incidence secant (the tail balance) [deg]")

    @model_validator(mode="before")
    @classmethod
    def _mass_default(cls, data):
        """mass = 'given' by default where both flight unknowns are asked for: with the weight from the lift only X = 0
        is left to solve, so DESIGN.md's ["velocity", "angle_of_attack"] needs the [vehicle] mass."""
        if isinstance(data, dict) and "mass" not in data and isinstance(data.get("unknowns"), list):
            if {"velocity", "angle_of_attack"} <= set(u for u in data["unknowns"] if isinstance(u, str)):
                return {**data, "mass": "given"}
        return data

    @model_validator(mode="after")
    def _bounds(self):
        if self.velocity_bounds[0] >= self.velocity_bounds[1]:
            raise ValueError("velocity_bounds: lower bound must be below the upper bound")
        if self.velocity_bounds[0] <= 0.0:
            raise ValueError("velocity_bounds: the lower bound must be positive (forward flight)")
        if self.angle_of_attack_bounds_deg[0] >= self.angle_of_attack_bounds_deg[1]:
            raise ValueError("angle_of_attack_bounds_deg: lower bound must be below the upper bound")
        if len(set(self.unknowns)) != len(self.unknowns):
            raise ValueError("unknowns: each unknown may appear once")
        if self.tail_incidence_bounds_deg[0] >= self.tail_incidence_bounds_deg[1]:
            raise ValueError("tail_incidence_bounds_deg: lower bound must be below the upper bound")
        flight = [u for u in self.unknowns if u != "tail_incidence"]
        if not flight:
            raise ValueError("unknowns: give the velocity or the angle of attack (thrust = drag) too")
        if "tail_incidence" in self.unknowns and self.tail:
            raise ValueError("unknowns: the tail incidence trims M = 0 itself: set tail = false (no tunable tail "
                             "moment on top)")
        if self.mass == "from-lift" and len(flight) == 2:
            raise ValueError("unknowns: with mass = 'from-lift' only X = 0 is solved, so give one unknown "
                             "(or mass = 'given' to solve X = 0 and Z = -m g for both)")
        return self


class Derivatives(Section):
    """[derivatives]: perturbed runs around trim, or given values (stability/derivatives.py)."""

    velocity_steps: list[Speed] = Field([-0.5, 0.5], min_length=1, description="forward-speed perturbations du at fixed attitude [m/s]")
    alpha_steps_deg: list[Angle] = Field([-1.0, 1.0], min_length=1, description="incidence perturbations (w = U tan(d_alpha) at fixed u) [deg]")
    pitch_rate_steps: list[Rate] = Field(
        [], description="pitch-rate perturbations q for Xq, Zq, Mq [rad/s, nose up]: steady rotation about the CG at the "
                        "trim speed and attitude (fsi/aero_runs.py); empty: none")
    r2_min: float = Field(0.99, gt=0.0, le=1.0, description="a fit with R^2 below this is reported as not linear [-]")
    periodic_tolerance: Optional[float] = Field(
        None, gt=0.0, lt=1.0,
        description="periodicity tolerance of the perturbed runs (default [aero] periodic_tolerance); where a "
                    "derivative's runs' means move from cycle to cycle by more than 1/20 of its response over the "
                    "steps, the stage tightens it and flies them again, at most twice (fsi/stages/derivatives.py) [-]")
    given_form: Literal["dimensional", "nondimensional"] = Field(
        "dimensional", description="given values are SI, or Sun-group non-dimensional (Xu+ = Xu/(rho U S/2), Mu+ = Mu/(rho U S c/2), ...)")
    Xu: Optional[Derivative] = Field(None, description="given dX/du [N s/m]; with all six given, no runs are made")
    Xw: Optional[Derivative] = Field(None, description="given dX/dw [N s/m]")
    Zu: Optional[Derivative] = Field(None, description="given dZ/du [N s/m]")
    Zw: Optional[Derivative] = Field(None, description="given dZ/dw [N s/m]")
    Mu: Optional[Derivative] = Field(None, description="given dM/du [N s]")
    Mw: Optional[Derivative] = Field(None, description="given dM/dw [N s]")
    Xq: Optional[Derivative] = Field(None, description="given dX/dq [N s/rad]")
    Zq: Optional[Derivative] = Field(None, description="given dZ/dq [N s/rad]")
    Mq: Optional[Derivative] = Field(None, description="given dM/dq [N m s/rad]")
    mass_nondim: Optional[float] = Field(None, gt=0.0, description="m+ = m/(rho S c/2) [-]; replaces the trim mass (non-dimensional studies)")
    pitch_inertia_nondim: Optional[float] = Field(None, gt=0.0, description="Iy+ = Iy/(rho S c^3/2) [-]; replaces [vehicle] pitch_inertia")
    gravity_nondim: Optional[float] = Field(None, gt=0.0, description="g+ = g c/U^2 [-]; replaces [flight] gravity")
    reference_speed: Optional[float] = Field(None, ge=1e-3, le=1e3, description=(
        "reference speed U of the non-dimensional forms [m/s] (default: trim speed; mean wing speed in hover)"))
    reference_chord: Optional[float] = Field(None, ge=1e-4, le=1e3, description=(
        "reference length c [m] (default: mean aerodynamic chord from geometry)"))
    reference_area: Optional[float] = Field(None, ge=1e-8, le=1e6, description=(
        "reference area S, both wings [m^2] (default: wing area from geometry)"))

    def given_values(self) -> dict[str, float]:
        return {k: getattr(self, k) for k in DERIVATIVE_NAMES + PITCH_RATE_NAMES if getattr(self, k) is not None}

    def all_given(self) -> bool:
        return all(getattr(self, k) is not None for k in DERIVATIVE_NAMES)

    @model_validator(mode="after")
    def _steps(self):
        if not self.all_given():
            if any(s == 0.0 for s in self.velocity_steps) or any(s == 0.0 for s in self.alpha_steps_deg):
                raise ValueError("velocity_steps / alpha_steps_deg: a zero step is the trim point itself; give non-zero steps")
            if any(s == 0.0 for s in self.pitch_rate_steps):
                raise ValueError("pitch_rate_steps: a zero step is the trim point itself; give non-zero steps")
            if any(abs(s) >= 45.0 for s in self.alpha_steps_deg):
                raise ValueError("alpha_steps_deg: steps must be small perturbations (|step| < 45 deg)")
        if self.given_form == "dimensional" and any(
                v is not None for v in (self.mass_nondim, self.pitch_inertia_nondim, self.gravity_nondim)):
            raise ValueError("mass_nondim / pitch_inertia_nondim / gravity_nondim need given_form = 'nondimensional'")
        if self.given_form == "nondimensional" and not self.all_given():
            raise ValueError("given_form = 'nondimensional' needs all six of Xu, Xw, Zu, Zw, Mu, Mw")
        return self


class CGSweep(Section):
    """A sweep of the CG position (stability/sweep.py)."""

    start: float = Field(..., ge=-1e3, le=1e3, description="first CG position [m] (see measure)")
    stop: float = Field(..., ge=-1e3, le=1e3, description="last CG position [m]")
    count: int = Field(1000, ge=2, le=1_000_000, description="number of positions")
    axis: Literal["x", "z"] = Field("x", description="body axis along which the CG moves")
    measure: Literal["coordinate", "distance-behind-leading-edge", "chord-fraction-behind-leading-edge"] = Field(
        "coordinate", description="values are the CG coordinate on `axis` (body axes, from the wing-root leading edge), "
                                  "the distance l of the CG behind the wing-root leading edge (x = -l [m]), or l "
                                  "in mean aerodynamic chords c (x = -l c; the reference study's l = 0.05..0.3 read "
                                  "so; measured from the root's leading edge, not the mean chord's, which differ "
                                  "for a swept leading edge)")
    inertia: Literal["held", "parallel-axis"] = Field(
        "held", description="pitch inertia at each CG: held at the trim's (from [vehicle]), or Iy + m d^2 (parallel-axis "
        "theorem: a bound, not a model of moving ballast, whose own inertia change depends on where it sits; "
        "stability/sweep.py)")
    retrim: Literal["trim-device", "none", "dynamic-pressure"] = Field(
        "trim-device", description="how the vehicle is trimmed again at each CG (stability/sweep.py): by the trim's "
        "own device (a [tail] incidence among [trim] unknowns: a load that scales with the dynamic pressure, Mu less "
        "2 M0'/U for the moment M0' the shift leaves; else the tunable tail's constant moment, which changes no "
        "derivative), \"dynamic-pressure\" or \"none\" (the derivatives moved alone, the reference study's procedure)")

    @model_validator(mode="after")
    def _order(self):
        if self.start >= self.stop:
            raise ValueError("start must be below stop")
        if self.measure != "coordinate" and self.axis != "x":
            raise ValueError(f"measure = {self.measure!r} needs axis = 'x'")
        return self


class Stability(Section):
    """[stability]: the longitudinal eigen-analysis (stability/longitudinal.py)."""

    include_pitch_rate_derivatives: bool = Field(False, description="include Xq, Zq, Mq (zero in the reference study)")
    cg_sweep: Optional[CGSweep] = Field(None, description="CG sweep (root locus)")
