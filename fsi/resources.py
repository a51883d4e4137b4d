"""What a case will ask of the machine, estimated from the case before anything runs (issue 12's size guard).

The UVLM's memory is dominated by its dense influence matrix and LU factors, 2 x 8 n^2 bytes for the n bound
panels it solves (the right halves with symmetry: wing and tail), and by the wake: per vertex row
(ns + 1) x 3 coordinates plus the regularisations, tree and scratch arrays of the velocity sums (taken as 10
doubles per vertex), kept for every step of the last cycle when ParaView frames are written. The run's
histories add 8 bytes per panel and step over max_cycles. A flexible wing whose skin moves with the lattice, or
whose strong coupling takes the air's apparent mass into its steps, keeps a dense step matrix of its skeleton per
phase of the cycle (8 n^2 bytes each, n = 6 per node). The figures are
upper bounds to about a factor 2; what matters is the order of magnitude against the machine's memory. They are
per run: local worker processes running several at once need that many times as much, and a run on a Dask
scheduler is checked against this machine's memory, not the workers' (neither is estimated).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from .executor import threads_per_worker, usable_cores

GIB = 1024**3
PAIRS_PER_S = 3.5e8
"""Segment-point pairs of the free wake's velocity sums per second, direct sum, 2 threads: measured on this project's
2-core machine (the 4 x 8, 6 x 12 and 8 x 24 standard runs of benchmarks/uvlm.py: 3.3e8, 3.7e8, 3.7e8)."""
TREE_SAVING = (0.56, 1573.0, 0.53)
"""Time of a treecode run over the direct sum's, r = 0.56 (W / 1573)^-0.53 for a wake of W vertices (one half) at
the run's end, at most 1: fitted to 0.56 (6 x 12 run above, W = 1573) and 0.22 (6 x 24, 120 steps per cycle, 3
cycles, W = 9025: 12.3 s against 56 s); 0.69 and 0.48 measured for the 4 x 8 and 8 x 24 runs, 0.68 and 0.40 by
the fit."""
COUPLED_COST = 4.5
"""Time of a coupled run over the rigid run's, on the high side (benchmarks/fsi.py on the flexible bird wing: 4.3
when it was set, 2.6-2.8 on 2026-12-24; a softer wing or a faster flight takes more sub-iterations per step)."""
THREAD_EXPONENT = 0.41
"""A run's time on t numba threads over its time on all of this machine's usable cores c is (c / t)^0.41: the rigid
bird wing's 8 derivative runs took 5.19 s one after the other on one thread and 3.91 s on two (docs/parallel.md: a
second thread gains 1.33 = 2^0.41). Every run of a stage on N local workers has c // N threads (fsi.executor), so
it is that much slower than the serial run the calibrations measure (a trial's fsi check on 2 workers estimated
half the wall time the stages took)."""
WARN_SECONDS = 60.0
"""Estimated stage time above which fsi check and fsi run say how long the case may take."""


@dataclass(frozen=True)
class Estimate:
    """Bytes of the largest arrays of a case's runs, by what drives them."""

    influence: float  # dense influence matrix and its LU factors
    wake: float  # wake vertices and the arrays of its velocity sums (every frame with vtk)
    histories: float  # per-step records of the run
    structure: float = 0.0  # a flexible wing's step matrices: dense when its skin moves with the lattice

    @property
    def total(self) -> float:
        return self.influence + self.wake + self.histories + self.structure


def _lattices(case) -> tuple[int, list[tuple[int, int]]]:
    """(copies the solver computes of each surface: 1 with mirror symmetry, else 2; (nc, ns) of the wing and the
    tail)."""
    w = case.wing
    surfaces = [(w.chordwise_panels, w.spanwise_panels)]
    if case.tail is not None:
        surfaces.append((case.tail.chordwise_panels, case.tail.spanwise_panels))
    return (1 if case.aero.symmetry else 2), surfaces


