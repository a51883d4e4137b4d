"""Sections [wing] and [kinematics]."""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field, model_validator

from .base import PathText, Section, Position3


class Wing(Section):
    """[wing]: planform and vortex lattice of one wing (the pair is its mirror image)."""

    planform: Literal["rectangle", "ellipse", "quarter-ellipse", "mesh"] = Field(
        ..., description="planform shape; 'mesh' projects the lattice of `mesh_outline` onto the surface in `mesh_file`"
    )
    semi_span: float = Field(..., ge=1e-3, le=10.0, description="semi-span s, root to tip of one wing [m]")
    root_chord: float = Field(..., ge=1e-3, le=10.0, description="root chord c [m]")
    chordwise_panels: int = Field(6, ge=1, le=200, description="lattice panels along the chord")
    spanwise_panels: int = Field(20, ge=1, le=500, description="lattice panels along the semi-span")
    spacing: Literal["uniform", "cosine"] = Field(
        "cosine", description="spanwise spacing of the panels ('cosine' clusters them at the tip)"
    )
    chordwise_spacing: Literal["uniform", "cosine"] = Field("uniform", description="chordwise spacing of the panels")
    root_position: Position3 = Field(
        [0.0, 0.0, 0.0],
        description="right-wing root leading edge (the hinge) in body axes [m]; [vehicle] cg is measured from its x and z, so only y (the roots' offset from the symmetry plane) changes the loads",
    )
    mesh_file: Optional[PathText] = Field(None, description=(
        "surface file (STL/OBJ/PLY) for planform 'mesh', relative to the case file: in the wing frame, in metres "
        "(x forward from the root leading edge, the trailing edge at x = -root_chord; y from the root to the tip; z "
        "down), covering the planform of `mesh_outline`; the lattice takes its z"))
    mesh_outline: Literal["rectangle", "ellipse", "quarter-ellipse"] = Field(
        "quarter-ellipse", description="outline whose lattice is projected onto the mesh surface"
    )

    @model_validator(mode="after")
    def _mesh_needs_file(self):
        if self.planform == "mesh" and not self.mesh_file:
            raise ValueError("planform 'mesh' needs `mesh_file`")
        return self


class Kinematics(Section):
    """[kinematics]: prescribed flapping (and feathering) of each wing.

    phi(t) = flap_mean + flap_amplitude sin(2 pi f t), or, when Fourier
    coefficients are given, phi(t) = flap_mean + sum_n [a_n cos(n w t) + b_n sin(n w t)].
    """

    frequency_hz: float = Field(..., gt=0.0, le=1000.0, description="flapping frequency f [Hz]")
    flap_amplitude_deg: float = Field(0.0, ge=0.0, le=90.0, description="flapping half amplitude (peak to mean) [deg]")
    flap_mean_deg: float = Field(0.0, ge=-90.0, le=90.0, description="mean flapping angle, positive tip up [deg]")
    flap_fourier_cos_deg: list[float] = Field(
        [], max_length=50, description="Fourier cosine coefficients a_1..a_n of phi [deg]; replaces the sinusoid when given"
    )
    flap_fourier_sin_deg: list[float] = Field(
        [], max_length=50, description="Fourier sine coefficients b_1..b_n of phi [deg]; replaces the sinusoid when given"
    )
    pitch_amplitude_deg: float = Field(0.0, ge=0.0, le=90.0, description="feathering (pitch about the spar) amplitude [deg]")
    pitch_phase_deg: float = Field(90.0, ge=-360.0, le=360.0, description="phase lead of feathering over flapping [deg]")
    pitch_axis_chord_fraction: float = Field(0.0, ge=0.0, le=1.0, description="feathering axis position behind the leading edge, fraction of root chord")

    @model_validator(mode="after")
    def _wings_apart(self):
        if self.flap_fourier_cos_deg or self.flap_fourier_sin_deg:
            reach = abs(self.flap_mean_deg) + sum(abs(a) for a in self.flap_fourier_cos_deg + self.flap_fourier_sin_deg)
        else:
            reach = abs(self.flap_mean_deg) + self.flap_amplitude_deg
        if reach >= 90.0:
            raise ValueError(f"the flapping reaches {reach:g} deg from the horizontal (|flap_mean_deg| + the amplitude): "
                             "at 90 deg the two wings meet over the body's symmetry plane; keep it below 90")
        return self

    @model_validator(mode="after")
    def _fourier_pairs(self):
        if len(self.flap_fourier_cos_deg) != len(self.flap_fourier_sin_deg) and self.flap_fourier_cos_deg and self.flap_fourier_sin_deg:
            raise ValueError("flap_fourier_cos_deg and flap_fourier_sin_deg must have the same length")
        return self
