"""Benchmark of the whole study (issue 14's speed figures); prints JSON.

``fsi run`` of the bundled Dove cases, every stage at their default resolution, each as the README runs it (a
fresh ``fsi`` process, the case's ``[run] workers``), into a fresh results folder:

- ``flexible``: cases/dove-flexible.toml: wall time of the command and each stage's own ``wall_time_s``
  (target: under 5 minutes on 2 cores; moonshot 2 minutes);
- ``rerun``: the same command again with nothing changed (every stage up to date, the report kept; target
  under 5 s);
- ``rigid``: cases/dove-rigid.toml (target under 1 minute).

The numba kernels are compiled once beforehand (a tiny run), so the figures are those of a machine whose
kernel cache is warm, as after the first run anywhere. Run from the repository root:
``python benchmarks/pipeline.py [--out DIR] [--workers N]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _fsi(*args: str) -> float:
    """Wall time of one ``fsi`` command (a fresh interpreter, as a user runs it); its failure ends the benchmark."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "fsi.cli", *args], cwd=ROOT, capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f"fsi {' '.join(args)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return elapsed


def _stage_times(folder: Path) -> dict[str, float]:
    return {p.parent.name: round(json.loads(p.read_text())["wall_time_s"], 3) for p in sorted(folder.glob("*/summary.json"))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="results folder (default: a temporary one, removed afterwards)")
    parser.add_argument("--workers", type=int, help="--workers for fsi run (default: the case's [run] workers)")
    args = parser.parse_args()
    out = Path(args.out) if args.out else Path(tempfile.mkdtemp(prefix="fsi-pipeline-"))
    extra = ["--workers", str(args.workers)] if args.workers else []
    try:
        _fsi("run", "cases/rigid-flapping-wing.toml", "--out", str(out / "warmup"), "-q")  # compiles the kernels
        result = {"machine": {"cpu": platform.processor() or platform.machine(), "cores": os.cpu_count(),
                              "python": platform.python_version()}}
        for key, name in (("flexible", "dove-flexible"), ("rigid", "dove-rigid")):
            wall = _fsi("run", f"cases/{name}.toml", "--out", str(out), "-q", *extra)
            result[key] = {"case": f"cases/{name}.toml", "wall_s": round(wall, 2),
                           "stages_s": _stage_times(out / name)}
            if key == "flexible":
                result["rerun"] = {"case": f"cases/{name}.toml", "wall_s": round(_fsi(
                    "run", f"cases/{name}.toml", "--out", str(out), "-q", *extra), 2)}
        result["targets"] = {"flexible_s": 300, "flexible_moonshot_s": 120, "rerun_s": 5, "rigid_s": 60}
        result["met"] = {"flexible": result["flexible"]["wall_s"] < 300,
                         "flexible_moonshot": result["flexible"]["wall_s"] < 120,
                         "rerun": result["rerun"]["wall_s"] < 5, "rigid": result["rigid"]["wall_s"] < 60}
        print(json.dumps(result, indent=2))
    finally:
        if not args.out:
            shutil.rmtree(out, ignore_errors=True)


if __name__ == "__main__":
    main()
