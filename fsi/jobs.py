"""Jobs: the units of work the executor runs, as typed, picklable descriptions.

A :class:`FlightJob` is one cycle-averaged evaluation of a case at a flight point
(relative wind U, alpha, and an optional steady pitch rate q): the rigid flapping wing
(``fsi.aero_runs``) or, with ``structure.model = "beam"``, the coupled flexible wing
(``fsi.fsi_runs``). It carries the geometry stage's lattice (and skeleton), so every
stage flies exactly the geometry its hash covers. :func:`mean_forces` is the job function
(top level: it pickles for process and Dask executors). :meth:`FlightJob.fingerprint` is what
its result depends on, the key of the job store (fsi.jobstore).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from typing import Optional

import numpy as np

RUN_SECTIONS = ("flight.air_density", "flight.gravity", "flight.kinematic_viscosity", "vehicle.cg", "wing", "tail",
                "kinematics", "aero", "drag", "structure.model")
"""What a run reads of its case (fsi.aero_runs, fsi.builders): the air, the moment reference, the wing and tail, their
motion and the solver's options. Not the flight point (a job's own velocity and angle of attack), nor the vehicle's
mass and inertia, nor the fits and searches of the stages that fly the runs ([trim], [derivatives]): a job flown for a
changed r2_min or trim tolerance is taken from the job store."""
FLEXIBLE_SECTIONS = ("structure.rods", "structure.skin_areal_density", "structure.skin_mass", "structure.damping",
                     "structure.damping_modes", "structure.lumped_masses", "coupling")
"""What a coupled run reads besides (fsi.fsi_runs builds the structure and the coupling from it): not
structure.modes, the modes stage's count, which a coupled run never uses."""


@dataclass(frozen=True, eq=False)
class FlightJob:
    """One run of ``case`` at a flight point.

    velocity [m/s] and angle_of_attack [rad]: the relative wind at the CG; pitch_rate [rad/s,
    nose up]: a steady rotation about the CG at the held attitude (the q-series, ``fsi.aero_runs``);
    lattice: the right wing's lattice (wing frame, (nc + 1, ns + 1, 3)), default the one of [wing];
    skeleton: the arrays of geometry/skeleton.npz (needed with structure.model = "beam"); attitude [rad]: the body's
    pitch attitude, which sets the direction of gravity on a flexible wing (None: the angle of attack, level flight;
    the derivatives' w-series holds the trim attitude while the angle of attack changes). A rigid run does not depend
    on it (no gravity in the aerodynamics): it is then not part of the job.
    """

    case: object
    velocity: float
    angle_of_attack: float
    pitch_rate: float = 0.0
    lattice: Optional[np.ndarray] = None
    skeleton: Optional[dict] = None
    attitude: Optional[float] = None

    def __post_init__(self):
        if self.attitude is not None and not self.flexible:
            object.__setattr__(self, "attitude", None)
        for name in ("velocity", "angle_of_attack", "pitch_rate") + (() if self.attitude is None else ("attitude",)):
            value = float(getattr(self, name))
            if not np.isfinite(value):
                raise ValueError(f"FlightJob.{name} must be finite, got {value!r}")
            object.__setattr__(self, name, value)
        if self.flexible and self.skeleton is None:
            raise ValueError("a flexible-wing job (structure.model = 'beam') needs the geometry stage's skeleton")

    @property
    def flexible(self) -> bool:
        return self.case.structure.model == "beam"

    def fingerprint(self) -> dict:
        """What the job's result depends on, JSON-able: the case keys a run reads (RUN_SECTIONS, and
        FLEXIBLE_SECTIONS for a coupled run, with the digests of the files they name), the flight point's exact values and the digests of the lattice and skeleton arrays."""
        from .case import sections_hash

        sections = RUN_SECTIONS + (FLEXIBLE_SECTIONS if self.flexible else ())
        out = {"case": sections_hash(self.case, sections, outputs=False), "velocity": self.velocity.hex(),
               "angle_of_attack": self.angle_of_attack.hex(), "pitch_rate": self.pitch_rate.hex(),
               "lattice": _array_digest(self.lattice),
               "skeleton": None if self.skeleton is None else {k: _array_digest(v) for k, v in sorted(self.skeleton.items())}}
        if self.attitude is not None:
            out["attitude"] = self.attitude.hex()
        return out

    def label(self) -> str:
        return (f"U = {self.velocity:.6g} m/s, alpha = {np.degrees(self.angle_of_attack):.6g} deg"
                + (f", q = {self.pitch_rate:.6g} rad/s" if self.pitch_rate else ""))


def _array_digest(array) -> Optional[str]:
    """SHA-256 of an array's dtype, shape and bytes (None for None)."""
    if array is None:
        return None
    array = np.ascontiguousarray(array)
    return hashlib.sha256(f"{array.dtype.str}{array.shape}".encode() + array.tobytes()).hexdigest()


def run_job(job: FlightJob, progress=None):
    """The run of a job: an ``AeroRun`` (rigid) or an ``FsiRun`` (flexible), with the last cycle's histories."""
    if job.flexible:
        from .fsi_runs import CouplingFailed, run_fsi

        try:
            return run_fsi(job.case, job.skeleton, velocity=job.velocity, angle_of_attack=job.angle_of_attack,
                           pitch_rate=job.pitch_rate, lattice=job.lattice, progress=progress, attitude=job.attitude)
        except CouplingFailed as error:  # which of a stage's many runs failed
            raise CouplingFailed(f"the coupled run at {job.label()}: {error}", error.iterations) from None
    from .aero_runs import run_aero

    return run_aero(job.case, velocity=job.velocity, angle_of_attack=job.angle_of_attack, pitch_rate=job.pitch_rate,
                    wing_vertices=job.lattice, progress=progress)


def mean_forces(job: FlightJob) -> tuple[float, float, float]:
    """Job function: the cycle-mean body-axis (X, Z, M) of a job [N, N, N m], about the case's CG."""
    run = run_job(job)
    return float(run.mean["X"]), float(run.mean["Z"]), float(run.mean["M"])


def mean_forces_and_scatter(job: FlightJob) -> tuple[float, ...]:
    """Job function: (X, Z, M) as :func:`mean_forces`, then (dX, dZ, dM): how far each mean moved from the
    previous cycle's [N, N, N m] — the uncertainty a periodic run's means carry (NaN after a single cycle)."""
    run = run_job(job)
    n = run.steps_per_cycle
    means = (float(run.mean["X"]), float(run.mean["Z"]), float(run.mean["M"]))
    if len(run.all_t) < 2 * n:
        return means + (float("nan"),) * 3
    previous = slice(len(run.all_t) - 2 * n, len(run.all_t) - n)
    earlier = (run.all_forces[previous, 0].mean(), run.all_forces[previous, 2].mean(), run.all_moments[previous, 1].mean())
    return means + tuple(abs(m - e) for m, e in zip(means, earlier))
