"""Benchmark of the coupled flexible wing (issue 10's speed figures); prints JSON.

On the flexible bird-wing case (cases/flexible-bird-wing.toml: 6 x 12 panels per wing, 40
steps per cycle, the bundled skeleton):

- ``aero_s``: the rigid aero stage's run (fsi.aero_runs.run_aero) to a periodic state;
- ``fsi_s``: the fsi stage's run (fsi.fsi_runs.run_fsi, [coupling] of the case: strong,
  IQN-ILS) to a periodic coupled state, and ``ratio`` = fsi_s / aero_s (target 3, moonshot 2);
  both are the fastest of ``--repeat`` runs made alternately (a shared machine's load comes and
  goes within seconds: single runs of the same code were measured 0.26 s and 0.39 s apart), all
  of them listed;
- ``coupling_fraction``: the time of the coupling itself (RBF transfer both ways, the
  structure's Newmark steps, snapshots, predictions) over the time of the fluid's solves,
  per step (target below 0.15); ``phase_setup_s`` is the part of the coupling's time that a run
  spends once, on the first step: the moving frame's step matrices of the cycle's phases, made
  and factorised together (structure.newmark), and ``coupling_fraction_steps`` the fraction
  without it (the run's other coupling time over its fluid time: what a run's fraction tends to
  as its cycles grow in number);
- ``iterations_per_step``: mean sub-iterations of the strong scheme (target 5 with IQN-ILS);
- ``periodic``: the periodic scheme's cycle iterations on the same case (target 6), or the
  reason it does not converge;
- ``derivatives``: the flexible derivatives stage's 8 coupled runs, serial and on
  ``--workers`` processes (wall times, and their ratio).

Run from the repository root: ``python benchmarks/fsi.py [--workers 2] [--skip-derivatives]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

CASE = ROOT / "cases" / "flexible-bird-wing.toml"


class Timer:
    """Accumulated wall time of wrapped methods."""

    def __init__(self):
        self.seconds = 0.0
        self.depth = 0
        self.wrapped = False

    def wrap(self, obj, name):
        method = getattr(obj, name)

        def timed(*args, **kwargs):
            if self.depth:
                return method(*args, **kwargs)
            self.depth += 1
            t0 = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                self.seconds += time.perf_counter() - t0
                self.depth -= 1

        setattr(obj, name, timed)
        self.wrapped = True


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip-derivatives", action="store_true")
    ap.add_argument("--skip-periodic", action="store_true")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each timing, the fastest reported")
    args = ap.parse_args()

    from coupling.beam import BeamStructure
    from coupling.fluid import FlappingWing
    from fsi.aero_runs import run_aero
    from fsi.builders import case_skeleton, wing_lattice
    from fsi.case import load_case, parse_case
    from fsi.executor import single_blas_thread
    from fsi.fsi_runs import run_fsi
    from structure.newmark import Newmark

    single_blas_thread()  # as fsi.pipeline does for the stages
    case = load_case(CASE)
    lattice = wing_lattice(case)
    skeleton = case_skeleton(case, lattice)
    out = {"machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                       "load_before": os.getloadavg()}, "case": str(CASE.relative_to(ROOT))}
    run_aero(case, wing_vertices=lattice)  # compiled kernels loaded: every timing below is warm
    run_fsi(case, skeleton, lattice=lattice)

    fluid_timer, coupling_timer, setup_timer = Timer(), Timer(), Timer()
    aero_times, fsi_times, fluid_s, coupling_s, setup_s = [], [], [], [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        rigid = run_aero(case, wing_vertices=lattice)
        aero_times.append(time.perf_counter() - t0)
        if not fluid_timer.wrapped:
            fluid_timer.wrap(FlappingWing, "solve")
            fluid_timer.wrap(FlappingWing, "commit")
            for name in ("advance", "velocity", "predict", "snapshot", "restore", "interface"):
                coupling_timer.wrap(BeamStructure, name)
            setup_timer.wrap(Newmark, "_prepare_period")  # within the coupling's time (the first step's)
        fluid_timer.seconds = coupling_timer.seconds = setup_timer.seconds = 0.0
        t0 = time.perf_counter()
        flexible = run_fsi(case, skeleton, lattice=lattice)
        fsi_times.append(time.perf_counter() - t0)
        fluid_s.append(fluid_timer.seconds)
        coupling_s.append(coupling_timer.seconds)
        setup_s.append(setup_timer.seconds)
    aero_s, fsi_s = min(aero_times), min(fsi_times)
    best = int(np.argmin(fsi_times))
    out["aero"] = {"seconds": aero_s, "all_seconds": aero_times, "cycles": rigid.cycles, "thrust": rigid.thrust,
                   "lift": rigid.lift}
    out["fsi"] = {"seconds": fsi_s, "all_seconds": fsi_times, "cycles": flexible.cycles, "thrust": flexible.thrust,
                  "lift": flexible.lift,
                  "scheme": flexible.scheme, "iterations_per_step": flexible.iterations.mean_iterations(),
                  "iterations_target": 5, "tip_deflection_amplitude": flexible.tip_deflection_amplitude,
                  "ratio": fsi_s / aero_s, "ratio_target": 3.0, "ratio_moonshot": 2.0,
                  "fluid_s": fluid_s[best], "coupling_s": coupling_s[best],
                  "coupling_fraction": coupling_s[best] / fluid_s[best], "coupling_fraction_target": 0.15,
                  "phase_setup_s": setup_s[best],
                  "coupling_fraction_steps": (coupling_s[best] - setup_s[best]) / fluid_s[best]}

    if not args.skip_periodic:
        data = tomllib.loads(CASE.read_text())
        data["coupling"]["scheme"] = "periodic"
        periodic_case = parse_case(data, CASE)
        t0 = time.perf_counter()
        try:
            p = run_fsi(periodic_case, skeleton, lattice=lattice)
            out["periodic"] = {"seconds": time.perf_counter() - t0, "cycle_iterations": p.cycles,
                               "cycle_iterations_target": 6, "converged": p.periodic}
        except Exception as error:  # the reason it fails is the figure
            out["periodic"] = {"seconds": time.perf_counter() - t0, "failed": str(error), "cycle_iterations_target": 6}

    if not args.skip_derivatives:
        # The derivatives stage's work: its 8 perturbed coupled runs (u- and w-series, two steps each way)
        # mapped over the executor as the stage maps them (the fit afterwards takes microseconds).
        import math

        from fsi.executor import make_executor
        from fsi.jobs import FlightJob, mean_forces

        U, alpha = case.flight.velocity, case.flight.angle_of_attack
        jobs = [FlightJob(case, U + du, alpha, 0.0, lattice, skeleton) for du in (-1.0, -0.5, 0.5, 1.0)]
        jobs += [FlightJob(case, U / math.cos(da), alpha + da, 0.0, lattice, skeleton, attitude=alpha)
                 for da in map(math.radians, (-2.0, -1.0, 1.0, 2.0))]
        times = {}
        for workers in (1, args.workers):
            executor = make_executor(workers)
            try:
                executor.map(mean_forces, jobs[:workers])  # workers started and warm, as after trim's scan
                t0 = time.perf_counter()
                executor.map(mean_forces, jobs)
                times[workers] = time.perf_counter() - t0
            finally:
                executor.close()
        out["derivatives"] = {"runs": len(jobs), "serial_s": times[1], f"workers_{args.workers}_s": times[args.workers],
                              "ratio": times[args.workers] / times[1]}
    out["machine"]["load_after"] = os.getloadavg()
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