def memory_estimate(case) -> Estimate:
    """The :class:`Estimate` of one aero or fsi run of ``case``."""
    a = case.aero
    copies, surfaces = _lattices(case)
    bound = copies * sum(nc * ns for nc, ns in surfaces)
    cycles = a.cycles or a.max_cycles
    kept_cycles = min(cycles, a.wake_length_cycles) if a.wake_length_cycles is not None else cycles
    rows = a.steps_per_cycle * kept_cycles
    wake_vertices = copies * sum((rows + nc + 1) * (ns + 1) for nc, ns in surfaces)
    frames = a.steps_per_cycle if a.vtk else 1
    steps = a.steps_per_cycle * cycles
    return Estimate(influence=2.0 * 8.0 * bound**2, wake=8.0 * 10.0 * wake_vertices * frames,
                    histories=8.0 * bound * steps, structure=_structure_bytes(case))


def _skin_moves(structure) -> bool:
    """Whether the skin's mass moves with the lattice (through the dense transfer weights)."""
    return structure.skin_mass == "interpolated" and structure.skin_areal_density > 0.0


def _skeleton_dof(structure) -> float:
    """6 DOF per node of the skeleton, counted rod by rod (structure.skeleton.station_count)."""
    from structure.skeleton import station_count

    return 6.0 * station_count([rod.points for rod in structure.rods], [rod.elements for rod in structure.rods])


def _structure_bytes(case) -> float:
    """A flexible wing whose skin moves with the lattice ([structure] skin_mass = "interpolated") or whose strong
    coupling takes the air's apparent mass into the structure's steps ([coupling] added_mass = "apparent"): either
    couples every DOF of the skeleton (6 per node, counted rod by rod: structure.skeleton.station_count, which a rod's
    polyline vertices and the other rods' junctions raise above its elements + 1) through the transfer, so the moving
    frame's step matrix of every phase of the cycle is kept as a dense LU; the skin also puts the frame's 39 operator
    rows and M, K, C on the dense pattern, the air its apparent mass over the lattice's vertices."""
    st = case.structure
    skin = _skin_moves(st)
    air = case.coupling.scheme == "strong" and case.coupling.added_mass == "apparent"
    if st.model != "beam" or not (skin or air) or not st.rods:
        return 0.0
    dof = _skeleton_dof(st)
    # the apparent mass itself: (3 p)^2 for the p lattice vertices of a wing
    apparent = 8.0 * (3.0 * (case.wing.chordwise_panels + 1) * (case.wing.spanwise_panels + 1)) ** 2 if air else 0.0
    return 8.0 * dof**2 * (case.aero.steps_per_cycle + (39 + 3 if skin else 1)) + apparent


def machine_memory() -> float | None:
    """Physical memory of this machine [bytes], or None where the system does not say."""
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return None


def memory_problem(case, available: float | None = None) -> str | None:
    """Why ``case`` cannot run in this machine's memory (the estimate and the keys that drive it), or None."""
    available = machine_memory() if available is None else available
    if available is None:
        return None
    e = memory_estimate(case)
    if e.total <= 0.8 * available:
        return None
    parts = [("the influence matrix of the bound panels", e.influence,
              "wing.chordwise_panels x wing.spanwise_panels (and [tail]'s), aero.symmetry"),
             ("the wake", e.wake, "aero.steps_per_cycle x aero.wake_length_cycles x the spanwise panels, aero.vtk"),
             ("the histories", e.histories, "the panels x aero.steps_per_cycle x aero.max_cycles"),
             ("the skeleton's dense step matrices", e.structure,
              'the rods\' elements x aero.steps_per_cycle with structure.skin_mass = "interpolated" or '
              'coupling.added_mass = "apparent" ("nodes" and "none" keep them banded)')]
    worst = max(parts, key=lambda p: p[1])
    return (f"the runs would need about {e.total / GIB:.3g} GiB of memory, this machine has {available / GIB:.3g} GiB; "
            f"most of it ({worst[1] / GIB:.3g} GiB) is {worst[0]}, set by {worst[2]}")


