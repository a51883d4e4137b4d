"""Rigid-wing flapping UVLM runs of a case: the function other stages call.

``run_aero(case, velocity=, angle_of_attack=, cg=, pitch_rate=)`` flies the case's wing pair
with its prescribed kinematics until the run is periodic (or for the case's fixed cycle count)
and returns the last cycle: means in body axes about the CG, wind-axis lift and thrust,
and histories. It is a top-level, picklable function (``fsi.executor`` worker processes).

Frames: the solver runs in body axes (DESIGN.md §3), an inertial frame for steady
flight, with the air streaming at -U (cos alpha, 0, sin alpha). The lattice is placed at
[wing] root_position; a CG ([vehicle] cg, or ``cg``) is measured from the wing-root leading
edge (DESIGN.md §4), i.e. it lies at ``cg_point(case, cg)`` = (x_root + x, y, z_root + z):
x and z from the root, y from the symmetry plane (the two roots are mirror images). Loads are those of the
whole vehicle (both wings), plus the parasite drag of ``cfd.drag`` when [drag] enables it.

Pitch rate (the q-series of the stability derivatives, issue 6): with ``pitch_rate`` q
[rad/s] (positive nose up, DESIGN.md §3) the vehicle turns steadily about its CG r_cg
while the relative wind keeps the run's speed and incidence in body axes — the steady
pull-up of flight mechanics, which defines Xq, Zq, Mq at fixed alpha (Etkin & Reid,
Dynamics of Flight, 3rd ed., the q derivatives), computed as in the q-series of Sun &
Xiong (2005, J. Exp. Biol. 208, 447-459). Every wing point r moves relative to the air
with the added rigid-body velocity omega x (r - r_cg), omega = (0, q, 0) (exact,
``cfd.kinematics.body_pitch_state``). It is split at r_w, the mean trailing-edge point of
the undeflected right wing (on the symmetry plane: omega x r does not depend on y):

    omega x (r - r_cg) = omega x (r_w - r_cg)  +  omega x (r - r_w),

the uniform first part is a translation of the body, given to the solver as a change of
the freestream (V_inf - omega x (r_w - r_cg), the air relative to the trailing edge, as a
u- or w-perturbation is given), the second part is added to the vertex velocities. The air
velocity relative to every wing point, which sets the no-penetration condition, the
Kutta-Joukowski loads and the skin friction, is exactly V_inf - V_flap - omega x (r - r_cg);
the split only decides along which uniform stream the wake is convected. The body drag
acts at the [vehicle] CG, which moves with omega x (r_body - r_cg) when the rotation centre
``cg`` is another point (zero for the case's own CG). Approximations:

- the attitude is held at trim: the drift q T over a run of duration T is ignored (positions
  stay those of the trim attitude; only velocities carry the rotation), which is what
  holding alpha fixed while q varies means for a derivative;
- the solver's frame (body axes translating with r_w) is treated as inertial for the wake:
  the wake leaves the trailing edge along the relative wind there but is not bent into the
  arc of the rotating frame (its velocity error grows as q times the distance behind r_w).
  Because the CG enters only through the uniform part, runs about two CGs differ by a
  freestream change, so the q-derivatives move between CGs by the rigid-body rule of
  ``stability.sweep.transfer_derivatives`` to the accuracy of the u- and w-fits (with the
  whole rotation in the vertex velocities the wake would follow V_inf instead, and the
  rule would miss by 1-2 % in Zq, Mq and 11 % in Xq for the tiny test wing).

Every run is built from one :class:`AeroSetup` (the case translated once: lattice, flapping
law, solver options, parasite drag, time step, cycle policy) and flown by :func:`fly`, the
one cycle loop of the aero, trim, derivatives and fsi stages: each time step is made by an
``advance`` function (the rigid wing's here; the coupled wing's in ``fsi.fsi_runs``), its
loads recorded, and the cycles run until periodic by ``coupling.periodic`` (the one
periodicity test: the cycle means of X, Z and M).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from cfd.drag import body_drag_force, wing_friction_forces
from cfd.geometry import panel_area_vectors, panel_centroids
from cfd.kinematics import WingKinematics, body_pitch_state, freestream, mirror_state, rigid_state, wind_axes
from cfd.uvlm import StepResult, UVLMOptions, UVLMSolver
from cfd.vectors import cross
from coupling.periodic import LOAD_GROUPS, CycleScatter, PeriodicityTest, run_cycles

from .builders import tail_lattice, wing_kinematics, wing_lattice
from .plausibility import LESP_CORE_TRAVEL
from .errors import StageError

MIRROR = np.array([1.0, -1.0, 1.0])
SIGNALS = ("X", "Z", "M")
"""The monitored signals of the periodicity test (the body loads about the CG), in its order."""


@dataclass
class AeroRun:
    """Result of :func:`run_aero` (SI units; body axes; moments about the CG)."""

    mean: dict  # X, Y, Z [N], L, M, N [N m]: last-cycle means
    lift: float  # wind axes, normal to the flight path, up [N]
    thrust: float  # along the flight direction, forward [N]
    periodic: bool
    cycle_change: float
    cycles: int
    steps_per_cycle: int
    panels: int
    wake_panels: int
    t: np.ndarray  # (n,) last cycle [s]
    phase: np.ndarray  # (n,) in [0, 1)
    forces: np.ndarray  # (n, 3) [N]
    moments: np.ndarray  # (n, 3) [N m]
    delta_p: np.ndarray  # (n, nc, ns) right wing, pressure jump along the panel normal [Pa]
    flap_angle: np.ndarray  # (n,) [rad]
    velocity: float
    angle_of_attack: float
    cg: list
    pitch_rate: float = 0.0  # steady pitch rate about the CG, nose up [rad/s]
    parasite_mean: dict = field(default_factory=dict)  # X, Z of the parasite drag alone [N]
    all_t: np.ndarray = field(default_factory=lambda: np.zeros(0))  # every step [s]
    all_forces: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    all_moments: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    frames: list = field(default_factory=list)  # last cycle (t, [(vertices, delta_p, wake points, wake gamma)] of the
    # right wing, then the tail's right half), with frames=True
    scatter: Optional[CycleScatter] = None  # of the monitored X, Z, M over the last cycles, when not periodic
    # (n, ns) right wing, last cycle: each strip's leading-edge suction parameter (cfd.leading_edge; reported in
    # attached flow too) and the circulation its leading edge shed [m^2/s] (0 without leading-edge shedding)
    lesp: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    leading_edge_shed: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def leading_edge(self) -> dict:
        """The last cycle's leading-edge figures of the right wing's strips (a trial read them through the API; a
        tail's strips are not reported): the largest |LESP| of each strip, the share of the strip-steps that shed
        (all strips, and each strip's)."""
        if self.lesp.size == 0:
            return {}
        shedding = self.leading_edge_shed != 0.0
        return {"lesp_max_per_strip": np.abs(self.lesp).max(axis=0).tolist(),
                "shedding_share": float(shedding.mean()),
                "shedding_share_per_strip": shedding.mean(axis=0).tolist()}

    def unperiodic_message(self, aero) -> str:
        """The warning of a run that ended without being periodic (``aero``: the case's [aero]): the last change and
        what its last cycles show (coupling.periodic.CycleScatter)."""
        tolerance = aero.periodic_tolerance
        if np.isfinite(self.cycle_change):
            text = (f"not periodic after {self.cycles} cycles (cycle change {self.cycle_change:.3g}, tolerance "
                    f"{tolerance:g})")
        else:  # a single cycle: nothing to compare it with
            text = (f"periodicity unknown after {self.cycles} cycle{'s' if self.cycles != 1 else ''} (a cycle change "
                    f"needs two; tolerance {tolerance:g})")
        key = "aero.max_cycles" if aero.cycles is None else "aero.cycles"
        if self.scatter is not None:
            text += "; " + self.scatter.describe(tolerance, SIGNALS, key, free_wake=aero.wake == "free")
        else:  # coupling.periodic.cycle_scatter: a window of three cycles after the start-up
            text += (f"; too few cycles to tell a transient from a scatter (4 or more needed): raise {key} to see "
                     "which")
        return text

    def summary(self) -> dict:
        """The fixed summary keys of DESIGN.md §6 for aero and fsi (cycle_change None after a single cycle:
        there is no previous cycle to compare with)."""
        return {"mean": self.mean, "lift": self.lift, "thrust": self.thrust, "periodic": self.periodic,
                "cycle_change": self.cycle_change if np.isfinite(self.cycle_change) else None,
                "cycles": self.cycles, "steps_per_cycle": self.steps_per_cycle, "panels": self.panels,
                "wake_panels": self.wake_panels,
                "cycle_scatter": None if self.scatter is None else self.scatter.summary(SIGNALS)}


def cg_point(case, cg=None) -> np.ndarray:
    """Solver-frame position [m] of a CG given relative to the wing-root leading edge (module doc);
    ``cg`` defaults to [vehicle] cg."""
    root = np.asarray(case.wing.root_position, dtype=float)
    return np.array([root[0], 0.0, root[2]]) + np.asarray(case.vehicle.cg if cg is None else cg, dtype=float)


def uvlm_options(case, freestream_velocity, moment_reference) -> UVLMOptions:
    """The solver settings of [aero] (and [flight] air density) for a freestream and moment reference."""
    aero = case.aero
    max_rows = None if aero.wake_length_cycles is None else max(1, int(round(aero.wake_length_cycles * aero.steps_per_cycle)))
    return UVLMOptions(freestream=np.asarray(freestream_velocity, dtype=float), density=case.flight.air_density,
                       core_radius=aero.vortex_core_radius, wake=aero.wake, symmetry=aero.symmetry,
                       max_wake_rows=max_rows, moment_reference=np.asarray(moment_reference, dtype=float),
                       shed_fraction=aero.shed_fraction, far_field_theta=aero.far_field_theta,
                       suction_efficiency=aero.kept_suction, lesp_critical=aero.critical_lesp,
                       lesp_reconnection_chords=aero.reconnection_chords,
                       wake_clearance=aero.wake_clearance, **core_growth(case))


def core_growth(case) -> dict:
    """The solver's core-growth settings of [aero] vortex_core_growth (zero: the core stays fixed)."""
    aero = case.aero
    if aero.vortex_core_growth == "none":
        return {"core_viscosity": 0.0, "core_eddy_coefficient": 0.0}
    return {"core_viscosity": case.flight.kinematic_viscosity, "core_eddy_coefficient": aero.vortex_core_eddy_coefficient}


@dataclass
class AeroSetup:
    """A case's flapping flight translated once for the solver (module docstring); SI units, body axes.

    ``velocity``, ``angle_of_attack`` [rad] and ``pitch_rate`` [rad/s] are those of the relative wind
    at the CG; ``cg`` the given CG (from the wing-root leading edge), ``moment_reference`` its solver
    point; ``stream`` the air velocity relative to r_w, ``pitch_center`` r_w (module docstring).
    """

    lattice: np.ndarray
    kinematics: WingKinematics
    options: UVLMOptions
    steps_per_cycle: int
    dt: float
    velocity: float
    angle_of_attack: float
    pitch_rate: float
    cg: np.ndarray
    moment_reference: np.ndarray
    pitch_center: np.ndarray
    body_drag: np.ndarray
    body_drag_moment: np.ndarray
    friction_model: str  # [drag] wing_friction, or "none" without parasite drag
    kinematic_viscosity: float
    gamma_limit: float
    fixed_cycles: Optional[int]
    max_cycles: int
    periodic_tolerance: float
    tail: Optional[np.ndarray] = None  # right half of the horizontal tail, body axes (nc + 1, ns + 1, 3) [m]
    tail_velocity: Optional[np.ndarray] = None  # its vertex velocities (zero, or the q-series rotation) [m/s]
    tail_left: Optional[tuple] = None  # the left half's (vertices, velocities), for runs without symmetry
    tail_parasite: tuple = (np.zeros(3), np.zeros(3))  # skin friction force and moment of both tail halves [N, N m]
    _last_friction: Optional[tuple] = field(default=None, init=False, repr=False, compare=False)

    @classmethod
    def from_case(cls, case, velocity: Optional[float] = None, angle_of_attack: Optional[float] = None, cg=None,
                  pitch_rate: float = 0.0, lattice: Optional[np.ndarray] = None) -> "AeroSetup":
        """The setup of ``case`` at the given relative wind (default: [flight]) and CG (default [vehicle] cg);
        ``lattice`` (wing frame, (nc + 1, ns + 1, 3)) replaces the lattice of [wing]."""
        U = float(case.flight.velocity if velocity is None else velocity)
        alpha = float(case.flight.angle_of_attack if angle_of_attack is None else angle_of_attack)
        cg_given = np.asarray(case.vehicle.cg if cg is None else cg, dtype=float)
        cg_vec = cg_point(case, cg_given)  # the moment reference in the solver frame
        q = float(pitch_rate)
        if not np.isfinite(q):
            raise ValueError(f"pitch_rate must be finite, got {pitch_rate!r}")
        rho = case.flight.air_density
        wing = wing_lattice(case) if lattice is None else np.asarray(lattice, dtype=float)
        kin = wing_kinematics(case)
        n_step = case.aero.steps_per_cycle
        vinf = freestream(U, alpha)  # air relative to the CG
        # q-series: the uniform part of omega x (r - r_cg), taken at r_w, goes into the stream
        # the wake follows; the rest, omega x (r - r_w), into the vertex velocities (module doc).
        r_w = np.asarray(kin.root_position, dtype=float) + wing[-1].mean(axis=0)
        r_w[1] = 0.0
        v_w = body_pitch_state(r_w, np.zeros(3), cg_vec, 0.0, q)[1] if q != 0.0 else np.zeros(3)
        drag = case.drag
        # The body drag acts at the vehicle's own CG ([vehicle] cg), whatever the moment reference;
        # with a pitch rate about another point that body point moves with omega x (r_body - cg).
        r_body = cg_point(case)
        v_body = body_pitch_state(r_body, np.zeros(3), cg_vec, 0.0, q)[1] if q != 0.0 else np.zeros(3)
        body_drag = body_drag_force(vinf - v_body, rho, drag.body_drag_area) if drag.enabled else np.zeros(3)

        # Divergence guard: a bound circulation far above (speed scale x chord) means the free
        # wake passed through the lattice (core radius too small for the panel size).
        chord = float(np.max(np.linalg.norm(wing[0] - wing[-1], axis=-1)))
        span = float(np.max(np.abs(wing[..., 1])))
        # |omega x (r - r_cg)| <= |q| (|hinge - cg| + |x_a| + max |X_w - a|) for every wing point
        a_axis = np.array([kin.pitch_axis_x, 0.0, 0.0])
        pitch_arm = (float(np.linalg.norm(np.asarray(kin.root_position, dtype=float) - cg_vec)) + abs(kin.pitch_axis_x)
                     + float(np.max(np.linalg.norm(wing - a_axis, axis=-1))))
        speed_scale = (abs(U) + kin.flap.rate_bound() * span + kin.pitch.rate_bound() * chord
                       + abs(q) * pitch_arm + 1e-9)
        options = uvlm_options(case, vinf - v_w, cg_vec)
        friction_model = drag.wing_friction if drag.enabled else "none"
        tail = tail_lattice(case)
        tail_velocity, tail_left, tail_parasite = None, None, (np.zeros(3), np.zeros(3))
        if tail is not None:
            # fixed to the body: only the q-series' rotation moves it (omega x (r - r_w), as the wing's vertices)
            tail_velocity = (body_pitch_state(tail, np.zeros_like(tail), r_w, 0.0, q)[1] if q != 0.0
                             else np.zeros_like(tail))
            tail_left = mirror_state(tail, tail_velocity)
            if friction_model != "none":
                friction = wing_friction_forces(tail, tail_velocity, options.freestream, rho,
                                                case.flight.kinematic_viscosity, friction_model)
                tail_parasite = _mirrored_friction_loads(panel_centroids(tail), friction, cg_vec)
        return cls(
            lattice=wing, kinematics=kin, options=options, steps_per_cycle=n_step,
            dt=kin.period / n_step, velocity=U, angle_of_attack=alpha, pitch_rate=q, cg=cg_given,
            moment_reference=cg_vec, pitch_center=r_w, body_drag=body_drag,
            body_drag_moment=np.cross(r_body - cg_vec, body_drag),
            friction_model=friction_model, kinematic_viscosity=case.flight.kinematic_viscosity,
            gamma_limit=50.0 * speed_scale * chord, fixed_cycles=case.aero.cycles, max_cycles=case.aero.max_cycles,
            periodic_tolerance=case.aero.periodic_tolerance, tail=tail, tail_velocity=tail_velocity,
            tail_left=tail_left, tail_parasite=tail_parasite)

    @property
    def steps_max(self) -> int:
        return (self.fixed_cycles or self.max_cycles) * self.steps_per_cycle

    def solver(self) -> UVLMSolver:
        """A fresh UVLM solver of the wing pair (the right wing and its image, or both wings), then the tail's
        halves when there is a tail."""
        copies = 1 if self.options.symmetry else 2
        shapes = [self.lattice.shape] * copies + ([self.tail.shape] * copies if self.tail is not None else [])
        return UVLMSolver([(m - 1, n - 1) for m, n, _ in shapes], self.options)

    def wing_state(self, t: float, deflection: Optional[np.ndarray] = None, deflection_rate: Optional[np.ndarray] = None):
        """Body-axis positions and velocities of the right wing's lattice at t [m, m/s]; ``deflection`` and
        ``deflection_rate`` (wing frame, lattice shape) add an elastic deformation carried by the flapping."""
        points = self.lattice if deflection is None else self.lattice + deflection
        x, v = rigid_state(self.kinematics.pose(t), points, deflection_rate)
        if self.pitch_rate != 0.0:  # attitude held (angle 0): positions unchanged, v + omega x (x - r_w)
            x, v = body_pitch_state(x, v, self.pitch_center, 0.0, self.pitch_rate)
        return x, v

    def surfaces(self, x: np.ndarray, v: np.ndarray):
        """The solver's surface lists of a right-wing state: the right wing alone with symmetry, else both; then
        the tail's (fixed) halves in the same way."""
        tail = [] if self.tail is None else [(self.tail, self.tail_velocity)]
        if self.options.symmetry:
            halves = [(x, v)] + tail
        else:
            halves = [(x, v), mirror_state(x, v)] + ([tail[0], self.tail_left] if tail else [])
        return [a for a, _ in halves], [b for _, b in halves]

    def diverged(self, result: StepResult) -> bool:
        """Whether a step's solution is out of bounds: non-finite loads (of every surface), or a bound circulation
        of the wing far above the speed scale x chord (the tail's is not tested: its blow-up shows in the loads)."""
        return not np.all(np.isfinite(result.force)) or np.abs(result.gamma[0]).max() > self.gamma_limit

    def check(self, result: StepResult, t: float, step: int) -> None:
        """Refuse a diverged step (:meth:`diverged`): the free wake passed through the lattice."""
        if self.diverged(result):
            # a prescribed wake is no remedy with leading-edge shedding, which refuses one (fsi.case.aero)
            # nor in hover, where a prescribed wake would stay on the trailing edge (fsi.case refuses it)
            prescribed = ("" if self.options.lesp_critical is not None or self.velocity == 0.0
                          else " or set aero.wake = \"prescribed\"")
            # with leading-edge shedding in slow flight neither the step nor the core cures it (docs/fidelity.md)
            sheet = ("" if self.options.lesp_critical is None else
                     "; with leading_edge = 'lesp' a slow flight's sheet can run away whatever the step (docs/"
                     "fidelity.md, \"A wake that survives slow flight\": a 20 mm core ran finite, not periodic, on the "
                     "bird wing at 2 m/s)")
            raise StageError(
                f"the UVLM diverged at t = {t:.4g} s (step {step}): the free wake came too close to the "
                f"wing; {self.core_advice()}{prescribed}{sheet}")

    def core_advice(self) -> str:
        """What to do with the vortex core after a divergence: a quarter of a chordwise panel where it is smaller,
        half a panel where it is under that, else more steps per cycle (a trial was told "a quarter of a panel" with
        its core already there; half a panel made its run complete)."""
        core = self.options.core_radius
        panel = mean_chord(self.lattice) / (self.lattice.shape[0] - 1)
        travel = self.velocity * self.dt  # a step's flight
        if self.options.lesp_critical is not None and core < LESP_CORE_TRAVEL * travel:  # the sheet's need (README)
            return (f"increase aero.vortex_core_radius (now {core:g} m; with leading_edge = 'lesp' about a step's "
                    f"travel, {travel:.2g} m here)")
        if core < 0.25 * panel:
            return (f"increase aero.vortex_core_radius (now {core:g} m; a quarter of a chordwise panel is "
                    f"{0.25 * panel:.2g} m) or aero.steps_per_cycle")
        if core < 0.5 * panel:
            return (f"increase aero.vortex_core_radius (now {core:g} m, {core / panel:.2g} of a chordwise panel: try "
                    f"half a panel, {0.5 * panel:.2g} m) or aero.steps_per_cycle")
        return (f"aero.vortex_core_radius is already {core:g} m, {core / panel:.2g} of a chordwise panel: increase "
                "aero.steps_per_cycle (a shorter step)")

    def friction(self, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Skin friction per panel (nc, ns, 3) [N] of the right wing at a state (``cfd.drag``; zeros without
        friction). The last call's result is kept for the same arrays: a coupled step's accepted solve has
        computed the friction that loads the structure, and the recorder asks for it again."""
        last = self._last_friction
        if last is not None and last[0] is x and last[1] is v:
            return last[2]
        if self.friction_model == "none":
            friction = np.zeros((x.shape[0] - 1, x.shape[1] - 1, 3))
        else:
            friction = wing_friction_forces(x, v, self.options.freestream, self.options.density,
                                            self.kinematic_viscosity, self.friction_model)
        self._last_friction = (x, v, friction)
        return friction

    def parasite(self, x: np.ndarray, v: np.ndarray, centroids: np.ndarray):
        """Parasite drag of the whole vehicle at a right-wing state: (force (3,), moment (3,) about the CG,
        per-panel friction of the right wing (nc, ns, 3)) [N, N m] (``cfd.drag``)."""
        force = self.body_drag + self.tail_parasite[0]
        moment = self.body_drag_moment + self.tail_parasite[1]
        friction = self.friction(x, v)
        if self.friction_model != "none":
            wing_force, wing_moment = _mirrored_friction_loads(centroids, friction, self.moment_reference)
            force += wing_force
            moment += wing_moment
        return force, moment, friction


def _mirrored_friction_loads(centroids: np.ndarray, friction: np.ndarray, ref: np.ndarray):
    """(force (3,), moment (3,) about ref) of a right half's per-panel friction (nc, ns, 3) at its centroids and of
    its mirror image [N, N m]."""
    force = friction.sum(axis=(0, 1)) * (1.0 + MIRROR)
    moment = (cross(centroids - ref, friction).sum(axis=(0, 1))
              + cross(centroids.reshape(-1, 3) * MIRROR - ref, friction.reshape(-1, 3) * MIRROR).sum(axis=0))
    return force, moment


class Recorder:
    """The per-step history of a flight: loads (UVLM + parasite), pressure jumps, flap angle, frames."""

    def __init__(self, setup: AeroSetup, frames: bool = False):
        self.setup = setup
        self.keep_frames = frames
        self.t, self.forces, self.moments, self.parasite, self.delta_p, self.flap = [], [], [], [], [], []
        self.lesp, self.shed = [], []  # the right wing's strips: LESP, circulation shed at the leading edge
        self.frames: list = []
        self._cycle_frames: list = []

    def record(self, t: float, x: np.ndarray, v: np.ndarray, result: StepResult, solver: UVLMSolver):
        """Add one step; returns the whole vehicle's (force, moment, right-wing friction per panel)."""
        par_f, par_m, friction = self.setup.parasite(x, v, result.panel_centroids[0])
        force, moment = result.force + par_f, result.moment + par_m
        self.t.append(t)
        self.forces.append(force)
        self.moments.append(moment)
        self.parasite.append(par_f)
        self.delta_p.append(result.delta_p[0])
        self.lesp.append(result.lesp[0])
        self.shed.append(result.leading_edge_shed[0])
        self.flap.append(float(self.setup.kinematics.flap.evaluate(t)[0]))
        if self.keep_frames:
            wp, wg = solver.wake(0)
            surfaces = [(x, result.delta_p[0], wp, wg)]
            if self.setup.tail is not None:  # the tail's right half: the surface after the wing pair's
                k = 1 if self.setup.options.symmetry else 2
                surfaces.append((self.setup.tail, result.delta_p[k], *solver.wake(k)))
            self._cycle_frames.append((t, surfaces))
        return force, moment, friction

    def end_cycle(self, cycle: int) -> None:
        if self.keep_frames:
            self.frames, self._cycle_frames = self._cycle_frames, []

    def result(self, outcome, solver: UVLMSolver) -> AeroRun:
        """The AeroRun of the recorded steps: the last cycle and its means."""
        s = self.setup
        n_step = s.steps_per_cycle
        sl = slice(len(self.t) - n_step, len(self.t))
        forces = np.array(self.forces)[sl]
        moments = np.array(self.moments)[sl]
        fm, mm = forces.mean(axis=0), moments.mean(axis=0)
        thrust_dir, lift_dir = wind_axes(s.angle_of_attack)
        t_last = np.array(self.t)[sl]
        par = np.array(self.parasite)[sl].mean(axis=0)
        return AeroRun(
            mean={"X": float(fm[0]), "Y": float(fm[1]), "Z": float(fm[2]), "L": float(mm[0]), "M": float(mm[1]),
                  "N": float(mm[2])},
            lift=float(fm @ lift_dir), thrust=float(fm @ thrust_dir), periodic=outcome.periodic,
            cycle_change=outcome.change if np.isfinite(outcome.change) else float("nan"), cycles=outcome.cycles,
            steps_per_cycle=n_step, panels=solver.n_panels, wake_panels=solver.n_wake_panels, t=t_last,
            # from the step index: t / T mod 1 read 0.9999999999999996 for a cycle's first step at t = 0.3 s (a
            # user's trial: the plots then drew that cycle from 0.025 to 1)
            phase=np.mod(np.rint(t_last / s.dt).astype(int), n_step) / n_step, forces=forces, moments=moments,
            delta_p=np.array(self.delta_p)[sl], lesp=np.array(self.lesp)[sl], leading_edge_shed=np.array(self.shed)[sl],
            flap_angle=np.array(self.flap)[sl], velocity=s.velocity,
            angle_of_attack=s.angle_of_attack, cg=[float(c) for c in s.cg], pitch_rate=s.pitch_rate,
            parasite_mean={"X": float(par[0]), "Z": float(par[2])}, all_t=np.array(self.t),
            all_forces=np.array(self.forces), all_moments=np.array(self.moments), frames=self.frames,
            scatter=outcome.scatter)


Advance = Callable[[int, float], tuple]
"""advance(step, t) -> (x, v, StepResult): makes time step ``step`` (at t) and returns the right
wing's body-axis vertex state and the solver's result."""


def fly(setup: AeroSetup, solver: UVLMSolver, advance: Advance, progress: Optional[Callable[[int, int], None]] = None,
        frames: bool = False) -> AeroRun:
    """Run whole cycles of ``advance`` until periodic (or the case's fixed count) and return the last cycle.

    ``progress(steps_done, steps_max)`` after every step.
    """
    rec = Recorder(setup, frames)
    steps_max = setup.steps_max

    def step(k):
        t = k * setup.dt
        x, v, result = advance(k, t)
        setup.check(result, t, k)
        force, moment, _ = rec.record(t, x, v, result, solver)
        if progress is not None:
            progress(k + 1, steps_max)
        return force[0], force[2], moment[1]

    test = load_periodicity(setup)
    outcome = run_cycles(step, setup.steps_per_cycle, setup.max_cycles, test, setup.fixed_cycles, rec.end_cycle)
    return rec.result(outcome, solver)


def load_periodicity(setup: AeroSetup) -> PeriodicityTest:
    """The periodicity test of a run's body loads (X, Z, M): the forces' and the moment's groups, the moment's scale
    not below a tenth of the mean force's at the wing's mean chord (coupling.periodic)."""
    return PeriodicityTest(setup.periodic_tolerance, groups=LOAD_GROUPS, moment_lever=mean_chord(setup.lattice))


def mean_chord(lattice: np.ndarray) -> float:
    """The mean chord [m] of a wing lattice (nc + 1, ns + 1, 3): its area over its span, the lattice's extent in y
    (S / b: a swept leading edge's length would read it short); 0 for a lattice of no span."""
    span = float(np.ptp(lattice[..., 1]))
    return float(np.linalg.norm(panel_area_vectors(lattice), axis=-1).sum() / span) if span > 0.0 else 0.0


def rigid_advance(setup: AeroSetup, solver: UVLMSolver) -> Advance:
    """The time step of the rigid flapping wing: the lattice moved by the flapping law, one UVLM step."""

    def advance(k: int, t: float):
        x, v = setup.wing_state(t)
        return x, v, solver.step(*setup.surfaces(x, v), setup.dt)

    return advance


def run_aero(case, *, velocity: Optional[float] = None, angle_of_attack: Optional[float] = None,
             cg=None, progress: Optional[Callable[[int, int], None]] = None, frames: bool = False,
             wing_vertices: Optional[np.ndarray] = None, pitch_rate: float = 0.0) -> AeroRun:
    """Run the rigid flapping wing pair of ``case`` (see the module docstring).

    velocity [m/s], angle_of_attack [rad] and cg (body-axis vector [m]) replace the case's
    values when given. ``pitch_rate`` q [rad/s, nose up] turns the vehicle steadily about
    that CG at the held attitude (module docstring; 0: steady, non-rotating flight).
    ``AeroRun.velocity`` and ``angle_of_attack`` stay those of the relative wind at the CG.
    ``progress(steps_done, steps_max)`` is called after every step.
    ``wing_vertices`` replaces the lattice of [wing] (wing frame, (nc+1, ns+1, 3)).
    """
    setup = AeroSetup.from_case(case, velocity=velocity, angle_of_attack=angle_of_attack, cg=cg,
                                pitch_rate=pitch_rate, lattice=wing_vertices)
    solver = setup.solver()
    return fly(setup, solver, rigid_advance(setup, solver), progress=progress, frames=frames)
