"""Sections [aero] and [drag]."""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field, model_validator

from .base import Section

LESP_CRITICAL_DEFAULT = 0.18
"""Default critical LESP: Ramesh et al. (2014), their case 1 (SD7003 aerofoil, Re = 3e4), the Reynolds number and
thin rounded leading edge closest to a small ornithopter's wing among their cases (0.11 for a flat plate at Re = 1000,
0.14 for the SD7003 at Re = 1000, 0.21 for the SD7003 at Re = 1e4 in their table). An empirical property of the
leading edge and the Reynolds number: set lesp_critical for another wing. The solver has no default (cfd.uvlm.UVLMOptions).
A review (2026-12-24) confirmed the values 0.18, 0.14, 0.21, 0.19 and 0.11 of the cases in the authors' published
scripts, which carry no Reynolds number: the numbers above are the paper's table as read then, not checked again."""

LESP_RECONNECTION_CHORDS_DEFAULT = 1.0
"""Default distance (mean chords at the flight speed) after which the shed sheet's vortex lines reconnect with the
wake's (cfd.uvlm._Sheet.reconnect): about when the leading-edge vortex has left the wing. On the bird wing at 4 m/s
0.5 and 1 chord give the same cycle means within their scatter; 2 moved the lift by about 50 % and 4 scattered it
widely (lines of a vortex still over the wing closed through it); 0 (at once) widened the scatter (docs/fidelity.md)."""



