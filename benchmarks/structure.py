"""Timings of the beam solver (structure/): prints one JSON object.

- assembly of a 2,000-element wing skeleton (build_model: element matrices, sparse K and M);
- one Newmark step of a 600-DOF cantilever after factorisation (plain, and in the flapping frame);
- the first 10 modes of a 6,000-DOF skeleton (ARPACK shift-invert).

Targets (issue 4): assembly < 0.5 s, step < 0.2 ms, 10 modes < 1 s.  Each figure is the best of
several repeats (the least disturbed by other load).  BLAS runs single-threaded unless
OPENBLAS_NUM_THREADS is set: the solvers here are sparse and threads only add overhead.

Run: .venv/bin/python benchmarks/structure.py
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

# this file is named like the package it times: keep its folder off the import path
sys.path = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from cfd.kinematics import WingKinematics  # noqa: E402
from structure.frame import PrescribedFrame, frame_operators  # noqa: E402
from structure.modal import solve_modes  # noqa: E402
from structure.model import ElementProperties, build_model  # noqa: E402
from structure.newmark import Newmark  # noqa: E402
from structure.sections import Material, circular  # noqa: E402

CARBON = Material(E=1.2e11, G=5e9, density=1600.0)


def wing_skeleton(elements_per_rod: int, battens: int):
    """A spar along y plus `battens` battens from spar nodes to an elliptic trailing edge, shared nodes."""
    s, c = 0.25, 0.12
    spar_n = elements_per_rod
    nodes = [np.array([0.0, s * k / spar_n, 0.0]) for k in range(spar_n + 1)]
    elements = [(k, k + 1) for k in range(spar_n)]
    group = [0] * spar_n
    for b in range(battens):
        k0 = int(round(spar_n * b / battens))
        start = nodes[k0]
        y_end = min(start[1] + 0.3 * s * (1 - b / battens) + 0.02, 0.98 * s)
        end = np.array([-c * np.sqrt(1 - (y_end / s) ** 2), y_end, 0.0])
        prev = k0
        for k in range(1, elements_per_rod + 1):
            nodes.append(start + (end - start) * k / elements_per_rod)
            elements.append((prev, len(nodes) - 1))
            group.append(1)
            prev = len(nodes) - 1
    nodes = np.array(nodes)
    props = ElementProperties.from_sections(
        [circular(2e-3, 0.3), circular(1e-3, 0.3)], [CARBON, CARBON], np.array(group)
    )
    return nodes, np.array(elements), props


def best(func, repeats: int) -> float:
    """Best wall-clock time of `repeats` calls (s)."""
    return _best(func, repeats)[0]


def _best(func, repeats: int) -> tuple[float, float]:
    """Best wall-clock and best process CPU time of `repeats` calls (s); CPU time is the fairer figure
    while other processes share the cores (single-threaded code: equal on a quiet machine)."""
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        func()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return min(wall), min(cpu)


def main() -> None:
    out: dict = {"python": platform.python_version(), "load_average_1min": os.getloadavg()[0]}

    # 1. assembly, 2,000 elements (spar of 100 + 19 battens of 100)
    nodes, elements, props = wing_skeleton(100, 19)
    skin = np.full(len(nodes), 1e-5)
    build = lambda: build_model(nodes, elements, props, node_mass=skin, clamped=[0])  # noqa: E731
    build()  # warm-up (imports, caches)
    model = build()
    wall, cpu = _best(build, 5)
    out["assembly"] = {"elements": int(len(elements)), "dof": int(model.free.size), "seconds": wall, "cpu_seconds": cpu, "target_s": 0.5}
    out["frame_operators_2000_elements_s"] = best(lambda: frame_operators(model), 3)

    # 2. Newmark step, 600 DOF: cantilever of 100 elements, 101 nodes, root clamped
    y = np.linspace(0.0, 0.25, 101)
    rod = build_model(np.column_stack([0 * y, y, 0 * y]), np.column_stack([np.arange(100), np.arange(1, 101)]),
                      ElementProperties.uniform(100, circular(2e-3, 0.3), CARBON), clamped=[0])
    loads = np.zeros((rod.n_nodes, 6))
    loads[-1, 2] = 1e-3
    integ = Newmark.for_model(rod, dt=1e-4)
    steps = 2000
    for _ in range(50):
        integ.step(loads)
    wall, cpu = _best(lambda: [integ.step(loads) for _ in range(steps)], 5)
    flap = Newmark.for_model(rod, dt=1e-4, motion=PrescribedFrame(WingKinematics.sinusoid(10.0, np.radians(35)).pose, gravity=(0, 0, 9.81)))
    per_flap_step = best(lambda: [flap.step(loads) for _ in range(500)], 3) / 500
    out["newmark_step"] = {
        "dof": int(rod.free.size),
        "seconds": wall / steps,
        "cpu_seconds": cpu / steps,
        "target_s": 2e-4,
        "flapping_frame_seconds": per_flap_step,
        "flapping_frame_bandwidth": int(flap._banded.kl),  # of the banded LU of the moving-frame step
    }

    # 3. 10 modes of a 6,000-DOF skeleton (spar of 100 + 9 battens of 100 -> 1,001 nodes)
    nodes, elements, props = wing_skeleton(100, 9)
    big = build_model(nodes, elements, props, node_mass=np.full(len(nodes), 1e-5), clamped=[0])
    modes = solve_modes(big.K_free, big.M_free, 10)
    wall, cpu = _best(lambda: solve_modes(big.K_free, big.M_free, 10), 3)
    out["modes"] = {
        "dof": int(big.free.size),
        "count": 10,
        "method": "sparse shift-invert (eigsh)",
        "seconds": wall,
        "cpu_seconds": cpu,
        "target_s": 1.0,
        "first_hz": float(modes.frequencies_hz[0]),
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
