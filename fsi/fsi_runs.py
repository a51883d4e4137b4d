"""Coupled fluid-structure runs of a case's flexible wing: the function the fsi, trim and derivatives stages call.

``run_fsi(case, skeleton, ...)`` builds, from the same ``AeroSetup`` as the rigid runs
(``fsi.aero_runs``), the two solvers and the coupling of [coupling]:

- the fluid: the UVLM of the wing pair whose right-wing lattice deflects
  (``coupling.fluid.FlappingWing``), with the parasite drag of ``cfd.drag`` (the skin
  friction also loads the structure, lumped at the lattice vertices);
- the structure: the Timoshenko-beam skeleton of [structure] (``fsi.builders``) in the
  flapping wing frame, moved by the same pose as the lattice (``structure.frame.PrescribedFrame``
  of ``WingKinematics.pose``), with the inertial loads of that motion, gravity (body axes
  at the body's pitch attitude theta: g (-sin theta, 0, cos theta); theta = alpha in level flight,
  the trim's alpha in the derivatives' w-series, which hold the attitude) and Rayleigh
  damping of ratio [structure] damping on the first two natural modes; Newmark average
  acceleration (``coupling.beam.BeamStructure``);
- the transfer: RBF of [coupling] rbf_kernel / rbf_radius, or the beam spline of a single chain of rods
  (``mapping``), carrying the nodal rotations (``coupling.transfer``), built once;
- the scheme: ``loose`` and ``strong`` march in time through the one cycle loop ``fly``
  until the loads are periodic; ``periodic`` iterates whole cycles (``coupling.periodic``).

The structure starts at rest in its frame with the frame loads only: the impulsive start's
added-mass spike of the first step (dGamma/dt = Gamma/dt at t = 0, an artefact of starting
the flow from rest) is not applied to it. A steady pitch rate q (the q-series) enters the
aerodynamics as in the rigid runs, and the skeleton's frame as the steady pull-up it is: the body
turns at q about the CG, which flies at the run's speed and accelerates by q x V (for q = 1 rad/s
at 10 m/s about g), with the Coriolis and centrifugal terms of the turn on the flapping wing
(``PrescribedFrame``'s body_rate; gravity at the held attitude, as the aerodynamics hold it).
Before 2026-12-24 that inertial part was left out (a review found it).

A strong coupling's iteration that fails (not a run whose accepted steps grew without bound) with its skeleton
turned beyond the linear beam's small rotations (SMALL_ROTATION_DEG) says so in its message, with the deformed
lattice's sharpest crease between neighbouring panels (cfd.geometry.sharpest_crease): there the geometry, not
the iteration, may be what gives way. Measured on cases/dove-flexible.toml refined to 12 x 24 panels at 11 m/s
(2026-12-25): the sharpest crease grew from 37 to 89 degrees over steps 15-25 and the failing step's iterates
folded it over (142 degrees); 80 steps per cycle failed at the same phase of the cycle, and Aitken's
acceleration failed there too.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from cfd.geometry import sharpest_crease
from cfd.kinematics import freestream
from coupling.acceleration import make_acceleration
from coupling.beam import BeamStructure
from coupling.fluid import FlappingWing
from coupling.interfaces import CouplingError, IterationLog
from coupling.periodic import CycleOutcome, periodic_scheme
from coupling.schemes import CoupledMarch
from structure.energy import periodic_work_balance
from structure.frame import PrescribedFrame
from structure.modal import solve_modes
from structure.model import (REPEATED_FREQUENCY_GAP, BeamModel, rayleigh_coefficients, rayleigh_damping,
                             rayleigh_ratios, rayleigh_repeated)
from structure.newmark import Newmark

from .aero_runs import AeroRun, AeroSetup, Recorder, fly, load_periodicity
from .builders import build_beam_model, build_transfer
from .errors import StageError, UserError


SMALL_ROTATION_DEG = 15.0
"""The end of the linear beam's small-rotation range [deg]: the beam and the transfer rotate by theta x d, which at 15
degrees puts a point 1 - cos = 3.4 % of its arm off its circle and makes the turn 1.1 % larger than the sine. Beyond
it the fsi stage warns (its summary's ``max_rotation_deg``) and a failed run says so (module docstring)."""


@dataclass
class FsiRun(AeroRun):
    """Result of :func:`run_fsi`: the AeroRun of the flexible wing plus the coupling and the deformation.

    Nodal arrays are of the right wing's skeleton over the last cycle, wing frame: displacements and
    rotations (n_t, nodes, 6) [m, rad], their rates, and the nodal loads the structure received from the
    fluid [N, N m]. tip_deflection: flapwise deflection of the tip node, positive up (-u_z) [m];
    tip_twist: its rotation about the wing-frame y axis, nose up positive [rad]. coupling_iterations: the fluid
    solves of the whole run (every step's sub-iterations, the start's one solve included). A strong step's recorded
    state is the structure's step x~ under the loads of the last fluid solve, which were computed at the iterate x
    (|x~ - x| <= tolerance |x~| at convergence: coupling.schemes).
    """

    scheme: str = ""
    coupling_iterations: int = 0
    iterations: IterationLog = field(default_factory=lambda: IterationLog("step"))
    nodes: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    elements: np.ndarray = field(default_factory=lambda: np.zeros((0, 2), int))
    tip_node: int = -1
    nodal_displacement: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 6)))
    nodal_velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 6)))
    nodal_loads: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 6)))
    tip_deflection: np.ndarray = field(default_factory=lambda: np.zeros(0))
    tip_twist: np.ndarray = field(default_factory=lambda: np.zeros(0))
    lattice_deflection: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 0, 3)))  # (n_t, nc+1, ns+1, 3)
    damping: tuple = (0.0, 0.0)  # Rayleigh a, b [1/s, s]
    model: Optional[BeamModel] = None
    # the last cycle's work balance [J per cycle] (structure.energy.periodic_work_balance): the aerodynamic loads'
    # work on the elastic motion, the flapping frame's, the damping's dissipation, and their imbalance
    energy: dict = field(default_factory=dict)

    @property
    def tip_deflection_amplitude(self) -> float:
        """Half the peak-to-peak flapwise tip deflection over the last cycle [m]."""
        return 0.5 * float(np.ptp(self.tip_deflection)) if self.tip_deflection.size else 0.0


