"""``fsi batch``'s progress: cases and jobs done, and the time left, estimated from the jobs' own times.

Every job of every case goes through a :class:`CaseRuns`, the case's view of the batch's shared executor:
a stage computed as one job (fsi.pipeline.compute_stage) or one run of a ``parallel`` stage (the trim's
flight points, the derivatives' perturbations). Each job measures itself where it runs
(fsi.executor.Timed), so its time is its own, not its wait in the queue.

The time left is

    t_left = r * E_left / N,    r = (sum of the finished jobs' times) / (sum of their estimates),

where the estimates are fsi.resources' (to a factor of about 2 from the case alone: ``stage_seconds`` for
a stage, ``run_seconds`` for one run), E_left the estimated seconds of the stages not yet ended (a stage's
estimate less its jobs already finished, and at least the estimates of its jobs in flight: a derivatives
stage that refines its periodicity flies more runs than estimated; a stage found up to date leaves it, and
one that took fewer runs than estimated leaves its remainder when it ends) and N the executor's workers. So the estimate is made of
this machine's measured speed from the first finished job on, not of the cases finished so far. It assumes
that the N workers stay busy: a batch of few cases whose stages run one run at a time (a trim's steps)
finishes later than it says. Stages that fly no run (geometry, modes, stability, sweep) are estimated at 0.
"""

from __future__ import annotations

import sys
import threading
import time
from collections import defaultdict
from typing import Callable, Optional

from .executor import Executor, Timed
from .pipeline import PipelineObserver, compute_stage, default_stages, resolve_order
from .stages import REGISTRY
from .resources import run_seconds, stage_seconds

PRINT_EVERY_S = 5.0
"""Seconds between two progress lines while jobs finish (a case's end is always printed)."""


class BatchProgress:
    """Counts and estimates of a batch (module docstring), shared by the case threads; prints to stderr unless
    ``quiet``."""

    def __init__(self, cases: dict, stages: Optional[list[str]], workers: int, quiet: bool,
                 clock: Callable[[], float] = time.monotonic):
        self._lock = threading.Lock()
        self.clock, self.quiet, self.workers = clock, quiet, max(1, workers)
        self.start = clock()
        self.total = len(cases)
        self.estimates: dict[str, dict[str, float]] = {}
        self.run_estimate: dict[str, float] = {}
        for name, case in cases.items():
            try:  # the stages that apply, without plan_stages' checks (the case's pipeline makes them, and says why)
                order = [n for n in resolve_order(stages if stages is not None else default_stages(case))
                         if REGISTRY[n].applies(case)]
            except Exception:  # an estimate is never worth a failed batch
                order = []
            self.estimates[name] = stage_seconds(case, order)
            self.run_estimate[name] = run_seconds(case)
        self.credited: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))
        self.in_flight: dict[str, dict[str, float]] = defaultdict(lambda: defaultdict(float))  # their estimates
        self.ended: dict[str, set] = defaultdict(set)
        self.job_seconds = self.job_estimates = 0.0
        self.jobs_done = self.jobs_failed = self.cases_done = self.cases_failed = 0
        self._printed = None

    def seconds_left(self) -> Optional[float]:
        """The estimate of the time left [s] (module docstring), or None before a job with an estimate finished."""
        if self.job_estimates <= 0.0:
            return None
        left = sum(max(estimate - self.credited[name][stage], self.in_flight[name][stage], 0.0)
                   for name, stages in self.estimates.items() for stage, estimate in stages.items()
                   if stage not in self.ended[name])
        return self.job_seconds / self.job_estimates * left / self.workers

    def jobs_submitted(self, name: str, stage: str, count: int, estimate: float) -> None:
        """``count`` jobs of ``estimate`` seconds each of stage ``stage`` of case ``name`` sent to the executor."""
        with self._lock:
            self.in_flight[name][stage] += count * estimate

    def job_done(self, name: str, estimate: float, seconds: Optional[float], stage: str) -> None:
        """A job of case ``name`` finished (``seconds`` None: it failed)."""
        with self._lock:
            self.jobs_done += 1
            self.in_flight[name][stage] = max(0.0, self.in_flight[name][stage] - estimate)
            if seconds is None:
                self.jobs_failed += 1
            elif estimate > 0.0:
                self.job_seconds += seconds
                self.job_estimates += estimate
                self.credited[name][stage] += estimate
            now = self.clock()
            if self._printed is None or now - self._printed >= PRINT_EVERY_S:
                self._print(now)

    def stage_ended(self, name: str, stage: str) -> None:
        with self._lock:
            self.ended[name].add(stage)

    def case_done(self, name: str, state: str) -> None:
        with self._lock:
            self.cases_done += 1
            self.cases_failed += state != "done"
            self.ended[name].update(self.estimates.get(name, {}))
            self._print(self.clock())

    def line(self, now: float) -> str:
        elapsed = now - self.start
        left = self.seconds_left()
        if self.cases_done == self.total:
            estimate = "finished"
        else:
            estimate = "time left: known after the first run" if left is None else f"about {left:.0f} s left"
        return (f"[batch] {self.cases_done}/{self.total} cases done ({self.cases_failed} failed), {self.jobs_done} jobs "
                f"done ({self.jobs_failed} failed), {elapsed:.0f} s elapsed, {estimate}")

    def _print(self, now: float) -> None:
        self._printed = now
        if not self.quiet:
            print(self.line(now), file=sys.stderr, flush=True)


class CaseRuns(Executor, PipelineObserver):
    """One case's view of the batch's shared executor: its jobs go there, timed, and are counted by ``progress``;
    the case's pipeline tells it which stage is running (``observer=``)."""

    def __init__(self, shared: Executor, progress: BatchProgress, name: str):
        self.shared_executor, self.progress, self.name = shared, progress, name
        self.workers, self.local_cores = shared.workers, shared.local_cores
        self.stage = ""

    def outcomes(self, func, items):
        stage = self.stage
        estimate = (self.progress.estimates[self.name].get(stage, 0.0) if func is compute_stage
                    else self.progress.run_estimate[self.name])
        items = list(items)
        self.progress.jobs_submitted(self.name, stage, len(items), estimate)
        for index, timed, error in self.shared_executor.outcomes(Timed(func), items):
            result, seconds = (None, None) if error is not None else timed
            self.progress.job_done(self.name, estimate, seconds, stage)
            yield index, result, error

    def stage_started(self, name: str) -> None:
        self.stage = name

    def stage_ended(self, name: str, computed: bool) -> None:
        self.progress.stage_ended(self.name, name)
