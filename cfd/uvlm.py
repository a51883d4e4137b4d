"""Unsteady vortex-lattice method (ring vortices, free or prescribed wake).

Katz & Plotkin, Low-Speed Aerodynamics (2nd ed.), ch. 13 (sections 13.9-13.12):

- each panel of a lifting surface carries a vortex ring; the ring's leading segment lies
  on the panel's quarter-chord line and its trailing segment on the next panel's
  quarter-chord line (a quarter panel behind the trailing edge for the last row);
- no penetration at the three-quarter-chord collocation points (eq. 13.114):
  (V_inf + v_induced - V_body) . n = 0, with V_body interpolated from the GIVEN vertex
  velocities, so rigid and deforming wings use the same step;
- Kutta condition: the newest wake ring, between the present trailing-edge row of the
  ring lattice and the row shed one step earlier, carries the present
  strength of the trailing-edge ring (implicit shedding); its strength is frozen at the
  next step, so the vorticity shed during a step is Gamma_TE(t - dt) - Gamma_TE(t).
  The row shed one step earlier (now convected by a step, d = its displacement from the
  present ring trailing-edge row) is placed at TE + shed_fraction * d, TE the wing's
  trailing edge: K&P (§13.7, §13.12) put the latest shed vortex 0.2-0.3 of a step's
  travel behind the trailing edge; shed_fraction = 0.25 by default. Older rows convect
  on from there. A whole step (the plain convected row) puts the shed vorticity too
  far downstream: the Wagner lift is then 15 % above Wagner's function at s = 2 (4 x 8
  panels, one panel of travel per step; 1.4 % with 0.25, tests/cfd/test_unsteady.py);
- wake vertices move with the local velocity V_inf + v_induced (free wake) or with
  V_inf alone (prescribed wake), explicit Euler (eq. 13.121);
- loads: Kutta-Joukowski on every bound segment, F = rho Gamma_s (V_inf + v - V_s) x l_s,
  plus the unsteady term rho dPhi/dt A n per panel (the d(phi)/dt term of the
  unsteady Bernoulli equation, eq. 13.148), dPhi/dt the rate of the panel's own potential
  jump, its share of the rings over it (cfd.panel_loads.panel_jump_rate), with dGamma/dt by
  second-order backward differences (first order at the second step, zero history before the start);
  optionally only a share of the leading-edge suction kept (``suction_efficiency``,
  cfd.panel_loads);
- leading-edge vortex shedding (``lesp_critical``; Ramesh et al., J. Fluid Mech. 751, 2014, the
  LDVM's criterion): a strip whose leading-edge suction parameter (cfd.leading_edge) exceeds the
  critical value sheds vorticity from its leading edge, of the strength that holds it there, into a
  free sheet of rings per surface (:class:`_Sheet`), tied to the first bound row as the wake is to
  the trailing edge; the newest shed row lies at shed_fraction of the travel of the leading edge's
  air in the step (:meth:`UVLMSolver._sheet`). A strip whose own shed vorticity cannot hold its
  LESP (it changes the LESP by less than MIN_SHED_AUTHORITY of what it would if all of it left the first
  panel's bound vorticity: the narrow tip strips of a tapered wing) keeps attached flow. The vortex lines
  of the vorticity shed long ago close through the wake's shed at the same time, not back through the wing
  (``lesp_reconnection_chords``, :meth:`_Sheet.reconnect`), and a truncated sheet drops the lines of what it
  drops (:meth:`UVLMSolver._commit_sheets`): without either a flapping wing's loads drift from cycle to cycle.
  Verified in the 2-D limit against the LDVM and the paper's CFD (tests/cfd/test_lesp.py); on a flapping 3-D
  wing in slow flight the free sheet can still become unstable (docs/fidelity.md).

Frame: any inertial frame in which the far-field air moves with the uniform velocity
``options.freestream`` (m/s). Vertex positions (m) and velocities (m/s) are given in that
frame; totals are in its axes about ``options.moment_reference``. The body frame of a
vehicle in steady flight (constant U and alpha) is such a frame.

Lattices: the bound rings and the wake form one vertex lattice per surface; each segment
between two rings is evaluated once with the net circulation Gamma_left - Gamma_right, and
each vertex's distance to a target point once for the segments meeting there
(``cfd.biot_savart``). The wake's far field may act through a multipole treecode
(``options.far_field_theta``, ``cfd.treecode``) wherever the wake's velocity is needed;
at the collocation points and bound-segment midpoints the wing's own segments are summed
directly, and the loads follow from the segment strengths (``cfd.panel_loads``). The free
vertices' convection sums every segment with the wake's core, the wing's rows in the same
tree as its wake (opened for the young rows near the wing, expanded for the far wake).

Symmetry: with ``options.symmetry`` only the right-hand surfaces are given; their
images in y = 0 (the left wings) act through the image kernel and are included in the
totals (whole vehicle). This equals the explicit two-wing computation to round-off.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numba import parallel_chunksize

from .biot_savart import (aged_regularisation, lattice_regularisation, lattice_ring_influence, lattice_strengths,
                          lattice_velocity_exact, regularised_ring_influence, regularised_velocity,
                          regularised_velocity_serial)
from .geometry import collocation_normals, panel_area_vectors, panel_centroids
from .leading_edge import compact_sheet, ring_weights, shed_strengths, strip_geometry, strip_lesp
from .linalg import solve as dense_solve
from .linalg import solve_columns as dense_solve_columns
from .panel_loads import panel_jump_rate, panel_loads
from .treecode import lattice_tree, regularised_tree_velocity
from .wake_wing import keep_off_surface

# Below this many point-segment pairs a kernel call runs in one thread (the thread pool's
# start-up, ~50 us, and its stalls on a busy machine outweigh the work).
PARALLEL_MIN_PAIRS = 20_000
# Below this many point-segment pairs the wake is summed directly even with a treecode: a
# lattice that small is about one tree leaf from every point, so the tree saves nothing.
TREE_MIN_PAIRS = 20_000
# The least authority a strip must have to shed, as a share of its surface's median strip's (the authority: the LESP
# change its shed vorticity makes over the change it would make if all of it left the first panel's bound vorticity;
# cfd.uvlm.UVLMSolver._shed_leading_edge).
MIN_SHED_AUTHORITY = 0.5
# Wake vertex rows the wake clearance leaves alone: the newest shed row, which every solve places behind the trailing
# edge (module docstring).
WAKE_TIED_ROWS = 1


@dataclass(kw_only=True)
class UVLMOptions:
    """Solver settings (SI). The physical and numerical model settings have no defaults here: their
    one owner is the case file model ([aero], [flight]; ``fsi.case``), and code that builds a solver
    directly states them."""

    freestream: np.ndarray  # far-field air velocity [m/s]
    density: float  # air density [kg/m^3]
    # Scully core radius [m] of the wake segments (cfd.biot_savart: van Garrel's cut-off, Scully's rc at
    # mid-segment, rc / sqrt(2) seen from a segment's ends) and of all segments at wake vertices.
    # The wing's own segments at collocation points and bound-segment midpoints use
    # the exact kernel: those points never come near another bound segment, and a fixed core
    # as large as a small (tip) panel would smear that panel's self-influence away and make
    # the system ill-conditioned.
    core_radius: float
    wake: str  # "free" | "prescribed"
    shed_fraction: float  # latest shed vortex at this fraction of a step's travel behind the TE (module doc)
    # Treecode opening ratio for the wake's velocity (cfd.treecode): lattice rows farther than
    # their radius / theta from a target point act through a multipole expansion; 0: direct sum.
    far_field_theta: float
    symmetry: bool = False  # surfaces are right halves mirrored through y = 0
    # Leading-edge suction efficiency eta_s (cfd.panel_loads; DeLaurier 1993, Polhamus's analogy): the share of
    # the attached flow's leading-edge suction kept, the rest turned normal to the surface. 1: attached flow.
    suction_efficiency: float = 1.0
    # Growth of the wake's vortex cores with their age (cfd.biot_savart.aged_regularisation; Lamb-Oseen with
    # Squire's eddy viscosity, Ramasamy & Leishman 2007): rc^2 = core_radius^2 + 4 alpha_L (nu + a1 |Gamma|) t.
    # nu = core_viscosity [m^2/s], a1 = core_eddy_coefficient [-]; both 0: the core stays core_radius.
    core_viscosity: float = 0.0
    core_eddy_coefficient: float = 0.0
    # Leading-edge vortex shedding (cfd.leading_edge; Ramesh et al. 2014's LESP criterion): where a strip's leading-edge
    # suction parameter exceeds this, a vortex sheet is shed from its leading edge at the strength that holds the LESP
    # there. None: attached flow at the leading edge.
    lesp_critical: float | None = None
    # Reconnection of the leading-edge sheet's vortex lines with the wake's (:meth:`_Sheet.reconnect`): once the flight
    # speed |freestream| has carried a shed row this many of its surface's mean chords (area / span), its lines close
    # through the wake's vorticity of the same age instead of back through the wing (a row reconnects two steps old at
    # the earliest: the newest committed row stays with the tied ring). None: never (the lines of all the vorticity
    # ever shed run through the wing). The shedding's speed floor and this distance take the flight speed as
    # |freestream|: with lesp_critical the solver's frame is the vehicle's (the far-field air moves past it).
    lesp_reconnection_chords: float | None = None
    max_wake_rows: int | None = None  # truncation: keep at most this many wake ring rows per surface (each sheet)
    # Wake vertices that cross a lifting surface in a step, or come closer to it than this [m], are put back on their
    # side at this distance (cfd.wake_wing); 0: the wake is convected freely.
    wake_clearance: float = 0.0
    moment_reference: np.ndarray = field(default_factory=lambda: np.zeros(3))  # [m]

    def __post_init__(self):
        if self.wake not in ("free", "prescribed"):
            raise ValueError(f"wake must be 'free' or 'prescribed', got {self.wake!r}")
        if not self.core_radius > 0.0:
            raise ValueError("the wake core radius must be positive")
        if not 0.0 <= self.suction_efficiency <= 1.0:
            raise ValueError(f"the suction efficiency lies in [0, 1], got {self.suction_efficiency}")
        if self.lesp_critical is not None and not self.lesp_critical > 0.0:
            raise ValueError(f"the critical leading-edge suction parameter must be positive, got {self.lesp_critical}")
        if self.lesp_reconnection_chords is not None and not self.lesp_reconnection_chords >= 0.0:
            raise ValueError("the sheet's reconnection distance must not be negative, got "
                             f"{self.lesp_reconnection_chords}")
        if self.lesp_reconnection_chords is not None and self.lesp_critical is None:
            raise ValueError("the sheet's reconnection (lesp_reconnection_chords) goes with leading-edge shedding "
                             "(lesp_critical)")
        if self.lesp_critical is not None and not np.linalg.norm(self.freestream) > 0.0:
            raise ValueError("leading-edge shedding (lesp_critical) takes the flight speed as |freestream|: solve in "
                             "the vehicle's frame, where the far-field air moves past it")
        if self.lesp_critical is not None and self.wake != "free":
            raise ValueError("leading-edge shedding (lesp_critical) needs a free wake: a prescribed one would carry "
                             "the shed sheet through the wing")
        if self.lesp_critical is not None and self.suction_efficiency < 1.0:
            raise ValueError("leading-edge shedding (lesp_critical) and a suction efficiency below 1 are two models of "
                             "the same separation: choose one")


@dataclass
class StepResult:
    """Loads at one time step. Per-surface arrays are for the surfaces given (right halves with symmetry)."""

    time: float
    force: np.ndarray  # (3,) whole vehicle [N]
    moment: np.ndarray  # (3,) whole vehicle about moment_reference [N m]
    panel_forces: list  # [(nc, ns, 3)] [N]
    delta_p: list  # [(nc, ns)] pressure jump lower - upper along the panel normal [Pa]
    # [(nc, ns)] ring circulations [m^2/s]; with a reconnected leading-edge sheet less its offset (_Sheet.reconnect)
    gamma: list
    panel_centroids: list  # [(nc, ns, 3)] [m]
    vertex_forces: list  # [(nc + 1, ns + 1, 3)] the loads lumped at the lattice vertices (cfd.panel_loads) [N]
    lesp: list = field(default_factory=list)  # [(ns,)] leading-edge suction parameter of every strip (cfd.leading_edge)
    # [(ns,)] circulation shed from the leading edge of every strip in this step (0: none; cfd.uvlm._Sheet) [m^2/s]
    leading_edge_shed: list = field(default_factory=list)
    # [(ns,)] strips over the critical LESP that cannot shed (cfd.uvlm.MIN_SHED_AUTHORITY) and keep attached flow;
    # all False at the first step, which sheds nothing (no leading edge shed from yet)
    leading_edge_unable: list = field(default_factory=list)


def ring_lattice(vertices: np.ndarray) -> np.ndarray:
    """Ring-vortex vertex rows (nc + 1, ns + 1, ...): quarter-chord lines, last row a quarter panel behind the TE.

    A fixed affine combination of vertex rows, so it applies to velocities as well (exact).
    """
    r = np.empty_like(vertices)
    r[:-1] = vertices[:-1] + 0.25 * (vertices[1:] - vertices[:-1])
    r[-1] = vertices[-1] + 0.25 * (vertices[-1] - vertices[-2])
    return r


def collocation(vertices: np.ndarray) -> np.ndarray:
    """Three-quarter-chord points at mid-span of each panel (nc, ns, ...)."""
    q = vertices[:-1] + 0.75 * (vertices[1:] - vertices[:-1])
    return 0.5 * (q[:, :-1] + q[:, 1:])


class _Lattice:
    """One surface's vertex lattice at a step: ring rows of the wing, then the wake vertex rows.

    Flattened structure-of-arrays (x, y, z) per ``cfd.biot_savart``; vertex rows 0..nc are
    the wing's ring lattice, rows nc + 1.. the wake (row nc + 1 the newest shed row); ``age``:
    the age of every vertex row [s] (0 on the wing), for cores that grow with it.
    """

    def __init__(self, rings: np.ndarray, wake_points: np.ndarray, wake_age: np.ndarray):
        self.nc = rings.shape[0] - 1
        self.n_cols = rings.shape[1]
        self.points = np.concatenate([rings, wake_points], axis=0)
        flat = self.points.reshape(-1, 3)
        self.x, self.y, self.z = (np.ascontiguousarray(flat[:, k]) for k in range(3))
        self.tied = wake_points.shape[0] > 0  # a newest wake ring tied to the trailing edge (Kutta)
        self.age = np.concatenate([np.zeros(rings.shape[0]), wake_age])
        # The strengths that grow the segments' cores (cfd.biot_savart.aged_regularisation) in every sum of the step
        # (spanwise, chordwise; None: their own), set by the solve once there is a wake. They differ from the segments'
        # own where the solve finds the strength: the Kutta-tied ring's segments, whose cores must be known before it
        # (the tied ring's chordwise segments; the newest wake row's spanwise one, split between the tied ring's far
        # segment in the influence matrix and the known wake's part in the right-hand side), take those of the tied
        # ring extrapolated from the last two steps (tied_ring_estimate), in the solve and in the step's loads and
        # convection alike: one vortex, one core. With a reconnected leading-edge sheet the spanwise ones are the stored
        # rings', which its rungs share (_Sheet.reconnect).
        self.core_span: np.ndarray | None = None
        self.core_chord: np.ndarray | None = None
        # the spanwise ones for the known wake alone (vertex rows nc + 1..), and the tied ring's chordwise ones (n_cols,)
        self.known_core_span: np.ndarray | None = None
        self.tied_core_chord: np.ndarray | None = None

    def rows(self, start: int, stop: int | None = None):
        """(x, y, z) of vertex rows [start, stop)."""
        c = self.n_cols
        sl = slice(start * c, None if stop is None else stop * c)
        return self.x[sl], self.y[sl], self.z[sl]


class _Surface:
    """Per-surface state: wake vertex rows, wake ring strengths, circulation history."""

    def __init__(self, nc: int, ns: int):
        self.nc, self.ns = nc, ns
        self.wake_points = np.zeros((0, ns + 1, 3))
        self.wake_gamma = np.zeros((0, ns))
        self.wake_age = np.zeros(0)  # age of every wake vertex row [s]
        self.gamma_history: list[np.ndarray] = []
        # the wake's rows and the surface's vertices at the last committed step (the wake clearance's "before")
        self.wake_before: np.ndarray | None = None
        self.vertices_before: np.ndarray | None = None
        # The leading-edge sheet (options.lesp_critical): vertex rows oldest first, the last one the leading edge of
        # the last committed step (convected since); ring strengths between them; row ages; the rows before the step.
        self.lev_points = np.zeros((0, ns + 1, 3))
        self.lev_gamma = np.zeros((0, ns))
        self.lev_age = np.zeros(0)
        self.lev_before: np.ndarray | None = None
        self.lev_shed = np.zeros(ns)  # the circulation each strip shed in the last committed step [m^2/s]


class _Sheet:
    """One surface's leading-edge sheet at a step: its committed rows (the newest one, where this step's shed vorticity
    goes, placed by :meth:`UVLMSolver._sheet`), then the surface's first bound vortex row (the ring lattice's row 0, a
    quarter panel behind the leading edge). The ring between the last two rows is tied to the surface, as the newest
    wake ring is to the trailing edge: it shares the first bound segments, whose net strength is the first ring's
    less the tied ring's, and carries the sheet's last strength (no vorticity leaves the leading edge) unless the
    strip sheds, when it takes the strength that holds the LESP (cfd.leading_edge). Its far segment is then the
    vorticity shed in the step. The segments on the bound row are bound vorticity (the exact kernel, as the wing's);
    all others are free, with the wake's core. The old vorticity's vortex lines may be reconnected with the wake's
    (:meth:`reconnect`); ``x``, ``y``, ``z``, ``field_age`` and :meth:`strengths` are then those of the young rows."""

    def __init__(self, points: np.ndarray, known_gamma: np.ndarray, age: np.ndarray, last_shed: np.ndarray):
        self.points = points
        self.n_cols = points.shape[1]
        self.known_gamma = known_gamma  # the committed rings, as stored (without the reconnection's offset)
        self.age = age
        # the tied rings' strengths: the last shed ring's until a strip sheds
        self.tied = known_gamma[-1].copy() if known_gamma.shape[0] else np.zeros(known_gamma.shape[1])
        self.shed = np.zeros(known_gamma.shape[1])  # the circulation shed in this step [m^2/s]
        self.last_shed = last_shed  # and in the step before
        self.unable = np.zeros(known_gamma.shape[1], dtype=bool)  # over the critical LESP, yet unable to shed
        # reconnection (reconnect): the first young row, the strength taken off the young rings, the rungs
        self.first_young = 0
        self.offset = np.zeros(known_gamma.shape[1])
        self.rungs: tuple | None = None
        self.core_span: np.ndarray | None = None  # the young rows' strengths that grow their cores (estimate_cores)
        self.core_chord: np.ndarray | None = None
        self._view()

    def _view(self):
        flat = self.points[self.first_young:].reshape(-1, 3)
        self.x, self.y, self.z = (np.ascontiguousarray(flat[:, k]) for k in range(3))
        self.field_age = self.age[self.first_young:]

    def reconnect(self, wake_points: np.ndarray, wake_gamma: np.ndarray, wake_age: np.ndarray, age: float | None,
                  wake_core_span: np.ndarray):
        """Close the vortex lines of the sheet's vorticity older than ``age`` [s] through the wake's vorticity of the
        same age, no longer back through the wing; returns the wake's ring strengths for this step.

        Why: the sheet is tied to the leading edge, so each shed segment's vortex line returns along the sheet to
        the leading edge, through the wing's rings and out along the wake to the counter-vorticity the trailing edge
        shed at the same time: the rings of the sheet, the wing and the wake carry the circulation shed since the
        start. A flapping wing sheds a net circulation every cycle (0.45 m^2/s per strip on the bird wing at 4 m/s),
        so the wing's chordwise bound vortices at the tip, and between strips that shed differently, grow without
        bound, and the loads drift from cycle to cycle. In a real flow the lines reconnect once the leading-edge
        vorticity has left the wing: with the wake's shed at the same time, where the two meet downstream.

        How: the vorticity shed in one step (a generation: a sheet row's spanwise segments, the differences of the
        rings on either side) forms closed vortex loops with the rings younger than it: sheet rows to the leading
        edge, the wing, the wake to the row of the same age. For every generation older than ``age`` that loop is
        replaced by a rung: a ring between the wake row of its age (the nearest; the oldest where the wake is
        shorter) and its own sheet row, of minus its strength. The spanwise segments (the vorticity shed, on both
        sides) stay exactly as they were; the chordwise ones of the old loops move from the sheet, the wing and the
        wake onto the rungs. Then every old sheet ring carries nothing (its segments are the rungs'); the young sheet
        rings, the tied ring and the wing's rings carry their stored strengths less C, the old generations' sum
        (the young rings then carry only what was shed after the old generations); each wake ring carries its
        stored strength less the old generations older than it. The rings stored between steps keep their
        strengths without the offset (:meth:`natural`; the wing's too): ring strengths are potential jumps, and the
        unsteady load takes their change with the same loops held in place. The newest committed row is never old.
        None, or no row that old: nothing changes. ``wake_core_span``: the strengths that grow the wake's spanwise
        cores in the step (_Lattice.known_core_span), which the rungs on its rows share."""
        if age is None or wake_gamma.shape[0] == 0:
            return wake_gamma
        old = np.flatnonzero(self.age[:-2] >= age)  # the committed rows but the newest
        if old.size == 0:
            return wake_gamma
        last = int(old[-1])  # the newest old generation
        rings = self.natural()
        generation = np.diff(rings[:last + 1], axis=0, prepend=0.0)  # spanwise segments of rows 0..last
        wake_row = np.argmin(np.abs(wake_age[None, :] - self.age[:last + 1, None]), axis=1)
        self.offset = rings[last].copy()
        self.first_young = last + 1
        self.tied = self.tied - self.offset
        self._view()
        # each wake ring less the old generations older than it: sum over generations whose wake row lies behind it
        behind = np.zeros((wake_gamma.shape[0] + 1, wake_gamma.shape[1]))
        np.add.at(behind, wake_row, generation)
        taken = np.cumsum(behind[::-1], axis=0)[::-1][1:]
        points = np.empty((2 * (last + 1),) + self.points.shape[1:])
        points[0::2] = wake_points[wake_row]
        points[1::2] = self.points[:last + 1]
        rung_rings = np.zeros((2 * last + 1, wake_gamma.shape[1]))
        rung_rings[0::2] = -generation
        ages = np.empty(2 * (last + 1))
        ages[0::2] = wake_age[wake_row]
        ages[1::2] = self.age[:last + 1]
        # A rung's segment on a wake row and the wake's own there are one vortex: both grow the core of the stored
        # (whole) segment's strength (cfd.biot_savart.aged_regularisation); on a sheet row the rung's is the whole.
        core = lattice_strengths(rung_rings, self.n_cols)[0].reshape(-1, self.n_cols)
        core[0::2] = wake_core_span.reshape(-1, self.n_cols)[wake_row]
        self.rungs = (points, rung_rings, ages, core.ravel())
        return wake_gamma - taken

    def estimate_cores(self) -> None:
        """The strengths that grow the cores of the young rows' segments in every sum of the step (core_span,
        core_chord: cfd.biot_savart.aged_regularisation): the segments' own, but for the tied ring's, whose strength
        the solve finds (the shed row's spanwise segment: the vorticity shed in the step, split between the no-shed
        strength in the right-hand side and the shed increment's columns; the tied ring's chordwise segments), which
        take the tied ring estimated before the solve: the last one plus the vorticity shed in the step before.
        One vortex, one core (as the trailing edge's, _Lattice.core_span). Call after :meth:`reconnect`."""
        shed = self.last_shed
        core_span, core_chord = self.strengths()  # fresh arrays
        shed_row = (self.x.shape[0] // self.n_cols - 2) * self.n_cols
        core_span[shed_row:shed_row + self.n_cols - 1] = shed
        core_chord[shed_row:shed_row + self.n_cols] = lattice_strengths((self.tied + shed)[None, :], self.n_cols)[1][
            :self.n_cols]
        self.core_span, self.core_chord = core_span, core_chord

    def stored_wing(self, g_bound: np.ndarray) -> np.ndarray:
        """The surface's solved rings ``g_bound`` as stored between steps: with the reconnection's offset added back."""
        return g_bound + self.offset

    def natural(self) -> np.ndarray:
        """The sheet's rings with the tied ones (R + 1, ns) as stored between steps: without the reconnection's
        offset (:meth:`reconnect`). The tied ring is the last one plus what the step shed, as ``tied + offset`` is in
        exact arithmetic; formed so, a step that sheds nothing repeats the last ring bitwise, and compact_sheet merges
        the two (tied - offset + offset rounded 1e-17 apart and kept a row that carried nothing: found in a review)."""
        last = self.known_gamma[-1] if self.known_gamma.shape[0] else np.zeros(self.known_gamma.shape[1])
        return np.concatenate([self.known_gamma, (last + self.shed)[None, :]])

    def strengths(self):
        """(g_span, g_chord) of the sheet's young rows (all of them without reconnection) with the tied rings' present
        strengths."""
        rings = np.concatenate([self.known_gamma[self.first_young:] - self.offset, self.tied[None, :]])
        return lattice_strengths(rings, self.n_cols)

    @property
    def active(self) -> bool:
        return bool(np.any(self.known_gamma[self.first_young:] - self.offset != 0.0) or np.any(self.tied != 0.0)
                    or self.rungs is not None)

    @property
    def bound_row(self) -> slice:
        """The flattened vertices of the last row (the surface's first bound row) in ``x``, ``y``, ``z``."""
        return slice((self.points.shape[0] - 1 - self.first_young) * self.n_cols, None)


class UVLMSolver:
    """Ring-vortex UVLM advanced one step at a time from given vertex positions and velocities.

    ``surfaces``: list of (chordwise_panels, spanwise_panels) of each lattice (vertices of
    shape (nc + 1, ns + 1, 3), i from leading to trailing edge, j along +y).
    """

    def __init__(self, surfaces, options: UVLMOptions):
        self.options = options
        self.surfaces = [_Surface(int(nc), int(ns)) for nc, ns in surfaces]
        self.time = 0.0
        self.steps = 0
        self.offsets = np.cumsum([0] + [s.nc * s.ns for s in self.surfaces])
        self._pending: _Pending | None = None
        # Each surface's known wake beyond its newest row (:meth:`_known_far_wake`), kept through the solves of a step.
        self._far_wakes: dict[int, _FreeField] = {}

    # ------------------------------------------------------------------ counts
    @property
    def n_panels(self) -> int:
        """Bound panels of the whole vehicle (images included)."""
        return int(self.offsets[-1]) * (2 if self.options.symmetry else 1)

    @property
    def n_wake_panels(self) -> int:
        """Wake rings of the whole vehicle (images included)."""
        return sum(s.wake_gamma.size for s in self.surfaces) * (2 if self.options.symmetry else 1)

    def wake(self, k: int = 0):
        """(points (nw + 1, ns + 1, 3), ring strengths (nw, ns)) of surface k's wake, the strengths as stored (with a
        reconnected leading-edge sheet, without its offsets and rungs: _Sheet.reconnect)."""
        s = self.surfaces[k]
        return s.wake_points.copy(), s.wake_gamma.copy()

    # -------------------------------------------------------------------- step
    def step(self, vertices, vertex_velocities, dt: float) -> "StepResult":
        """Solve the state given by ``vertices`` / ``vertex_velocities`` and commit it (:meth:`solve`
        then :meth:`commit`): one time step."""
        result = self.solve(vertices, vertex_velocities, dt)
        self.commit()
        return result

    def solve(self, vertices, vertex_velocities, dt: float) -> "StepResult":
        """Ring strengths and loads of the state given by ``vertices`` / ``vertex_velocities`` (lists, one
        per surface), without changing the solver: a step may be solved again with other vertices (strong
        fluid-structure coupling) before :meth:`commit` accepts the last solve.

        The wake shed up to the previous step has already been convected; ``dt`` is the step from the
        previous committed state (it sets dGamma/dt and, at commit, the wake's travel). The first
        step is the impulsive start (t = 0).
        """
        self._pending = None  # a solve that fails leaves nothing for commit() to accept
        opt = self.options
        vinf = np.asarray(opt.freestream, dtype=float)
        mirror = opt.symmetry

        rings, ring_vel, colloc, colloc_vel, areas, centroids, lattices, sheets, wake_gammas = [], [], [], [], [], [], \
            [], [], []
        vertices = [np.ascontiguousarray(x, dtype=float) for x in vertices]
        vertex_velocities = [np.asarray(xd, dtype=float) for xd in vertex_velocities]
        for k, (surf, x) in enumerate(zip(self.surfaces, vertices)):
            if x.shape != (surf.nc + 1, surf.ns + 1, 3):
                raise ValueError(f"surface {k}: vertices of shape {x.shape}, expected {(surf.nc + 1, surf.ns + 1, 3)}")
        for k, (surf, x, xd) in enumerate(zip(self.surfaces, vertices, vertex_velocities)):
            r = ring_lattice(x)
            rings.append(r)
            ring_vel.append(ring_lattice(xd))
            colloc.append(collocation(x))
            colloc_vel.append(collocation(xd))
            areas.append(panel_area_vectors(x))
            centroids.append(panel_centroids(x))
            wake_points = surf.wake_points
            if wake_points.shape[0]:
                # Latest shed row at TE + f d, d its travel relative to the wing (module doc); an
                # affine combination of points, so the same in every inertial frame. On a copy: the
                # committed wake stays as it is until commit().
                wake_points = wake_points.copy()
                wake_points[0] = x[-1] + opt.shed_fraction * (surf.wake_points[0] - r[-1])
                self._keep_off(wake_points, surf.wake_before, vertices, WAKE_TIED_ROWS)
            lat = _Lattice(r, wake_points, surf.wake_age)
            tied = None
            if lat.tied:  # the tied ring's cores (_Lattice.core_span): the trailing-edge rings stored, newest first
                tied = tied_ring_estimate(np.array([g[-1] for g in surf.gamma_history[::-1]]))
                w0 = surf.wake_gamma[0] if surf.wake_gamma.shape[0] else 0.0  # the start: the tied ring's far segment
                lat.known_core_span = lattice_strengths(surf.wake_gamma, lat.n_cols)[0]
                lat.known_core_span[:lat.n_cols - 1] = w0 - tied
            lattices.append(lat)
            sheet = self._sheet(surf, x, r, vertices)
            sheets.append(sheet)
            wake_gammas.append(surf.wake_gamma if sheet is None else
                               sheet.reconnect(wake_points, surf.wake_gamma, surf.wake_age, self._reconnection_age(x),
                                               lat.known_core_span))
            if sheet is not None:
                sheet.estimate_cores()
            if lat.tied:  # the chordwise lines' own strengths: a reconnected sheet's rungs take the offset's
                offset = 0.0 if sheet is None else sheet.offset
                lat.tied_core_chord = lattice_strengths((tied - offset)[None, :], lat.n_cols)[1][:lat.n_cols]

        pts = np.concatenate([c.reshape(-1, 3) for c in colloc])
        # the surface's normals at the collocation points (the camber line's at the three-quarter chord: exact lift
        # for parabolic camber on any panels), not the panels' mean ones (cfd.geometry.collocation_normals)
        nrm = np.concatenate([collocation_normals(x).reshape(-1, 3) for x in vertices])
        vbody = np.concatenate([c.reshape(-1, 3) for c in colloc_vel])
        # the bound segments' midpoints, where the loads take the velocity
        targets, n_targets = [], []
        for surf, r in zip(self.surfaces, rings):
            mid_s = 0.5 * (r[:, :-1] + r[:, 1:])  # spanwise rows 0..nc
            mid_c = 0.5 * (r[:-1] + r[1:])  # chordwise rows 0..nc-1
            targets += [mid_s.reshape(-1, 3), mid_c.reshape(-1, 3)]
            n_targets += [mid_s.shape[0] * mid_s.shape[1], mid_c.shape[0] * mid_c.shape[1]]
        targets = np.concatenate(targets)
        # The known wake beyond each surface's newest row at the collocation points and the midpoints, in one sum.
        n_pts = pts.shape[0]
        both = np.concatenate([pts, targets])
        far = [None if wake_gamma.shape[0] == 0 else self._known_far_wake(k, lat, wake_gamma, sheet).velocity(both)
               for k, (lat, wake_gamma, sheet) in enumerate(zip(lattices, wake_gammas, sheets))]

        # Influence of the unknown ring strengths (bound segments with the bound core, the
        # Kutta-tied wake ring with the wake core) and of the known wake on the normal velocity.
        aic = np.empty((pts.shape[0], int(self.offsets[-1])))
        rhs = -np.einsum("ij,ij->i", vinf[None, :] - vbody, nrm)
        for k, (lat, sheet, wake_gamma) in enumerate(zip(lattices, sheets, wake_gammas)):
            aic[:, self.offsets[k]:self.offsets[k + 1]] = self._ring_influence(pts, nrm, lat)
            if wake_gamma.shape[0]:  # the known wake: its newest row (it moves with the trailing edge) and the rest
                n = lat.n_cols
                g_s, g_c = lattice_strengths(wake_gamma[:1], n)
                g_s[n:] = 0.0  # the next row's spanwise segments are the far part's
                newest = _wake_velocity(pts, lat.rows(lat.nc + 1, lat.nc + 3), g_s, g_c, n, opt,
                                        lat.age[lat.nc + 1:lat.nc + 3], lat.known_core_span[:2 * n])
                rhs -= np.einsum("ij,ij->i", newest + far[k][:n_pts], nrm)
            if sheet is not None and sheet.active:  # the leading-edge sheet, no vorticity shed in this step yet
                rhs -= np.einsum("ij,ij->i", self._sheet_velocity(pts, sheet, sheet.strengths()), nrm)
        gamma = dense_solve(aic, rhs)
        strips = [strip_geometry(x, xd, vinf) for x, xd in zip(vertices, vertex_velocities)]
        if opt.lesp_critical is not None:
            gamma = self._shed_leading_edge(gamma, aic, pts, nrm, sheets, strips)

        # Net segment strengths of every lattice (bound + wake) with the solved rings.
        strengths = []
        for k, (surf, lat, wake_gamma) in enumerate(zip(self.surfaces, lattices, wake_gammas)):
            g_bound = gamma[self.offsets[k]:self.offsets[k + 1]].reshape(surf.nc, surf.ns)
            g_ring = np.concatenate([g_bound] + [g_bound[-1:], wake_gamma] * lat.tied, axis=0)
            strengths.append((g_bound,) + lattice_strengths(g_ring, lat.n_cols))
            sheet = sheets[k]
            if lat.tied:  # the wing's spanwise rows are 0 s old and grow no core: only the wake's strengths count
                n_wing = (lat.nc + 1) * lat.n_cols
                if sheet is not None and sheet.rungs is not None:
                    stored_wing = sheet.stored_wing(g_bound)
                    wing_core = lattice_strengths(np.concatenate([stored_wing, stored_wing[-1:]]), lat.n_cols)[0]
                else:
                    wing_core = strengths[-1][1]
                lat.core_span = np.concatenate([wing_core[:n_wing], lat.known_core_span])
                lat.core_chord = strengths[-1][2].copy()
                lat.core_chord[lat.nc * lat.n_cols:n_wing] = lat.tied_core_chord
        sheet_strengths = [sheet.strengths() if sheet is not None and sheet.active else None for sheet in sheets]

        # Velocities at the bound segment midpoints (loads).
        v_ind = self._bound_velocity(targets, lattices, strengths, sheets, sheet_strengths,
                                     [None if v is None else v[n_pts:] for v in far])

        # Loads per panel (cfd.panel_loads).
        result_forces, result_dp, result_gamma, result_vertex, result_lesp, result_shed, result_unable = \
            [], [], [], [], [], [], []
        total_f = np.zeros(3)
        total_m = np.zeros(3)
        ref = np.asarray(opt.moment_reference, dtype=float)
        v_parts = np.split(v_ind, np.cumsum(n_targets)[:-1])
        for k, (surf, lat, (g_bound, g_s, g_c), sheet) in enumerate(zip(self.surfaces, lattices, strengths, sheets)):
            nc, ns = surf.nc, surf.ns
            tied = sheet.tied if sheet is not None else np.zeros(ns)
            shed = sheet.shed if sheet is not None else np.zeros(ns)
            # dGamma/dt by backward differences of the ring strengths (second order from the third step): the
            # potential jump across the surface, its rings being doublet panels of their strengths (a tied leading-
            # edge ring is a doublet panel from the shed row to the first bound row, over the surface's first quarter
            # panel). Without the sheet's reconnection offset, as the history keeps them (_Sheet.reconnect). Each
            # panel takes its own jump's rate (cfd.panel_loads.panel_jump_rate): the tied ring's ahead of the first
            # bound row, whose natural strength changes by what the strip sheds (this step's shed, the last one's).
            hist = surf.gamma_history
            g_now = g_bound if sheet is None else sheet.stored_wing(g_bound)
            if len(hist) >= 2:
                dgdt = (3.0 * g_now - 4.0 * hist[-1] + hist[-2]) / (2.0 * dt)
                tied_rate = None if sheet is None else (3.0 * sheet.shed - sheet.last_shed) / (2.0 * dt)
            else:
                dgdt = (g_now - hist[-1]) / dt if hist else g_now / dt
                tied_rate = None if sheet is None else sheet.shed / dt
            dgdt = panel_jump_rate(dgdt, tied_rate)
            # Net strengths of the bound segments: spanwise rows 0..nc (row nc: tied wake ring minus
            # trailing-edge ring, zero once a wake exists), chordwise rows 0..nc-1.
            g_span = g_s.reshape(-1, lat.n_cols)[:nc + 1, :ns]
            g_chord = g_c.reshape(-1, lat.n_cols)[:nc]
            if np.any(tied != 0.0):  # the tied leading-edge rings share the first bound row (_Sheet)
                g_span = g_span.copy()
                g_span[0] -= tied
            pf, dp, force, mom, vf = panel_loads(
                rings[k], ring_vel[k], areas[k], centroids[k], g_span, g_chord,
                v_parts[2 * k].reshape(nc + 1, ns, 3), v_parts[2 * k + 1].reshape(nc, ns + 1, 3), vinf, dgdt,
                opt.density, ref, mirror, float(opt.suction_efficiency), shed != 0.0)
            a0 = strip_lesp(g_bound, tied, *strips[k])  # of the strip's chordwise bound vorticity
            if np.any(shed != 0.0):
                chord, _, speed = strips[k]
                suction = np.where(shed != 0.0, np.pi * opt.density * speed ** 2 * chord * a0 ** 2, 0.0)
                le_force, le_moment = self._leading_edge_suction(vertices[k], suction, pf, areas[k], vf)
                force = force + le_force
                mom = mom + le_moment
            total_f += force
            total_m += mom
            result_forces.append(pf)
            result_dp.append(dp)
            result_gamma.append(g_bound.copy())
            result_vertex.append(vf)
            result_lesp.append(a0)
            result_shed.append(shed.copy())
            result_unable.append(sheet.unable.copy() if sheet is not None else np.zeros(ns, dtype=bool))

        self._pending = _Pending(dt, lattices, strengths, vertices, sheets, sheet_strengths)
        return StepResult(self.time, total_f, total_m, result_forces, result_dp, result_gamma, centroids, result_vertex,
                          result_lesp, result_shed, result_unable)

    def _ring_influence(self, pts, nrm, lat):
        """Influence matrix of a surface's rings on the normal velocity at ``pts`` (cfd.biot_savart.
        lattice_ring_influence): the Kutta-tied ring's segments with the wake's core, grown as in the step's other sums
        of them (_Lattice.core_span, core_chord)."""
        opt = self.options
        rows = lat.rows(0, lat.nc + 1 + lat.tied)
        if not (lat.tied and _grows_cores(opt)):
            return lattice_ring_influence(pts, nrm, *rows, lat.n_cols, lat.nc + 1, 0.0, opt.core_radius, lat.tied,
                                          opt.symmetry)
        n_cols, nc = lat.n_cols, lat.nc
        eps_s, eps_c = lattice_regularisation(*rows, n_cols, nc + 1, 0.0, opt.core_radius)
        # the tied ring's rows, the trailing edge's and the newest wake row: its chordwise segments and far segment
        tied_s, tied_c = aged_regularisation(
            *lat.rows(nc, nc + 2), n_cols, opt.core_radius, lat.age[nc:nc + 2],
            np.concatenate([np.zeros(n_cols), lat.known_core_span[:n_cols]]),
            np.concatenate([lat.tied_core_chord, np.zeros(n_cols)]), opt.core_viscosity, opt.core_eddy_coefficient)
        eps_s[(nc + 1) * n_cols:] = tied_s[n_cols:]
        eps_c[nc * n_cols:(nc + 1) * n_cols] = tied_c[:n_cols]
        return regularised_ring_influence(pts, nrm, *rows, eps_s, eps_c, n_cols, lat.tied, opt.symmetry)

    def _reconnection_age(self, x) -> float | None:
        """The age [s] at which a leading-edge sheet row of the surface with vertices ``x`` reconnects (options.
        lesp_reconnection_chords mean chords, area / span, at the flight speed |freestream|); None: never."""
        chords, speed = self.options.lesp_reconnection_chords, float(np.linalg.norm(self.options.freestream))
        if chords is None:
            return None
        span = np.linalg.norm(x[0, 1:] - x[0, :-1], axis=-1).sum()
        return chords * float(np.linalg.norm(panel_area_vectors(x), axis=-1).sum() / span) / speed

    def _keep_off(self, points, before, vertices, first_row):
        """Free-wake vertex rows ``points`` kept off every surface as it is now (cfd.wake_wing; a tail in the wing's
        wake too), in place; rows before ``first_row`` are left alone."""
        opt = self.options
        if opt.wake_clearance > 0.0 and opt.wake == "free" and before is not None:
            for other, x_other in zip(self.surfaces, vertices):
                if other.vertices_before is not None:
                    keep_off_surface(points, before, x_other, other.vertices_before, opt.wake_clearance, first_row,
                                     opt.symmetry)

    def _sheet(self, surf, x, r, vertices):
        """The surface's leading-edge sheet for this solve (:class:`_Sheet`), or None (attached flow, or the first
        step: no leading edge shed from yet). ``x``: its vertices, ``r``: its ring lattice. The newest committed row,
        where the leading edge's air went in the last step, becomes the row of this step's shed vorticity, placed at
        shed_fraction of that travel from the leading edge (as the trailing edge's newest wake row is behind it). The
        LDVM's rule, a third of the way to the vortex shed one step earlier, does as well in 2-D (tests/cfd/
        test_lesp.py) but puts the vorticity on the wrong side when the stroke reverses: on the flapping bird wing
        it blew up 2 to 4 times sooner."""
        opt = self.options
        if opt.lesp_critical is None or surf.lev_points.shape[0] == 0:
            return None
        rows = surf.lev_points.copy()
        rows[-1] = x[0] + opt.shed_fraction * (surf.lev_points[-1] - x[0])
        if rows.shape[0] > 1 and surf.lev_before is not None:
            self._keep_off(rows[:-1], surf.lev_before[:-1], vertices, 0)
        return _Sheet(np.concatenate([rows, r[:1]]), surf.lev_gamma, np.r_[surf.lev_age, 0.0], surf.lev_shed)

    def _shed_leading_edge(self, gamma0, aic, pts, nrm, sheets, geometry):
        """Ring strengths with vorticity shed from the leading edge of the strips whose |LESP| exceeds the critical
        value, of the strength that holds it there (cfd.leading_edge.shed_strengths); sets the sheets' tied, shed and
        unable strengths. ``gamma0``: the strengths solved with no vorticity shed in this step (every tied ring at its
        sheet's last strength); ``geometry``: the surfaces' cfd.leading_edge.strip_geometry. The LESP is linear in the
        strips' ring strengths and tied rings (cfd.leading_edge.ring_weights). The shedding strips are a
        complementarity problem, solved by active sets: a strip over the value joins (with its LESP's sign), a strip
        that would have to shed against its sign to stay at the value (its neighbours' shedding took it below) leaves,
        until neither happens."""
        opt = self.options
        crit = float(opt.lesp_critical)
        strips = [(k, j) for k, sheet in enumerate(sheets) if sheet is not None for j in range(self.surfaces[k].ns)]
        if not strips:
            return gamma0
        forms = {k: ring_weights(*geometry[k]) for k, sheet in enumerate(sheets) if sheet is not None}
        rings = [self.offsets[k] + j + self.surfaces[k].ns * np.arange(self.surfaces[k].nc) for k, j in strips]
        h = [forms[k][0][j] for k, j in strips]  # A0 = h . gamma[rings] - t tied, per strip
        t = np.array([forms[k][1][j] for k, j in strips])
        tied0 = np.array([sheets[k].tied[j] for k, j in strips])

        def lesp_of(gamma, tied):
            return np.array([w @ gamma[r] for w, r in zip(h, rings)]) - t * tied

        unshed = now = lesp_of(gamma0, tied0)

        def over(values):  # beyond the critical value (a strip held at it is not)
            return np.abs(values) > crit * (1.0 + 1e-9)

        if not over(now).any():
            return gamma0
        columns = []
        for k, sheet in enumerate(sheets):
            if sheet is None:
                continue
            # The tied rings as a lattice of the bound row, then the newest shed row: the bound segments take the
            # exact kernel, the rest the wake's core. That order turns the rings round, hence the minus sign.
            bound_first = np.ascontiguousarray(sheet.points[[-1, -2]].reshape(-1, 3).T)
            eps_s, eps_c = lattice_regularisation(*bound_first, sheet.n_cols, 1, 0.0, opt.core_radius)
            if _grows_cores(opt):  # the shed row's and the tied ring's chordwise cores as in the step's other sums
                n = sheet.n_cols
                tied = slice(sheet.x.shape[0] - 2 * n, None)  # the tied ring's rows: the shed row, the bound row
                eps_s[n:], eps_c[:n] = (e[:n] for e in aged_regularisation(
                    sheet.x[tied], sheet.y[tied], sheet.z[tied], n, opt.core_radius, sheet.field_age[-2:],
                    sheet.core_span[tied], sheet.core_chord[tied], opt.core_viscosity, opt.core_eddy_coefficient))
            columns.append(-regularised_ring_influence(pts, nrm, *bound_first, eps_s, eps_c, sheet.n_cols, False,
                                                       opt.symmetry))
        response = dense_solve_columns(aic, np.ascontiguousarray(np.concatenate(columns, axis=1)))  # A^-1 B
        # the LESP's change per unit shed: LESP = unshed - sensitivity @ shed (cfd.leading_edge.shed_strengths)
        sensitivity = np.array([w @ response[r] for w, r in zip(h, rings)]) + np.diag(t)
        # A strip sheds only where its shed vorticity can hold its LESP. Its authority, the LESP change its shed
        # vorticity makes over the one it would make leaving the first panel's bound vorticity alone, depends on the
        # lattice: on the LDVM case's 2-D strip 0.74, 0.60, 0.36 and 0.20 on 6, 12, 24 and 48 chordwise panels (the
        # first panel's weight grows as the panel shrinks), 0.73 inboard on the bird wing's 6 and 0.35-0.48 at its
        # three tip strips, down to 0 and below at the narrow tip strips of a tapered wing, whose leading-edge vortex
        # is the tip vortex's. So a strip is able when its authority is positive and at least MIN_SHED_AUTHORITY of
        # its surface's median strip's (until 2026-12-24, of 1: a 2-D strip of 24 panels then never shed, a review).
        authority = np.divide(np.diag(sensitivity), t, out=np.zeros(len(strips)), where=t > 0.0)
        surface = np.array([k for k, _ in strips])
        typical = np.array([np.median(authority[surface == k]) for k in surface])
        able = (authority > 0.0) & (authority >= MIN_SHED_AUTHORITY * typical)
        sign = np.where(now < 0.0, -1.0, 1.0)
        shedding = over(now) & able
        shed = np.zeros(len(strips))
        gamma = gamma0
        # All joins and leaves at once, then (should that cycle, as it can for strongly coupled strips) the first
        # violated strip alone per pass (Murty's least-index rule, finite for P-matrices); the state after the last
        # pass is kept either way.
        for n_pass in range(4 * len(strips) + 2):
            s = np.flatnonzero(shedding)
            shed = np.zeros(len(strips))
            if s.size:
                shed[s] = shed_strengths(unshed[s], sensitivity[np.ix_(s, s)], sign[s] * crit)
            gamma = gamma0 - response @ shed
            now = lesp_of(gamma, tied0 + shed)
            violation = np.where(over(now) & ~shedding & able, np.abs(now) - crit, 0.0)  # should join
            violation = np.where(shedding & (shed * sign < 0.0), np.abs(shed) * t, violation)  # should leave
            if not violation.any():
                break
            change = violation > 0.0
            if n_pass >= 2 * len(strips):
                change = np.arange(len(strips)) == np.argmax(change)  # the first violated strip
            join = change & ~shedding
            sign[join] = np.where(now[join] < 0.0, -1.0, 1.0)
            shedding = shedding ^ change
        for (k, j), value, high, can in zip(strips, shed, over(now), able):
            sheets[k].shed[j] = value
            sheets[k].tied[j] += value
            sheets[k].unable[j] = high and not can
        return gamma

    def _bound_velocity(self, targets, lattices, strengths, sheets, sheet_strengths, far=None):
        """Velocity [m/s] at points on the surfaces (bound-segment midpoints, the leading edge) of every lattice
        and sheet: the wings with the exact kernel (a segment induces nothing on its own midpoint; the TE row's
        spanwise strength belongs to the wing part), their wakes and leading-edge sheets with the wake's core.
        ``far``: per lattice, the velocity at ``targets`` of its known wake beyond the newest row
        (:meth:`_known_far_wake`), or None where it has none; the rest of the wake (the Kutta-tied ring, the newest
        row) is summed here. Without ``far`` the whole wake is."""
        opt, mirror = self.options, self.options.symmetry
        v = np.zeros_like(targets)
        for lat, (_, g_s, g_c), v_far in zip(lattices, strengths, far or [None] * len(lattices)):
            n_wing = (lat.nc + 1) * lat.n_cols
            v += lattice_velocity_exact(targets, *lat.rows(0, lat.nc + 1), g_s[:n_wing], g_c[:n_wing], lat.n_cols,
                                        mirror)
            if lat.tied:
                first = lat.nc * lat.n_cols
                stop = None if v_far is None else lat.nc + 3  # the trailing edge's row, the newest and the next
                end = None if stop is None else stop * lat.n_cols
                g_s_wake = g_s[first:end].copy()
                g_s_wake[:lat.n_cols] = 0.0
                if v_far is not None:
                    g_s_wake[2 * lat.n_cols:] = 0.0  # the next row's spanwise segments are the far part's
                    v += v_far
                v += _wake_velocity(targets, lat.rows(lat.nc, stop), g_s_wake, g_c[first:end], lat.n_cols, opt,
                                    lat.age[lat.nc:stop], lat.core_span[first:end], lat.core_chord[first:end])
        for sheet, g in zip(sheets, sheet_strengths):
            if g is not None:
                v += self._sheet_velocity(targets, sheet, g)
        return v

    def _known_far_wake(self, k: int, lat: _Lattice, wake_gamma: np.ndarray, sheet) -> _FreeField:
        """Surface k's known wake beyond its newest row: the segments from its second vertex row on (lattice rows
        nc + 2..), with the strengths and cores of the solve's sums (the newest row moves with the trailing edge; these
        do not). Without a leading-edge sheet (its reconnection sets the wake's strengths from the wing's chord) and
        a wake clearance (which moves wake vertices off the wing as it is now), they are those of the committed wake
        in every solve of a step, which then share one field: its regularisation and treecode moments made once."""
        opt = self.options
        kept = sheet is None and not (opt.wake_clearance > 0.0 and opt.wake == "free")
        if kept and k in self._far_wakes:
            return self._far_wakes[k]
        n = lat.n_cols
        g_s, g_c = lattice_strengths(wake_gamma, n)
        field = _FreeField(lat.rows(lat.nc + 2), g_s[n:], g_c[n:], n, opt, lat.age[lat.nc + 2:],
                           lat.known_core_span[n:])
        if kept:
            self._far_wakes[k] = field
        return field

    def _sheet_velocity(self, targets, sheet, g):
        """Velocity [m/s] of a leading-edge sheet with segment strengths ``g`` at points on or near the surfaces: its
        segments on the bound row with the exact kernel (bound vorticity), the rest with the wake's core."""
        bound = sheet.bound_row
        g_free = g[0].copy()
        g_free[bound] = 0.0
        return (_wake_velocity(targets, (sheet.x, sheet.y, sheet.z), g_free, g[1], sheet.n_cols, self.options,
                               sheet.field_age, sheet.core_span, sheet.core_chord)
                + lattice_velocity_exact(targets, sheet.x[bound], sheet.y[bound], sheet.z[bound], g[0][bound],
                                         np.zeros(sheet.n_cols), sheet.n_cols, self.options.symmetry)
                + self._rung_velocity(targets, sheet))

    def _rung_velocity(self, targets, sheet):
        """Velocity [m/s] of a leading-edge sheet's reconnection rungs (_Sheet.reconnect) at ``targets``, their
        segments free (the wake's core); 0 without them."""
        if sheet.rungs is None:
            return np.zeros_like(targets)
        points, gamma, age, core = sheet.rungs
        flat = points.reshape(-1, 3)
        xyz = tuple(np.ascontiguousarray(flat[:, k]) for k in range(3))
        return _wake_velocity(targets, xyz, *lattice_strengths(gamma, sheet.n_cols), sheet.n_cols, self.options, age,
                              core)

    def _leading_edge_suction(self, x, suction, pf, area, vf):
        """The leading-edge suction of the strips that shed, ``suction`` (ns,) per unit span [N/m] (thin-airfoil
        theory's with the held LESP; cfd.panel_loads), at a surface's leading edge (vertices ``x``) along its first
        panels' forward chordwise direction: added in place to the first panel row's forces and to the leading-edge
        vertices' loads. Returns its (force, moment), the mirror image included with symmetry."""
        opt = self.options
        mid = 0.5 * (x[0, :-1] + x[0, 1:])
        span = x[0, 1:] - x[0, :-1]
        normal = area[0] / np.linalg.norm(area[0], axis=-1)[:, None]
        forward = 0.5 * (x[0, :-1] + x[0, 1:] - x[1, :-1] - x[1, 1:])
        forward -= np.einsum("ij,ij->i", forward, normal)[:, None] * normal
        forward /= np.linalg.norm(forward, axis=-1)[:, None]
        width = np.linalg.norm(span - np.einsum("ij,ij->i", span, forward)[:, None] * forward, axis=-1)
        f = (suction * width)[:, None] * forward
        pf[0] += f  # in the panel's plane: no pressure jump (dp)
        vf[0, :-1] += 0.5 * f
        vf[0, 1:] += 0.5 * f
        ref = np.asarray(opt.moment_reference, dtype=float)
        force, moment = f.sum(axis=0), np.cross(mid - ref, f).sum(axis=0)
        if opt.symmetry:
            image = np.array([1.0, -1.0, 1.0])
            force = force + image * f.sum(axis=0)
            moment = moment + np.cross(image * mid - ref, image * f).sum(axis=0)
        return force, moment

    def _carried(self, rows, dt, lattices, strengths, sheets, sheet_strengths):
        """Free vertex rows (a list of (r, c, 3) arrays) after the step dt: moved with the local velocity (free wake;
        every segment through the core, since a rolled-up wake may pass close to the wing, eq. 13.121) or with the
        freestream (prescribed)."""
        vinf = np.asarray(self.options.freestream, dtype=float)
        if self.options.wake != "free":
            return [r + dt * vinf for r in rows]
        v = self._free_velocity(np.concatenate([r.reshape(-1, 3) for r in rows]), lattices, strengths, sheets,
                                sheet_strengths)
        parts = np.split(v, np.cumsum([r.shape[0] * r.shape[1] for r in rows])[:-1])
        return [r + dt * (p.reshape(r.shape) + vinf) for r, p in zip(rows, parts)]

    def _free_velocity(self, targets, lattices, strengths, sheets, sheet_strengths):
        """Velocity [m/s] induced at free points (m, 3) by every lattice and leading-edge sheet, all segments with the
        wake's core."""
        opt = self.options
        v = np.zeros_like(targets)
        if targets.shape[0] == 0:
            return v
        for lat, (_, g_s, g_c) in zip(lattices, strengths):
            v += _wake_velocity(targets, lat.rows(0), g_s, g_c, lat.n_cols, opt, lat.age, lat.core_span, lat.core_chord)
        for sheet, g in zip(sheets, sheet_strengths):
            if g is not None:
                v += _wake_velocity(targets, (sheet.x, sheet.y, sheet.z), *g, sheet.n_cols, opt, sheet.field_age,
                                    sheet.core_span, sheet.core_chord)
                v += self._rung_velocity(targets, sheet)
        return v

    def induced_velocity(self, points) -> np.ndarray:
        """Velocity [m/s] (m, 3) that the last :meth:`solve` (until :meth:`commit`) induces at ``points`` (m, 3):
        every surface's bound rings with the solved strengths and its wake (images included with symmetry), all
        segments with the wake's core (points off the lattices: e.g. the downwash where a tail would be); the
        leading-edge sheets too."""
        if self._pending is None:
            raise RuntimeError("induced_velocity() needs a solve() first (and no commit() since)")
        p = self._pending
        return self._free_velocity(np.asarray(points, dtype=float).reshape(-1, 3), p.lattices, p.strengths, p.sheets,
                                   p.sheet_strengths)

    def commit(self) -> None:
        """Accept the last :meth:`solve`: its ring strengths enter the circulation history, the
        trailing-edge strength is shed and the wake convected by the step's dt (free: with the
        local velocity; prescribed: with the freestream), the leading-edge sheets (their tied rings
        now free) and the leading edges with it, and the time advances."""
        pending = self._pending
        if pending is None:
            raise RuntimeError("commit() needs a solve() first")
        opt = self.options
        dt, lattices, strengths, surfaces, sheets, sheet_strengths = pending
        wake_rows = [lat.points[lat.nc:] for lat in lattices]
        moved_wake = self._carried(wake_rows, dt, lattices, strengths, sheets, sheet_strengths)
        for surf, lat, (g_bound, _, _), x_surface, wp, new_points, sheet in zip(
                self.surfaces, lattices, strengths, surfaces, wake_rows, moved_wake, sheets):
            # stored without the leading-edge sheet's reconnection offset (_Sheet.reconnect), the wake's too
            g_bound = g_bound if sheet is None else sheet.stored_wing(g_bound)
            surf.gamma_history.append(g_bound.copy())
            if len(surf.gamma_history) > 2:
                del surf.gamma_history[0]
            new_gamma = np.concatenate([g_bound[-1:], surf.wake_gamma], axis=0) if lat.tied else surf.wake_gamma
            new_age = lat.age[lat.nc:] + dt  # of the trailing edge's row (now the newest wake row) and the wake
            if opt.max_wake_rows is not None and new_gamma.shape[0] > opt.max_wake_rows:
                new_gamma = new_gamma[:opt.max_wake_rows]
                new_points = new_points[:opt.max_wake_rows + 1]
                new_age = new_age[:opt.max_wake_rows + 1]
            surf.wake_points = new_points
            surf.wake_gamma = new_gamma
            surf.wake_age = new_age
            surf.wake_before = wp[:new_points.shape[0]].copy()  # row by row: where each row was before the step
            surf.vertices_before = x_surface.copy()
        if opt.lesp_critical is not None:
            self._commit_sheets(dt, surfaces, lattices, strengths, sheets, sheet_strengths)
        self._pending = None
        self._far_wakes.clear()
        self.time += dt
        self.steps += 1

    def _commit_sheets(self, dt, surfaces, lattices, strengths, sheets, sheet_strengths):
        """The leading-edge sheets after the step (commit()): their free rows and the leading edge carried by the
        flow (the next step's shed row starts from where the leading edge's air goes: around it, where the flow
        separates), in a call of their own (the trailing-edge wake's call is the attached flow's); the tied rings
        become free; rings that carry nothing are compacted away (cfd.leading_edge.compact_sheet)."""
        opt = self.options
        sheet_rows = [np.concatenate([sheet.points[:-1], x[:1]]) if sheet is not None else x[:1]
                      for sheet, x in zip(sheets, surfaces)]
        moved_sheets = self._carried(sheet_rows, dt, lattices, strengths, sheets, sheet_strengths)
        for surf, sheet, rows, moved in zip(self.surfaces, sheets, sheet_rows, moved_sheets):
            if sheet is None:
                gamma, age = np.zeros((0, surf.ns)), np.zeros(1)
            else:
                gamma, age = sheet.natural(), sheet.age
            keep_rows, keep_rings = compact_sheet(gamma)
            if opt.max_wake_rows is not None and keep_rings.shape[0] > opt.max_wake_rows:
                keep_rings = keep_rings[-opt.max_wake_rows:]
                keep_rows = keep_rows[-(opt.max_wake_rows + 1):]
            # A ring dropped from the old end (truncation) takes its vortex lines with it: its strength, the
            # circulation shed before it, comes off every ring of the chain it closed (the sheet's, the wing's, the
            # wake's) instead of staying behind, lumped into the new oldest ring's far segment.
            first = int(keep_rings[0]) if keep_rings.size else gamma.shape[0]
            dropped = gamma[first - 1] if first > 0 else np.zeros(surf.ns)
            surf.lev_points = moved[keep_rows]
            surf.lev_gamma = gamma[keep_rings] - dropped
            surf.lev_age = (age + dt)[keep_rows]
            surf.lev_before = rows[keep_rows].copy()
            surf.lev_shed = np.zeros(surf.ns) if sheet is None else sheet.shed.copy()
            if np.any(dropped != 0.0):
                surf.wake_gamma = surf.wake_gamma - dropped
                surf.gamma_history = [g - dropped for g in surf.gamma_history]


class _Pending(NamedTuple):
    """What commit() needs of the last solve: the step, the lattices, their segment strengths, the surfaces'
    vertices, and the leading-edge sheets (None where there is none) with their segment strengths (None where they
    carry nothing)."""

    dt: float
    lattices: list
    strengths: list
    surfaces: list
    sheets: list
    sheet_strengths: list


def tied_ring_estimate(trailing_edge: np.ndarray) -> np.ndarray:
    """The Kutta-tied ring's strengths (ns,) [m^2/s] estimated before a solve from the trailing-edge rings of the last
    steps ``trailing_edge`` (k >= 1, ns), newest first (the known wake's rings w0, w1: they were shed from there): the
    trailing-edge ring g_TE extrapolated from the last two steps, 2 w0 - w1 (w0 after the first step).

    For the cores of the tied ring's segments, which Lamb-Oseen with Squire's eddy viscosity grows with |Gamma|: they
    must be known before the solve finds g_TE, and the newest wake row's spanwise segment, of net strength w0 - g_TE
    (the vorticity the trailing edge sheds in the step; with the estimate w1 - w0, that shed in the step before), is
    split between the tied ring's far segment (influence matrix) and the known wake's part (right-hand side): one
    vortex, one core (_Lattice.core_span)."""
    if trailing_edge.shape[0] < 2:
        return trailing_edge[0].copy()
    return 2.0 * trailing_edge[0] - trailing_edge[1]


def _grows_cores(opt: UVLMOptions) -> bool:
    return opt.core_viscosity > 0.0 or opt.core_eddy_coefficient > 0.0


def _wake_velocity(points, xyz, g_span, g_chord, n_cols, opt: UVLMOptions, age: np.ndarray,
                   core_span: np.ndarray | None = None, core_chord: np.ndarray | None = None) -> np.ndarray:
    """Velocity [m/s] at ``points`` of a lattice with the wake's core on every segment (:class:`_FreeField`)."""
    return _FreeField(xyz, g_span, g_chord, n_cols, opt, age, core_span, core_chord).velocity(points)


class _FreeField:
    """A lattice of free segments, the wake's core on every one (grown with the rows' ``age`` and, by Squire's eddy
    viscosity, with the segments' ``core_span`` and ``core_chord`` strengths, ``g_span`` and ``g_chord`` if None, when
    the options say so), whose velocity may be asked for at several sets of points: its regularisation is made once,
    its treecode moments at the first sum that uses them. A sum is the treecode's when ``opt.far_field_theta`` > 0 and
    the call is large (TREE_MIN_PAIRS), else the direct sum, in one thread for small calls (PARALLEL_MIN_PAIRS)."""

    def __init__(self, xyz, g_span, g_chord, n_cols, opt: UVLMOptions, age: np.ndarray,
                 core_span: np.ndarray | None = None, core_chord: np.ndarray | None = None):
        self.xyz, self.g_span, self.g_chord, self.n_cols = xyz, g_span, g_chord, n_cols
        self.mirror, self.theta = opt.symmetry, opt.far_field_theta
        if _grows_cores(opt):
            self.eps = aged_regularisation(*xyz, n_cols, opt.core_radius, age,
                                           g_span if core_span is None else core_span,
                                           g_chord if core_chord is None else core_chord, opt.core_viscosity,
                                           opt.core_eddy_coefficient)
        else:
            self.eps = lattice_regularisation(*xyz, n_cols, 0, opt.core_radius, opt.core_radius)
        self._tree = None

    def velocity(self, points) -> np.ndarray:
        """Velocity [m/s] (m, 3) at ``points`` (m, 3), the mirror image included with symmetry."""
        xyz, g_span, g_chord, n_cols, mirror = self.xyz, self.g_span, self.g_chord, self.n_cols, self.mirror
        pairs = points.shape[0] * xyz[0].shape[0] * (2 if mirror else 1)
        with parallel_chunksize(1):  # dynamic scheduling of the point chunks (cfd.biot_savart.CHUNK)
            if self.theta > 0.0 and pairs > TREE_MIN_PAIRS:
                if self._tree is None:
                    self._tree = lattice_tree(*xyz, g_span, g_chord, n_cols)
                return regularised_tree_velocity(points, *xyz, g_span, g_chord, *self.eps, n_cols, mirror, self.theta,
                                                 self._tree)
            if pairs > PARALLEL_MIN_PAIRS:
                return regularised_velocity(points, *xyz, g_span, g_chord, *self.eps, n_cols, mirror)
        return regularised_velocity_serial(points, *xyz, g_span, g_chord, *self.eps, n_cols, mirror)
