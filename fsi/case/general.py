"""Sections [case], [flight], [vehicle] and [run]."""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field, field_validator, model_validator

from .base import PathText, Section, Position3


class CaseInfo(Section):
    """[case]: what this case is."""

    name: str = Field(
        ...,
        pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
        max_length=100,
        description="case name; also the name of its results folder (letters, digits, '_', '-', '.'; not beginning "
                    "'report--', the comparison reports' folders)",
    )

    @field_validator("name")
    @classmethod
    def _not_a_report(cls, name: str) -> str:
        # a case named report--a--b shared its folder with the comparison report of cases a and b (a hostile-file trial)
        if name.startswith("report--"):
            raise ValueError("a name beginning 'report--' is the folder of a comparison report (fsi report)")
        return name
    description: str = Field("", max_length=4000, description="free text (shown in the report)")


class Flight(Section):
    """[flight]: the flight condition and the air."""

    velocity: float = Field(..., ge=0.0, le=100.0, description="flight speed U [m/s] (0: hover; else at least 1 mm/s)")
    angle_of_attack_deg: float = Field(
        0.0, ge=-90.0, le=90.0, description="body angle of attack: pitch of the body x axis above the flight path [deg]"
    )
    air_density: float = Field(1.225, gt=0.0, le=10.0, description="air density rho [kg/m^3]")
    gravity: float = Field(9.81, ge=0.0, le=100.0, description="gravitational acceleration g [m/s^2]")
    kinematic_viscosity: float = Field(1.5e-5, ge=1e-7, le=1e-2,
                                       description="air kinematic viscosity nu [m^2/s] (skin friction)")

    @field_validator("velocity")
    @classmethod
    def _hover_or_moving(cls, velocity: float) -> float:
        # a speed of 1e-300 m/s divided the non-dimensional forms by zero (a hostile-file trial)
        if 0.0 < velocity < 1e-3:
            raise ValueError(f"{velocity:g} m/s: give 0 for hover, or at least 1 mm/s")
        return velocity


class Vehicle(Section):
    """[vehicle]: mass properties of the whole vehicle."""

    mass: float = Field(..., gt=0.0, description="total mass m [kg]")
    pitch_inertia: Optional[float] = Field(
        None, gt=0.0, description="pitch moment of inertia Iy about the CG [kg m^2]; exactly one of it and "
                                  "pitch_radius_of_gyration is needed")
    pitch_radius_of_gyration: Optional[float] = Field(
        None, gt=0.0, le=100.0,
        description="pitch radius of gyration k about the CG (exactly one of it and pitch_inertia is needed), Iy = "
                    "m k^2 with the vehicle's mass, or with the trimmed mass when [trim] mass = 'from-lift' (the "
                    "inertia then scales with the weight the trim finds) [m]")
    cg: Position3 = Field(
        [0.0, 0.0, 0.0],
        description="centre of gravity [x, y, z] in body axes relative to the wing-root leading edge [m] (x, z from [wing] root_position; y from the symmetry plane)",
    )

    @model_validator(mode="after")
    def _one_pitch_inertia(self):
        if (self.pitch_inertia is None) == (self.pitch_radius_of_gyration is None):
            raise ValueError("give exactly one of `pitch_inertia` [kg m^2] and `pitch_radius_of_gyration` [m]")
        return self

    def pitch_inertia_at(self, mass: float) -> float:
        """Iy [kg m^2] of the vehicle at ``mass`` [kg]: the given pitch_inertia, or m k^2."""
        if self.pitch_inertia is not None:
            return float(self.pitch_inertia)
        return float(mass) * float(self.pitch_radius_of_gyration) ** 2

    @property
    def pitch_inertia_source(self) -> str:
        """Which key gives Iy: 'pitch_inertia' (held) or 'pitch_radius_of_gyration' (m k^2)."""
        return "pitch_inertia" if self.pitch_inertia is not None else "pitch_radius_of_gyration"


class Cluster(Section):
    """[run.cluster]: a batch-queue cluster of Dask workers (dask-jobqueue), started with ``--scheduler cluster``.

    A case file describes the cluster; only the command line starts it."""

    kind: Literal["slurm", "pbs", "sge"] = Field(..., description="the queueing system")
    queue: Optional[str] = Field(None, pattern=r"^[A-Za-z0-9_.@-]+$", max_length=100,
                                 description="queue (SLURM partition) the jobs are submitted to")
    account: Optional[str] = Field(None, pattern=r"^[A-Za-z0-9_.@-]+$", max_length=100,
                                   description="account (project) the jobs are charged to")
    cores: int = Field(..., ge=1, le=1024, description="cores per job; each runs one single-thread worker")
    memory: str = Field(..., pattern=r"^[0-9]+(\.[0-9]+)?\s*([kKmMgGtT]i?[bB]?)$",
                        description="memory per job, e.g. '16GB', '16G' or '15GiB'")
    walltime: str = Field(..., pattern=r"^([0-9]+-)?[0-9]{1,3}:[0-5][0-9](:[0-5][0-9])?$",
                          description="wall-clock limit per job, e.g. '01:00:00'")
    jobs: int = Field(1, ge=1, le=1000, description="queue jobs at most: the cluster scales between 0 and this many "
                                                    "with the work waiting")


class Run(Section):
    """[run]: where and how the work runs."""

    @model_validator(mode="after")
    def _no_scheduler(self):
        if self.scheduler is not None:
            raise ValueError("`scheduler`: a case file may not choose where its work runs (case files are shared like "
                             "documents, and a Dask scheduler executes the pickled tasks it is sent): remove it and "
                             "pass --scheduler ADDR on the command line")
        return self

    workers: int = Field(1, ge=1, le=1024, description="parallel worker processes for independent runs")
    scheduler: Optional[str] = Field(
        None, description="refused: a Dask scheduler address comes from the command line (--scheduler), never from a "
                          "case file (case files are shared like documents, and a scheduler exchanges pickled code)")
    cluster: Optional[Cluster] = Field(None, description="a batch-queue cluster of Dask workers, started with "
                                                         "--scheduler cluster (README: Running on a cluster)")
    output_directory: PathText = Field("results", min_length=1, description="results folder (relative to the working directory)")
    stages: Optional[list[Literal["geometry", "modes", "aero", "fsi", "trim", "derivatives", "stability", "sweep", "dynamics"]]] = Field(
        None, min_length=1, description="stages `fsi run` runs (and what they need); default: every stage that applies to the case"
    )