def tip_node(model: BeamModel) -> int:
    """The skeleton node farthest outboard (largest y; the most forward of those): the wing tip."""
    y = model.nodes[:, 1]
    candidates = np.flatnonzero(y >= y.max() - 1e-9 * max(abs(y.max()), 1.0))
    return int(candidates[np.argmax(model.nodes[candidates, 0])])


def _damping_modes_fit(model: BeamModel, modes: tuple[int, int]) -> None:
    """Refuse damping_modes beyond what the skeleton has (the eigen-solver finds fewer modes than its degrees of
    freedom: a review's [1, 100] on 18 of them ended in an IndexError)."""
    largest = model.K_free.shape[0] - 1
    if max(modes) > largest:
        raise UserError(f"structure.damping_modes = {list(modes)}: the skeleton's {largest + 1} free degrees of "
                        f"freedom give modes 1 to {largest}; give modes among them (more rod elements give more)")


def rayleigh_of(model: BeamModel, ratio: float, modes: tuple[int, int] = (1, 2)) -> tuple[float, float]:
    """Rayleigh coefficients (a, b) of the damping ratio at the natural modes ``modes`` (1-based, [structure]
    damping_modes; 0, 0 without damping)."""
    if ratio <= 0.0:
        return 0.0, 0.0
    _damping_modes_fit(model, modes)
    omega = solve_modes(model.K_free, model.M_free, max(modes)).omega
    return rayleigh_coefficients(ratio, omega[modes[0] - 1], omega[modes[1] - 1])