MODES_DENSE_MATRICES = 4
"""Dense (free DOF)^2 matrices the modes stage holds at once when the skin's mass moves with the lattice (the full
and the free mass matrix, the spinning one's stiffness and the eigen-solver's copy)."""


def modes_memory_problem(case, available: float | None = None) -> str | None:
    """Why the modes stage of ``case`` cannot run in this machine's memory, or None: with the skin's mass moved with
    the lattice its mass matrix is dense (a rod of 10000 elements asked for 27 GiB in one allocation, an internal
    error, where `fsi check` had refused the coupled run; a hostile-file trial)."""
    available = machine_memory() if available is None else available
    st = case.structure
    if available is None or st.model != "beam" or not st.rods or not _skin_moves(st):
        return None
    dof = _skeleton_dof(st)
    need = MODES_DENSE_MATRICES * 8.0 * dof**2
    if need <= 0.8 * available:
        return None
    return (f"the modes stage would need about {need / GIB:.3g} GiB of memory for the skeleton's dense mass matrices "
            f"(the skin's mass moves with the lattice: structure.skin_mass = \"interpolated\"), this machine has "
            f"{available / GIB:.3g} GiB; fewer structure.rods[].elements, or skin_mass = \"nodes\" (sparse)")


TYPICAL_CYCLES = 4
"""Cycles a run to a periodic state takes on the bundled cases (3 rigid, 4 flexible): the estimate's count when
[aero] cycles is not fixed."""


def run_seconds(case, coupled: bool | None = None) -> float:
    """Estimate [s] of one aero (or coupled fsi) run of ``case`` on this kind of machine, to a factor of about 2: the
    free wake's velocity sums at its own vertices, sum over the steps of W(k)^2 segment-point pairs (W(k) the wake
    vertices after k steps, images included, capped by wake_length_cycles), at PAIRS_PER_S; a prescribed wake has none
    and costs the bound panels' sums only. Cycles: [aero] cycles, or TYPICAL_CYCLES of max_cycles when running until
    periodic (a run that needs max_cycles takes up to (max_cycles / 4)^3 times as long while the wake grows, linearly
    longer once wake_length_cycles caps it)."""
    a = case.aero
    copies, surfaces = _lattices(case)
    cycles = a.cycles or min(a.max_cycles, TYPICAL_CYCLES)
    steps = a.steps_per_cycle * cycles
    cap = steps if a.wake_length_cycles is None else min(steps, math.ceil(a.steps_per_cycle * a.wake_length_cycles))
    columns = copies * sum(ns + 1 for _, ns in surfaces)
    bound = copies * sum(nc * ns for nc, ns in surfaces)
    rows = min(steps, cap)
    # sum over k of min(k, cap)^2 columns^2 (the wake grows a row per step, then keeps its length)
    grow = rows * (rows + 1) * (2 * rows + 1) / 6.0
    pairs_wake = columns**2 * 2.0 * (grow + (steps - rows) * cap**2) if a.wake == "free" else 0.0
    # the bound panels' collocation points and segment midpoints (about 4 per panel) against the wake's segments
    pairs_bound = 4.0 * bound * columns * (rows * (rows + 1) / 2.0 + (steps - rows) * cap)
    seconds = (pairs_wake + pairs_bound) / PAIRS_PER_S + 5e-4 * steps
    if a.far_field_theta > 0.0 and a.wake == "free":
        ratio, vertices, power = TREE_SAVING
        seconds *= min(1.0, ratio * (max(cap + 1, 1) * columns / copies / vertices) ** -power)
    coupled = case.structure.model == "beam" if coupled is None else coupled
    return seconds * (COUPLED_COST if coupled else 1.0)


TAIL_BALANCE_RUNS = 3.5
"""Runs the tail incidence's balance of M = 0 takes per flight point the trim visits (stability.trim._TailBalance;
measured on cases/dove-flexible.toml: 5, 3, 3 and 3)."""


