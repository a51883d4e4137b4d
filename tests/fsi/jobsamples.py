"""Job functions and jobs for the job-store and executor tests (a plain module, importable by name in worker
processes and Dask workers: a job function pickles by reference)."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numba  # imported when the module is (a process pool's forkserver preloads the job function's module)


@dataclass(frozen=True)
class CountedJob:
    """A job whose every execution appends a line to ``log`` (so tests count executions across processes);
    it fails while the file ``fail_while`` exists, and kills its own process (a lost worker) the first time it
    runs when ``kill_once`` names a marker file not yet written."""

    value: float
    log: str
    fail_while: str = ""
    kill_once: str = ""
    seconds: float = 0.0  # how long the job takes

    def fingerprint(self) -> dict:
        return {"value": self.value.hex()}

    def label(self) -> str:
        return f"value = {self.value:g}"


def square(job: CountedJob) -> tuple[float, float]:
    with open(job.log, "a") as log:
        log.write(f"{job.value!r} {os.getpid()}\n")
    if job.kill_once and not Path(job.kill_once).exists():
        Path(job.kill_once).write_text("killed\n")
        os._exit(1)  # the worker dies mid-job, as a node lost to the cluster
    if job.seconds:
        time.sleep(job.seconds)
    if job.fail_while and Path(job.fail_while).exists():
        raise RuntimeError(f"cannot square {job.value:g} now")
    return job.value ** 2, -job.value


def executions(log) -> list[float]:
    """The values of every execution logged, in order."""
    path = Path(log)
    return [float(line.split()[0]) for line in path.read_text().splitlines()] if path.exists() else []


def compiled_sum(n: int) -> tuple[float, int]:
    """Compiles a kernel in the worker (a first run with a cold numba cache compiles there: numba then re-reads its
    environment) and runs it; returns its result and the worker's numba thread count."""

    @numba.njit
    def total(m):
        s = 0.0
        for k in range(m):
            s += k
        return s

    return total(n), numba.get_num_threads()


@numba.njit(cache=True)
def _recurrence(n: int) -> float:
    x = 0.0
    for _ in range(n):  # each step needs the last: no closed form for the compiler to take instead
        x = x * 0.999999999 + 1e-9
    return x


def long_compiled_call(args: tuple[str, int]) -> float:
    """Logs its start to ``args[0]`` (once its kernel is compiled), then runs a compiled loop of ``args[1]`` steps
    (about a nanosecond each): a worker that no signal handler reaches until the call returns."""
    log, steps = args
    _recurrence(10)
    with open(log, "a") as f:
        f.write(f"{os.getpid()}\n")
    return _recurrence(steps)