def rayleigh_warning(model: BeamModel, structure, omega: Optional[np.ndarray] = None) -> Optional[str]:
    """The warning for Rayleigh damping set at two modes of one frequency ([structure] damping_modes: a round spar's
    two bending planes), naming the mode it damps most and the next distinct frequency's mode; None otherwise.
    ``omega``: the model's lowest natural frequencies [rad/s] where the caller has solved for them (the modes stage),
    used when they reach six modes beyond the pair."""
    ratio, pair = structure.damping, tuple(structure.damping_modes)
    if ratio <= 0.0:
        return None
    _damping_modes_fit(model, pair)
    count = min(max(pair) + 6, model.K_free.shape[0] - 1)
    if omega is None or len(omega) < count:
        omega = solve_modes(model.K_free, model.M_free, count).omega
    omega = omega[:count]  # the modes the message names ("mode 10 of the first 8": a trial, the modes stage's 12)
    fitted = omega[[pair[0] - 1, pair[1] - 1]]
    if not rayleigh_repeated(*fitted):
        return None
    ratios = rayleigh_ratios(*rayleigh_coefficients(ratio, *fitted), omega)
    worst = int(np.argmax(ratios))
    beyond = np.nonzero(omega > (1.0 + REPEATED_FREQUENCY_GAP) * fitted.max())[0]
    hint = (f"; structure.damping_modes = [{pair[0]}, {int(beyond[0]) + 1}] sets it at the next distinct frequency"
            if beyond.size else "")
    return (f"Rayleigh damping is set at modes {pair[0]} and {pair[1]}, which share a frequency "
            f"({fitted[0] / (2 * np.pi):.4g} and {fitted[1] / (2 * np.pi):.4g} Hz): it damps the higher modes far "
            f"more than structure.damping = {ratio:g} (mode {worst + 1} of the first {count}: {ratios[worst]:.3g})"
            + hint)


def _friction_vertex_loads(friction: np.ndarray) -> np.ndarray:
    """Per-panel forces at the centroids (nc, ns, 3) lumped at the vertices, a quarter to each corner (the
    centroid is their mean: force and moment kept)."""
    nc, ns = friction.shape[:2]
    out = np.zeros((nc + 1, ns + 1, 3))
    quarter = 0.25 * friction
    for di in (0, 1):
        for dj in (0, 1):
            out[di:di + nc, dj:dj + ns] += quarter
    return out


class CouplingFailed(StageError):
    """A coupled run that failed (diverged, or did not converge); ``iterations`` holds the log up to and
    with the failing window."""

    def __init__(self, message: str, iterations: Optional[IterationLog] = None):
        super().__init__(message)
        self.iterations = iterations if iterations is not None else IterationLog("step")

    def __reduce__(self):  # picklable with its log: parallel trim and derivatives runs report it
        return type(self), (str(self), self.iterations)