class Aero(Section):
    """[aero]: the unsteady vortex-lattice run."""

    steps_per_cycle: int = Field(40, ge=4, le=2000, description="time steps per flapping cycle")
    cycles: Optional[int] = Field(None, ge=1, le=200, description="fixed number of cycles; when absent, run until periodic")
    max_cycles: int = Field(10, ge=2, le=200, description="most cycles when running until periodic")
    periodic_tolerance: float = Field(
        1e-3, gt=0.0, lt=1.0, description=(
            "periodicity: change of the cycle means of X, Z, M between two cycles, each divided by its group's "
            "amplitude (half the peak-to-peak swing over the cycle; X and Z one group, so a thrust change counts "
            "against the force swing, M the other; where a group's swing is below a tenth of its cycle mean, as on "
            "a wing that does not flap, that tenth; coupling/periodic.py); the summaries' cycle_change is this measure"
        ),
    )
    wake: Literal["free", "prescribed"] = Field("free", description="wake model: free (convected with the local velocity) or prescribed (with the freestream)")
    vortex_core_radius: float = Field(
        1e-3, gt=0.0, le=1.0,
        description="core radius of the wake vortices (Scully kernel) [m]; the wing's own segments use the exact kernel",
    )
    vortex_core_growth: Literal["none", "lamb-oseen"] = Field(
        "none",
        description="growth of the wake's vortex cores with their age: 'none' (vortex_core_radius throughout) or "
                    "'lamb-oseen' (rc^2 = rc0^2 + 4 alpha_L delta nu t with [flight] kinematic_viscosity and Squire's "
                    "delta = 1 + a1 Gamma / nu, Ramasamy & Leishman 2007: a diffusing core keeps a wake that passes the "
                    "wing in slow flight or at high incidence from blowing up; every surface's wake, the [tail]'s too; "
                    "cfd/biot_savart.py)")
    vortex_core_eddy_coefficient: float = Field(
        6.5e-5, ge=0.0, le=1e-2,
        description="Squire's a1 of the eddy viscosity delta = 1 + a1 Gamma / nu (6.5e-5: Bhagwat & Leishman 2000, "
                    "rotor tip vortices) for vortex_core_growth = 'lamb-oseen' [-]")
    wake_clearance: float = Field(
        0.0, ge=0.0, le=0.1,
        description="free-wake vertices that cross a lifting surface in a step, or come closer to it than this, are put "
                    "back on their side at this distance (cfd/wake_wing.py; about the core radius); 0: none moved [m]")
    wake_length_cycles: Optional[float] = Field(None, gt=0.0, description="wake rings older than this many cycles are dropped; none kept all")
    shed_fraction: float = Field(
        0.25, ge=0.0, le=1.0,
        description="latest shed wake row at this fraction of a step's travel behind the trailing edge (Katz & Plotkin: 0.2-0.3) [-]",
    )
    far_field_theta: float = Field(
        0.5, ge=0.0, le=0.7,
        description="treecode opening ratio for the wake (cfd/treecode.py): lattice rows farther than their radius / theta "
                    "act through a multipole (to octupole) expansion; 0: direct sum. With 0.5 the cycle means move by less "
                    "than 1e-4 of the force amplitude (benchmark case) and up to 2e-3 (bird-wing case), as much as a 0.1 % "
                    "change of the core radius does [-]",
    )
    leading_edge: Literal["attached", "lesp", "suction-efficiency"] = Field(
        "attached",
        description="leading-edge flow: 'attached' (the full leading-edge suction of potential flow), 'lesp' "
                    "(leading-edge vortex shedding where a strip's leading-edge suction parameter exceeds "
                    "lesp_critical, holding it there: Ramesh et al. 2014's LDVM criterion, cfd/leading_edge.py; "
                    "experimental: give vortex_core_radius about a step's travel, docs/fidelity.md) or "
                    "'suction-efficiency' (only suction_efficiency of it kept, the rest turned normal to the surface: "
                    "DeLaurier 1993's efficiency with Polhamus's analogy, cfd/panel_loads.py; a quick, crude model of "
                    "leading-edge separation); on every lifting surface, the [tail] too")
    lesp_critical: Optional[float] = Field(
        None, gt=0.0, le=1.0,
        description="critical leading-edge suction parameter with leading_edge = 'lesp'; default 0.18 (Ramesh et al. "
                    "2014, SD7003 at Re = 3e4; 0.11 for a flat plate at Re = 1000): a property of the leading edge's "
                    "shape and the Reynolds number [-]")
    lesp_reconnection_chords: Optional[float] = Field(
        None, ge=0.0, le=100.0,
        description="with leading_edge = 'lesp': once the flight speed has carried a row of the shed sheet this many "
                    "mean chords, its vortex lines close through the wake's vorticity shed at the same time instead of "
                    "back through the wing (cfd/uvlm.py, _Sheet.reconnect), as a real flow's reconnect once the "
                    "leading-edge vortex has left the wing; default 1 (bird wing at 4 m/s: 0.5 and 1 give the same "
                    "cycle means within their scatter, 2 moved the lift by about 50 %, 4 scattered widely, 0 "
                    "widened the scatter; docs/fidelity.md) [-]")
    suction_efficiency: Optional[float] = Field(
        None, ge=0.0, le=1.0,
        description="eta_s, the share of the leading-edge suction kept with leading_edge = 'suction-efficiency' "
                    "(1: attached; 0: all of it turned into normal force); no default: an empirical factor of the "
                    "wing's leading edge and Reynolds number [-]")
    symmetry: bool = Field(True, description="compute the mirrored pair through the symmetry plane")
    vtk: bool = Field(False, description="write a ParaView time series of wing and wake (vtk/aero.pvd)")

    @model_validator(mode="after")
    def _suction(self):
        if (self.leading_edge == "suction-efficiency") != (self.suction_efficiency is not None):
            raise ValueError("`suction_efficiency` goes with leading_edge = 'suction-efficiency' (and is needed there)")
        return self

    @model_validator(mode="after")
    def _lesp(self):
        if self.lesp_critical is not None and self.leading_edge != "lesp":
            raise ValueError("`lesp_critical` goes with leading_edge = 'lesp'")
        if self.lesp_reconnection_chords is not None and self.leading_edge != "lesp":
            raise ValueError("`lesp_reconnection_chords` goes with leading_edge = 'lesp'")
        if self.leading_edge == "lesp" and self.wake != "free":
            raise ValueError("leading_edge = 'lesp' needs wake = 'free' (a prescribed wake would carry the shed "
                             "sheet through the wing)")
        return self

    @property
    def critical_lesp(self) -> float | None:
        """The solver's critical LESP: None (no shedding) unless leading_edge = 'lesp'."""
        if self.leading_edge != "lesp":
            return None
        return LESP_CRITICAL_DEFAULT if self.lesp_critical is None else float(self.lesp_critical)

    @property
    def reconnection_chords(self) -> float | None:
        """The solver's leading-edge sheet reconnection distance in mean chords: None unless leading_edge = 'lesp'."""
        if self.leading_edge != "lesp":
            return None
        return LESP_RECONNECTION_CHORDS_DEFAULT if self.lesp_reconnection_chords is None else \
            float(self.lesp_reconnection_chords)

    @property
    def kept_suction(self) -> float:
        """The solver's suction efficiency: 1 for attached flow."""
        return 1.0 if self.suction_efficiency is None else float(self.suction_efficiency)


class Drag(Section):
    """[drag]: the parasite-drag model added to the inviscid UVLM forces."""

    enabled: bool = Field(True, description="include parasite drag")
    body_drag_area: float = Field(0.0, ge=0.0, le=10.0,
                                  description="body drag area CdS [m^2], its drag acting at [vehicle] cg")
    wing_friction: Literal["laminar", "turbulent", "none"] = Field(
        "laminar", description="wing skin friction by local Reynolds number: laminar 1.328/sqrt(Re), turbulent 0.074/Re^0.2, or none"
    )