def _stage_runs(case, name: str) -> tuple[int, float]:
    """(runs in parallel batches, runs one after the other) of a stage that flies runs: trim its scan of
    [trim] scan_points and about six steps of the search after it (one flight unknown; each step with the tail
    incidence's balance when that is an unknown, measured 14 runs after the scan on cases/dove-flexible.toml),
    or five Newton steps of one run each after the Jacobian's first batch (two flight unknowns), at most
    [trim] max_evaluations runs in all; derivatives one run per perturbation, all in parallel."""
    if name in ("aero", "fsi"):
        return 0, 1.0
    if name == "trim" and case.trim is not None and not case.trim.given:
        t = case.trim
        flight = [u for u in t.unknowns if u != "tail_incidence"]
        if len(flight) == 1:
            parallel, sequential = t.scan_points, (4 * TAIL_BALANCE_RUNS if "tail_incidence" in t.unknowns else 6.0)
        else:
            parallel, sequential = len(t.unknowns) + 1, 5.0
        parallel = min(parallel, t.max_evaluations)
        return parallel, min(sequential, t.max_evaluations - parallel)
    if name == "derivatives" and case.derivatives is not None and not case.derivatives.all_given():
        d = case.derivatives
        return len(d.velocity_steps) + len(d.alpha_steps_deg) + len(d.pitch_rate_steps or []), 0.0
    return 0, 0.0


def stage_seconds(case, order: list[str], workers: int | None = None, local: bool = True) -> dict[str, float]:
    """Estimates [s] of the stages in ``order`` that fly runs (:func:`_stage_runs`; aero and fsi one run each): with
    ``workers`` None the work, the runs' seconds summed; else the wall time on that many workers, the parallel
    batches divided over them and the search's steps one after the other, each run on a worker's share of the cores
    (:data:`THREAD_EXPONENT`; a derivatives stage that refines its periodicity flies more runs, and longer ones, than
    estimated); ``local`` false: workers of a cluster, each on cores of its own (no slowdown)."""
    one = run_seconds(case)  # trim and derivatives fly coupled runs when the wing is a beam
    slower = worker_slowdown(workers) if local else 1.0
    out = {}
    for name in order:
        parallel, sequential = _stage_runs(case, name)
        if parallel == 0 and sequential == 0.0:
            continue
        run = run_seconds(case, coupled=False) if name == "aero" else one  # the aero stage flies the wing rigid
        batches = parallel if workers is None else math.ceil(parallel / max(1, workers))
        out[name] = run * (batches + sequential) * (slower if parallel else 1.0)  # aero and fsi run in the process
    return out


def worker_slowdown(workers: int | None) -> float:
    """A run's time on one of ``workers`` local processes over its time alone in this process (None or 1: 1), its
    threads a share of the usable cores (fsi.executor.threads_per_worker; :data:`THREAD_EXPONENT`), and more workers
    than cores sharing them."""
    if workers is None or workers <= 1:
        return 1.0
    cores, threads = usable_cores(), threads_per_worker(workers)
    return (threads_per_worker(1) / threads) ** THREAD_EXPONENT * max(1.0, workers * threads / cores)


def time_warning(case, order: list[str], workers: int = 1) -> str | None:
    """A note of how long the case may take when a stage is estimated above WARN_SECONDS, with the keys that drive
    it; None otherwise."""
    times = stage_seconds(case, order, workers, local=case.run.cluster is None)
    slow = {name: t for name, t in times.items() if t > WARN_SECONDS}
    if not slow:
        return None
    parts = ", ".join(f"{name} about {_duration(t)}" for name, t in slow.items())
    return (f"this case may take long (estimate, to a factor of about 2: {parts}); with a free wake a run's time grows "
            "as the cube of aero.steps_per_cycle x the cycles it runs (aero.cycles, or until periodic, up to "
            "aero.max_cycles) while the wake grows, linearly once aero.wake_length_cycles caps it, and as the square of "
            "the spanwise panels; the trim and derivatives runs divide over --workers")


def _duration(seconds: float) -> str:
    return f"{seconds:.0f} s" if seconds < 120 else f"{seconds / 60:.0f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"