def run_fsi(case, skeleton: dict, *, velocity: Optional[float] = None, angle_of_attack: Optional[float] = None,
            cg=None, pitch_rate: float = 0.0, lattice: Optional[np.ndarray] = None,
            progress: Optional[Callable[[int, int], None]] = None, frames: bool = False,
            model: Optional[BeamModel] = None, monitor: Optional[Callable[[IterationLog], None]] = None,
            attitude: Optional[float] = None) -> FsiRun:
    """Fly the flexible wing pair of ``case`` coupled with its skeleton until periodic (module docstring).

    Arguments as ``fsi.aero_runs.run_aero``; ``skeleton``: the arrays of geometry/skeleton.npz;
    ``model`` replaces the beam model built from [structure] and the skeleton (tests); ``monitor(log)`` is
    called after every coupling window (step or cycle); ``attitude`` [rad]: the body's pitch attitude, the direction
    of gravity (default: the angle of attack, level flight). A coupling that fails raises CouplingFailed (a
    StageError) naming the step or cycle, the iteration and the residual, with the iteration log.
    """
    setup = AeroSetup.from_case(case, velocity=velocity, angle_of_attack=angle_of_attack, cg=cg,
                                pitch_rate=pitch_rate, lattice=lattice)
    model = model if model is not None else build_beam_model(case, skeleton)
    cfg = case.coupling
    a_r, b_r = rayleigh_of(model, case.structure.damping, tuple(case.structure.damping_modes))
    damping = rayleigh_damping(model, a_r, b_r) if (a_r or b_r) else None
    g = case.flight.gravity
    theta = setup.angle_of_attack if attitude is None else float(attitude)
    frame = skeleton_frame(setup, g, theta)
    # the flapping frame repeats every cycle: its step matrices are made in the first and reused
    integrator = Newmark.for_model(model, setup.dt, damping=damping, motion=frame, period_steps=setup.steps_per_cycle)
    transfer = build_transfer(case, model, setup.lattice)
    solver = setup.solver()

    def extra(x, v, result):  # the skin friction loads the structure too
        return _friction_vertex_loads(setup.friction(x, v))

    fluid = FlappingWing(solver, setup.lattice, setup.dt, lambda t: setup.kinematics.pose(t).rotation,
                         setup.wing_state, setup.surfaces, None if setup.friction_model == "none" else extra)
    # the strong scheme's steps take the air's apparent mass (coupling.beam): the loose and periodic ones give no iterate
    added = fluid.apparent_mass() if cfg.scheme == "strong" and cfg.added_mass == "apparent" else None
    structure = BeamStructure(integrator, transfer, added_mass=added)
    tip = tip_node(model)
    history = StructureHistory(structure, setup.lattice.shape, setup.steps_per_cycle)

    acceleration = make_acceleration(cfg.acceleration, cfg.relaxation)
    log = _MonitoredLog("cycle" if cfg.scheme == "periodic" else "step", monitor)
    run = _run_periodic if cfg.scheme == "periodic" else _run_marching
    try:
        result = run(setup, solver, fluid, structure, acceleration, cfg, log, progress, frames, history)
    except (CouplingError, StageError) as error:
        raise CouplingFailed(str(error) + failure_note(error, cfg.scheme, setup.lattice, history, model), log) from None
    u, v, f, lattice_x = history.last_cycle()
    energy = periodic_work_balance(model, integrator.frame_ops, frame, result.t, u, v, f, damping)
    return FsiRun(
        **vars(result), scheme=cfg.scheme, coupling_iterations=log.total, iterations=log, nodes=model.nodes,
        elements=model.elements, tip_node=tip, nodal_displacement=u, nodal_velocity=v, nodal_loads=f,
        tip_deflection=-u[:, tip, 2], tip_twist=u[:, tip, 4], lattice_deflection=lattice_x, damping=(a_r, b_r),
        model=model, energy=energy)


def largest_rotation(u: np.ndarray, nodes: np.ndarray, elements: np.ndarray) -> tuple[float, int, float]:
    """(the largest elastic rotation [deg] of any node over the steps of nodal displacements ``u`` (steps, nodes,
    6), that node, the largest part of that node's rotation about the axis of its first element [deg], i.e. the
    rod's torsion): the rotation vector's length (rx, ry, rz relative to the wing frame)."""
    theta = np.asarray(u, dtype=float)[:, :, 3:]  # (steps, nodes, 3) [rad]
    rotation = np.linalg.norm(theta, axis=-1)
    _, node = np.unravel_index(int(np.argmax(rotation)), rotation.shape)
    a, b = next(e for e in np.asarray(elements) if node in e)
    axis = nodes[b] - nodes[a]
    torsion = np.abs(theta[:, node] @ (axis / np.linalg.norm(axis))).max()
    return float(np.degrees(rotation.max())), int(node), float(np.degrees(torsion))


