"""What a case will ask of the machine, estimated from the case before anything runs (issue 12's size guard).

The UVLM's memory is dominated by its dense influence matrix and LU factors, 2 x 8 n^2 bytes for the n bound
panels it solves (the right halves with symmetry: wing and tail), and by the wake: per vertex row
(ns + 1) x 3 coordinates plus the regularisations, tree and scratch arrays of the velocity sums (taken as 10
doubles per vertex), kept for every step of the last cycle when ParaView frames are written. The run's
histories add 8 bytes per panel and step over max_cycles. The figures are upper bounds to about a factor 2;
what matters is the order of magnitude against the machine's memory. They are per run: local worker processes
running several at once need that many times as much, and a run on a Dask scheduler is checked against this
machine's memory, not the workers' (neither is estimated).
"""

from __future__ import annotations

import os
from dataclasses import dataclass

GIB = 1024**3


@dataclass(frozen=True)
class Estimate:
    """Bytes of the largest arrays of a case's runs, by what drives them."""

    influence: float  # dense influence matrix and its LU factors
    wake: float  # wake vertices and the arrays of its velocity sums (every frame with vtk)
    histories: float  # per-step records of the run

    @property
    def total(self) -> float:
        return self.influence + self.wake + self.histories


def memory_estimate(case) -> Estimate:
    """The :class:`Estimate` of one aero or fsi run of ``case``."""
    w, a = case.wing, case.aero
    copies = 1 if a.symmetry else 2
    surfaces = [(w.chordwise_panels, w.spanwise_panels)]
    if case.tail is not None:
        surfaces.append((case.tail.chordwise_panels, case.tail.spanwise_panels))
    bound = copies * sum(nc * ns for nc, ns in surfaces)
    cycles = a.cycles or a.max_cycles
    kept_cycles = min(cycles, a.wake_length_cycles) if a.wake_length_cycles is not None else cycles
    rows = a.steps_per_cycle * kept_cycles
    wake_vertices = copies * sum((rows + nc + 1) * (ns + 1) for nc, ns in surfaces)
    frames = a.steps_per_cycle if a.vtk else 1
    steps = a.steps_per_cycle * cycles
    return Estimate(influence=2.0 * 8.0 * bound**2, wake=8.0 * 10.0 * wake_vertices * frames,
                    histories=8.0 * bound * steps)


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
             ("the histories", e.histories, "the panels x aero.steps_per_cycle x aero.max_cycles")]
    worst = max(parts, key=lambda p: p[1])
    return (f"the runs would need about {e.total / GIB:.3g} GiB of memory, this machine has {available / GIB:.3g} GiB; "
            f"most of it ({worst[1] / GIB:.3g} GiB) is {worst[0]}, set by {worst[2]}")
