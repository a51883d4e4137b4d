"""Benchmark of the UVLM solver on the standard flapping case (issue 3); prints one JSON object.

Standard case: flat rectangular wing pair, semi-span 0.15 m, chord 0.08 m, U = 5 m/s,
alpha = 4 deg, rho = 1.225, phi = 30 deg sin(2 pi 10 Hz t) about the body x axis through
the root leading edge, uniform panels, 3 cycles of 40 steps, impulsive start, free wake,
no truncation. Each size is timed with the direct sum for the wake (theta = 0) and with the
treecode at --theta (default 0.5, the aero stage's default; cfd/treecode.py), with the change
of the mean forces it causes.

The machine's steal time (other virtual machines on the same host) is printed as a fraction
of the timed runs' CPU time: wall times from a shared host vary by 2x; the best of 3 is kept.

Run:  python benchmarks/uvlm.py [--panels 6x12 8x16] [--theta 0.5] [--profile] [--memory] [--cold]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time

import numpy as np

from cfd.biot_savart import lattice_strengths, lattice_velocity
from cfd.geometry import build_tail_lattice, build_wing_lattice
from cfd.kinematics import WingKinematics, freestream, wind_axes
from cfd.uvlm import UVLMOptions, UVLMSolver

# the physics settings of the bundled cases' [aero] defaults (fsi.case.aero owns them)
KP = dict(density=1.225, core_radius=1e-3, wake="free", shed_fraction=0.25, far_field_theta=0.0)
LESP_CORE = 0.01  # m: the core of the lesp run, about a step's travel (5 m/s / 400 steps per second = 12.5 mm)


def standard_run(nc: int, ns: int, cycles: int = 3, steps_per_cycle: int = 40, theta: float = 0.0,
                 tail: bool = False, suction_efficiency: float = 1.0, lesp_critical: float | None = None,
                 shedding: list | None = None, core_radius: float = KP["core_radius"]):
    """Run the standard case; returns (solver, mean lift, mean thrust over the last cycle). ``tail``: with a
    horizontal tail (4 x 4 panels per half, span 0.16 m, chord 0.05 m, root leading edge 0.25 m behind the wing's:
    issue 11's 'the tail adds at most 30 %'); ``suction_efficiency``: of the leading-edge suction kept;
    ``lesp_critical``: leading-edge shedding above it (cfd.leading_edge), the share of the wing's strips that shed
    at each step appended to ``shedding``; ``core_radius`` [m] of the wake's vortices."""
    wing = build_wing_lattice("rectangle", 0.15, 0.08, nc, ns, "uniform", "uniform")
    motion = WingKinematics.sinusoid(10.0, np.radians(30.0))
    alpha = np.radians(4.0)
    opt = UVLMOptions(freestream=freestream(5.0, alpha), density=1.225, core_radius=core_radius, wake="free", symmetry=True,
                      far_field_theta=theta, shed_fraction=0.25, suction_efficiency=suction_efficiency,
                      lesp_critical=lesp_critical,
                      # the case model's default with shedding (fsi.case.aero.LESP_RECONNECTION_CHORDS_DEFAULT)
                      lesp_reconnection_chords=None if lesp_critical is None else 1.0)
    surfaces = [(nc, ns)]
    tail_x = None
    if tail:
        tail_x = build_tail_lattice(0.08, 0.05, 0.05, 0.0, 4, 4) + np.array([-0.25, 0.0, 0.0])
        surfaces.append((4, 4))
    solver = UVLMSolver(surfaces, opt)
    dt = motion.period / steps_per_cycle
    forces = []
    for k in range(cycles * steps_per_cycle):
        x, v = motion.right_wing_state(wing, k * dt)
        xs, vs = ([x, tail_x], [v, np.zeros_like(tail_x)]) if tail else ([x], [v])
        result = solver.step(xs, vs, dt)
        forces.append(result.force)
        if shedding is not None:
            shedding.append(float(np.mean(result.leading_edge_shed[0] != 0.0)))
    f = np.array(forces[-steps_per_cycle:]).mean(axis=0)
    thrust_dir, lift_dir = wind_axes(alpha)
    return solver, float(f @ lift_dir), float(f @ thrust_dir)


def kernel_throughput(n_rows: int = 121, n_cols: int = 13, repeat: int = 5) -> float:
    """Segment-point evaluations per second of the solver's lattice kernel (mirror image counted).

    A wake-sized lattice (the standard case's after 3 cycles) evaluated at its own vertices.
    """
    rng = np.random.default_rng(0)
    i, j = np.meshgrid(np.arange(n_rows), np.arange(n_cols), indexing="ij")
    grid = np.stack([0.0125 * i, 0.0125 * j + 0.01, 0.01 * rng.random(i.shape)], axis=-1)
    flat = grid.reshape(-1, 3)
    xyz = tuple(np.ascontiguousarray(flat[:, k]) for k in range(3))
    g_s, g_c = lattice_strengths(rng.random((n_rows - 1, n_cols - 1)), n_cols)
    pts = flat + 0.003
    lattice_velocity(pts[:10], *xyz, g_s, g_c, n_cols, 0, 1e-3, 1e-3, True)
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        lattice_velocity(pts, *xyz, g_s, g_c, n_cols, 0, 1e-3, 1e-3, True)
        best = min(best, time.perf_counter() - t0)
    n_segments = n_rows * (n_cols - 1) + (n_rows - 1) * n_cols
    return 2.0 * len(pts) * n_segments / best


def _steal_ticks() -> tuple[int, int]:
    """(steal, busy) clock ticks of all CPUs from /proc/stat (Linux); (0, 0) elsewhere."""
    try:
        with open("/proc/stat") as f:
            v = [int(t) for t in f.readline().split()[1:]]
        return v[7], v[0] + v[1] + v[2] + v[7]
    except (OSError, IndexError, ValueError):
        return 0, 0


def _time_case(nc, ns, theta, **kw):
    t0 = time.perf_counter()
    solver, lift, thrust = standard_run(nc, ns, theta=theta, **kw)
    warm = time.perf_counter() - t0
    return {"panels": solver.n_panels, "wake_panels": solver.n_wake_panels, "warm_solve_s": warm,
            "time_per_step_s": warm / solver.steps, "mean_lift_N": lift, "mean_thrust_N": thrust,
            "leading_edge_panels": sum(s.lev_gamma.size for s in solver.surfaces) * (2 if solver.options.symmetry else 1)}


def _profile(nc, ns, theta):
    """Where the time goes: cProfile of one warm run, top entries by own time."""
    import cProfile
    import pstats
    import io
    pr = cProfile.Profile()
    pr.enable()
    standard_run(nc, ns, theta=theta)
    pr.disable()
    st = pstats.Stats(pr, stream=io.StringIO())
    total = sum(v[2] for v in st.stats.values())
    rows = sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:8]
    return {f"{k[2]} ({os.path.basename(k[0])})": round(v[2] / total, 3) for k, v in rows}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--panels", nargs="*", default=["6x12", "8x16"], help="chordwise x spanwise panels per wing")
    ap.add_argument("--theta", type=float, default=0.5, help="treecode opening ratio of the second timing (0: direct only)")
    ap.add_argument("--profile", action="store_true", help="add a cProfile breakdown of the first size (treecode)")
    ap.add_argument("--memory", action="store_true", help="add the peak memory of a 12x24, 10-cycle run (subprocess)")
    ap.add_argument("--cold", action="store_true", help="add the first step of a new process with an empty numba cache (compilation)")
    ap.add_argument("--_memory_child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args._memory_child:
        standard_run(12, 24, cycles=10, theta=0.5)
        print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0)
        return
    out = {"threads": int(os.environ.get("NUMBA_NUM_THREADS", os.cpu_count() or 1)),
           "load_average_1min": os.getloadavg()[0]}
    # First run in this process: JIT (or cache load) included.
    t0 = time.perf_counter()
    x0 = time.perf_counter()
    solver = UVLMSolver([(6, 12)], UVLMOptions(freestream=np.array([-5.0, 0, 0]), symmetry=True, **KP))
    wing = build_wing_lattice("rectangle", 0.15, 0.08, 6, 12)
    solver.step([wing], [np.zeros_like(wing)], 1e-3)
    out["first_step_s"] = time.perf_counter() - x0
    standard_run(6, 12, theta=args.theta)
    out["first_run_s"] = time.perf_counter() - t0
    cases = {}
    steal0 = _steal_ticks()
    for p in args.panels:
        nc, ns = (int(v) for v in p.lower().split("x"))
        for theta in sorted({0.0, args.theta}):
            best = min((_time_case(nc, ns, theta) for _ in range(3)), key=lambda r: r["warm_solve_s"])  # shared machines
            cases[f"{p} theta={theta:g}"] = best
        if args.theta > 0.0:
            direct, tree = cases[f"{p} theta=0"], cases[f"{p} theta={args.theta:g}"]
            tree["mean_lift_change"] = tree["mean_lift_N"] / direct["mean_lift_N"] - 1.0
            tree["mean_thrust_change"] = tree["mean_thrust_N"] / direct["mean_thrust_N"] - 1.0
    steal1 = _steal_ticks()
    # issue 11: the tail's and the suction efficiency's cost on the first size at --theta, best of 3 each, against
    # that size's own timing above (also the best of 3)
    nc, ns = (int(v) for v in args.panels[0].lower().split("x"))
    base = cases[f"{args.panels[0]} theta={args.theta:g}"]
    tail = min((_time_case(nc, ns, args.theta, tail=True) for _ in range(3)), key=lambda c: c["warm_solve_s"])
    suction = min((_time_case(nc, ns, args.theta, suction_efficiency=0.5) for _ in range(3)),
                  key=lambda c: c["warm_solve_s"])
    out["tail"] = {"seconds": tail["warm_solve_s"], "ratio": tail["warm_solve_s"] / base["warm_solve_s"],
                   "ratio_target": 1.3, "panels": tail["panels"]}
    out["suction_efficiency"] = {"seconds": suction["warm_solve_s"],
                                 "ratio": suction["warm_solve_s"] / base["warm_solve_s"]}
    # leading-edge shedding on (nearly) every strip at every step: a critical LESP of 0.01, with the vortex core the
    # model asks for (README: about a step's travel; with the standard 1 mm the sheet can blow up, docs/fidelity.md),
    # against the attached flow with the same core
    runs, attached = [], []
    for _ in range(3):
        share = []
        runs.append((_time_case(nc, ns, args.theta, lesp_critical=0.01, shedding=share, core_radius=LESP_CORE), share))
        attached.append(_time_case(nc, ns, args.theta, core_radius=LESP_CORE))
    lesp_case, share = min(runs, key=lambda c: c[0]["warm_solve_s"])
    reference = min(attached, key=lambda c: c["warm_solve_s"])
    out["lesp"] = {"seconds": lesp_case["warm_solve_s"], "attached_seconds": reference["warm_solve_s"],
                   "ratio": lesp_case["warm_solve_s"] / reference["warm_solve_s"], "ratio_target": 1.5,
                   "lesp_critical": 0.01, "core_radius": LESP_CORE, "share_of_strip_steps_shedding": float(np.mean(share)),
                   "leading_edge_panels": lesp_case["leading_edge_panels"],
                   # a run that blew up would time nothing meaningful: its means beside the attached run's
                   "mean_lift_N": lesp_case["mean_lift_N"], "mean_thrust_N": lesp_case["mean_thrust_N"],
                   "attached_mean_lift_N": reference["mean_lift_N"], "attached_mean_thrust_N": reference["mean_thrust_N"],
                   "finite": bool(abs(lesp_case["mean_lift_N"]) < 100.0 * abs(reference["mean_lift_N"]))}
    out["cpu_steal_fraction"] = (steal1[0] - steal0[0]) / max(1, steal1[1] - steal0[1])
    out["cases"] = cases
    out["kernel_evaluations_per_s"] = kernel_throughput()
    if args.profile:
        nc, ns = (int(v) for v in args.panels[0].lower().split("x"))
        out["profile_own_time_fraction"] = _profile(nc, ns, args.theta)
    if args.cold:
        import tempfile
        # a new process: imports, compilation (empty cache) or cache load, first step, whole standard run
        code = ("import time; t = time.perf_counter(); import numpy as np, sys; sys.path.insert(0, %r); "
                "import uvlm as b; from cfd.uvlm import UVLMSolver, UVLMOptions; "
                "w = b.build_wing_lattice('rectangle', 0.15, 0.08, 6, 12); "
                "s = UVLMSolver([(6, 12)], UVLMOptions(freestream=np.array([-5.0, 0, 0]), symmetry=True, **b.KP)); "
                "s.step([w], [0 * w], 1e-3); t1 = time.perf_counter(); b.standard_run(6, 12, theta=0.5); "
                "print(t1 - t, time.perf_counter() - t)") % os.path.dirname(os.path.abspath(__file__))
        with tempfile.TemporaryDirectory() as cache:
            env = dict(os.environ, NUMBA_CACHE_DIR=cache)
            cold = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
            warm = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env)
        first, total = (float(v) for v in cold.stdout.split())
        out["cold_cache_first_step_s"], out["cold_cache_first_run_s"] = first, total
        first, total = (float(v) for v in warm.stdout.split())
        out["warm_cache_new_process_first_step_s"], out["warm_cache_new_process_first_run_s"] = first, total
    if args.memory:
        res = subprocess.run([sys.executable, __file__, "--_memory_child"], capture_output=True, text=True, check=True)
        out["peak_memory_MB_12x24_10_cycles"] = float(res.stdout.strip().splitlines()[-1])
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