def largest_crease(lattice: np.ndarray, deflections) -> tuple[float, tuple[int, int]]:
    """The sharpest crease between neighbouring panels (cfd.geometry.sharpest_crease) of the lattice (wing frame)
    deflected by any of ``deflections`` (steps, nc + 1, ns + 1, 3) [m], and its panel; the undeformed lattice's
    own creases (a cambered surface's) are part of it."""
    return max(sharpest_crease(lattice + x) for x in deflections)


def failure_note(error: Exception, scheme: str, lattice: np.ndarray, history: "StructureHistory", model) -> str:
    """What a failed coupled run's message adds (module docstring): how far beyond the linear beam's rotations the
    skeleton ``model`` had gone over the last accepted steps that ``history`` keeps (a cycle at most), and the
    sharpest crease of their deformed ``lattice``. Nothing for a run that grew without bound (_Runaway), for the
    loose scheme (its failure is the explicit scheme's runaway), for the periodic scheme (which keeps no steps
    until it ends), within SMALL_ROTATION_DEG, or beyond a full turn (a state that ran away; a failing step's own
    iterates may be anything)."""
    if type(error) is not CouplingError or scheme == "loose" or not history.entries:
        return ""
    u = np.array([entry[0] for entry in history.entries])
    if not np.all(np.isfinite(u)):
        return ""
    turned, node, _ = largest_rotation(u, model.nodes, model.elements)
    if not SMALL_ROTATION_DEG < turned <= 360.0:
        return ""
    crease, (i, j) = largest_crease(lattice, [entry[3] for entry in history.entries])
    return (f". Over the last {len(history.entries)} accepted steps the skeleton had turned by up to {turned:.3g} deg "
            f"(node {node}), beyond the linear beam's small-rotation range (about {SMALL_ROTATION_DEG:g} deg), and "
            f"its deformed lattice had neighbouring panels up to {crease:.3g} deg apart (panel {i}, {j} from the "
            "leading edge and the root); where that geometry is what fails, the remedies above do not help: "
            "stiffen the rods ([structure] rods: their sections)")


def skeleton_frame(setup: AeroSetup, g: float, attitude: float) -> PrescribedFrame:
    """The skeleton's moving frame (module docstring): the flapping pose of ``setup``, gravity g [m/s^2] at the body's
    pitch ``attitude`` [rad], and with the setup's pitch rate the steady pull-up (the body turning about the CG, the
    moment reference, which flies at minus the freestream)."""
    gravity = (-g * np.sin(attitude), 0.0, g * np.cos(attitude))
    if setup.pitch_rate == 0.0:
        return PrescribedFrame(setup.kinematics.pose, gravity=gravity)
    return PrescribedFrame(setup.kinematics.pose, gravity=gravity, body_rate=(0.0, setup.pitch_rate, 0.0),
                           rate_center=tuple(setup.moment_reference),
                           center_velocity=tuple(-freestream(setup.velocity, setup.angle_of_attack)))


class _MonitoredLog(IterationLog):
    """An IterationLog that tells ``monitor`` of every window it records."""

    def __init__(self, kind: str, monitor=None):
        super().__init__(kind)
        self._monitor = monitor

    def add(self, *args, **kwargs) -> None:
        super().add(*args, **kwargs)
        if self._monitor is not None:
            self._monitor(self)


class StructureHistory:
    """The structure's state after each step of the last ``steps`` (a cycle): nodal displacements, velocities, the
    nodal loads it received, and the lattice deflection."""

    def __init__(self, structure: BeamStructure, lattice_shape, steps: int):
        self.structure = structure
        self.shape = lattice_shape
        self.entries: deque = deque(maxlen=steps)

    def keep(self) -> None:
        u, v, _ = self.structure.nodal
        x = self.structure.transfer.displacements(u).reshape(self.shape)
        self.entries.append((u, v, self.structure.last_loads.copy(), x))

    def roll(self, shift: int) -> None:
        """Reorder the kept steps by ``shift`` (deque.rotate): entry k moves to k + shift."""
        self.entries.rotate(shift)

    def last_cycle(self):
        """(u, v, loads, lattice deflection) of the kept steps, each (steps, ...)."""
        return tuple(np.array(column) for column in zip(*self.entries))


class _Runaway(CouplingError):
    """A coupled run whose accepted steps grew without bound (_refuse_divergence)."""


def _refuse_divergence(setup, cfg, structure, result, step: int, t: float) -> None:
    """A step whose circulation or wing motion is out of bounds (AeroSetup.diverged, non-finite nodes) ends
    the run: a wake vortex passed through the deflected wing, or the coupled motion grew without bound."""
    if not setup.diverged(result) and np.all(np.isfinite(structure.nodal[0])):
        return
    periodic = ('use coupling.scheme = "strong"' + ("" if cfg.acceleration == "iqn-ils" else
                                                       ', or acceleration = "iqn-ils"'))
    remedy = {"loose": 'use coupling.scheme = "strong" (the fluid\'s added mass is too large for the explicit scheme)',
              "periodic": periodic}.get(
        cfg.scheme, setup.core_advice())
    n = setup.steps_per_cycle  # the periodic scheme's steps run on over its cycle iterations: say which one
    where = (f"cycle iteration {step // n + 1}, step {step % n} of its cycle" if cfg.scheme == "periodic"
             else f"step {step}")
    raise _Runaway(f"the {cfg.scheme} coupling diverged at {where} (t = {t:.4g} s): the circulation or the "
                   f"wing's motion grew without bound (a wake vortex passing through the deflected wing, or an "
                   f"unstable coupling); {remedy}")


def _run_marching(setup, solver, fluid, structure, acceleration, cfg, log, progress, frames, history) -> AeroRun:
    """loose / strong: time steps through the one cycle loop until the loads are periodic."""
    march = CoupledMarch(fluid, structure, cfg.scheme, acceleration, cfg.tolerance, cfg.max_iterations, log)

    def advance(k: int, t: float):
        march.step(k)  # step 0: the impulsive start on the undeformed wing, the structure at rest in its frame
        history.keep()
        _, xb, vb, result = fluid.last
        _refuse_divergence(setup, cfg, structure, result, k, t)
        return xb, vb, result

    return fly(setup, solver, advance, progress=progress, frames=frames)


def _run_periodic(setup, solver, fluid, structure, acceleration, cfg, log, progress, frames, history) -> AeroRun:
    """periodic: whole-cycle iterations (coupling.periodic.periodic_scheme), the loads recorded as in fly."""
    rec = Recorder(setup, frames)
    n = setup.steps_per_cycle
    steps_max = cfg.max_iterations * n

    def on_step(step: int, loads: np.ndarray):
        t, xb, vb, result = fluid.last
        _refuse_divergence(setup, cfg, structure, result, step, t)
        force, moment, _ = rec.record(t, xb, vb, result, solver)
        if (step + 1) % n == 0:
            rec.end_cycle(step // n)
        if progress is not None:
            progress(step + 1, steps_max)
        return force[0], force[2], moment[1]

    outcome = periodic_scheme(fluid, structure, n, acceleration, cfg.tolerance, cfg.max_iterations, on_step,
                              load_periodicity(setup),
                              period=setup.kinematics.period, log=log)
    # The last cycle's structural response: periodic under the last loads, so one more cycle from its present
    # state (phase 0) repeats it; kept at phases 1..n-1, 0, rolled by one to phase order like the loads.
    for j in range(1, n + 1):
        structure.advance(outcome.loads[j % n])
        history.keep()
    history.roll(1)  # entry k goes to k + 1: the phase-0 state, kept last, comes first
    return rec.result(CycleOutcome(outcome.cycles, outcome.load_change, True), solver)
