"""The job store: every job's result kept in the results folder under the hash of its inputs, the moment it arrives.

A stage's many independent runs (the trim scan's flight points, the derivatives' perturbed
series: ``fsi.jobs.FlightJob``) go through :meth:`JobStore.map` instead of straight to the
executor. Each job is keyed by the SHA-256 of the job function's name, this version of fsi,
the stage's version, a digest of the solvers' source (:func:`code_digest`: a changed solver
makes new keys, never a stale reuse) and the job's ``fingerprint()`` (every case section a run
reads, the exact flight point, the geometry arrays); a result is written, atomically (fsi.store), to ``<results>/jobs/<key>.json``
as soon as its job completes, in whatever order the executor finishes them. So a stage
interrupted by a crash, Ctrl-C, a SIGKILL or a lost cluster computes, when it runs again,
only the jobs whose results are missing; and a job that fails is reported with its flight
point and its error, while the others' results are kept (the stage then fails, exit 1, naming
every failed job, and a rerun computes only those; a trim's scan may go on without a run that the case's physics
stopped: stability.trim.FailedRun).

Results are tuples of numbers (the job functions' cycle means), stored as JSON with every
float exact (Python's repr round-trips); a stored file that does not read back is computed
again. Files are never removed: each is a few hundred bytes, and a changed case makes new keys
beside the old ones (the results folder is fsi's own, fsi.store.claim_results_folder).
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Optional, Sequence

from . import __version__
from .errors import StageError
from .store import SELF_DIGEST, record_digest, refuse_link, self_digest_holds, to_jsonable, write_text

JOBS_FOLDER = "jobs"
"""The job store's folder inside a case's results folder."""


SOLVER_CODE = ("cfd", "structure", "coupling", "stability", "fsi.aero_runs", "fsi.fsi_runs", "fsi.jobs", "fsi.builders",
               "fsi.tables", "fsi.case")
"""The packages and modules whose source a run's result depends on (fsi.case: the physics defaults it owns and its
unit conversions, e.g. the default critical LESP, which a run's case holds only as resolved values)."""


@lru_cache(maxsize=1)
def code_digest() -> str:
    """SHA-256 of the source of SOLVER_CODE (every .py file of the packages), read once per process."""
    digest = hashlib.sha256()
    for name in SOLVER_CODE:
        spec = importlib.util.find_spec(name)
        if spec is None or spec.origin is None:
            continue
        origin = Path(spec.origin)
        files = sorted(origin.parent.rglob("*.py")) if origin.name == "__init__.py" else [origin]
        for path in files:
            digest.update(f"{name}:{path.relative_to(origin.parent)}:".encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def job_key(func: Callable, job: Any, stage_version: str = "") -> str:
    """The key of ``func(job)`` (module docstring)."""
    payload = {"function": f"{func.__module__}.{func.__qualname__}", "version": __version__, "stage": stage_version,
               "code": code_digest(), "job": job.fingerprint()}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _label(job: Any) -> str:
    """How a job is named to the user: its label(), else its repr."""
    return job.label() if hasattr(job, "label") else repr(job)


class JobsFailed(StageError):
    """Jobs of a stage failed: ``failures`` lists (job label, error message); the other jobs' results are stored.
    ``results``: every job's result in order, None for a failed one; ``errors`` the failed ones' messages by
    position, and ``stopped`` the positions of those a StageError ended (a run the case's physics or settings
    stopped, with its message; the others are internal errors or lost workers), for a caller that can do without
    some (a trim's scan: stability.trim.FailedRun)."""

    def __init__(self, failures: list[tuple[str, str]], total: int, results: Optional[list] = None,
                 errors: Optional[dict] = None, stopped: frozenset = frozenset()):
        self.failures, self.total = failures, total
        self.results, self.errors, self.stopped = results, errors or {}, frozenset(stopped)
        lines = "; ".join(message if label in message else f"the run at {label}: {message}" for label, message in failures)
        super().__init__(f"{len(failures)} of {total} runs failed ({lines}); the results of the other runs are kept "
                         "and a rerun computes only the failed ones")

    def __reduce__(self):
        return type(self), (self.failures, self.total, self.results, self.errors, self.stopped)


class JobStore:
    """Results of jobs under ``folder`` (module docstring); ``computed`` and ``reused`` count the jobs of the
    last :meth:`map`."""

    def __init__(self, folder: str | Path, stage_version: str = ""):
        self.folder = Path(folder)
        self.stage_version = stage_version
        self.computed = 0
        self.reused = 0

    def path(self, key: str) -> Path:
        return self.folder / f"{key}.json"

    def load(self, key: str) -> Optional[tuple]:
        """The stored result of ``key``, or None (absent, or a file that does not read back)."""
        try:
            data = json.loads(self.path(key).read_text())
            if not self_digest_holds(data):  # edited or damaged since it was written
                return None
            return tuple(data["result"])
        except (OSError, ValueError, KeyError, TypeError):
            return None

    def save(self, key: str, func: Callable, job: Any, result: Sequence) -> None:
        label = _label(job)
        record = {"result": list(result), "function": f"{func.__module__}.{func.__qualname__}", "job": label}
        record[SELF_DIGEST] = record_digest(record)
        refuse_link(self.folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        # NaN kept as NaN (a scatter after one cycle); the same conversion as the digest's
        write_text(self.path(key), json.dumps(to_jsonable(record, allow_nonfinite=True)) + "\n")

    def map(self, executor, func: Callable, jobs: Sequence, progress: Optional[Callable[[int], None]] = None,
            reuse: bool = True) -> list:
        """``func(job)`` of every job, in order: stored results reused (unless ``reuse`` is false: ``--force``), the
        missing ones computed on ``executor`` and stored as each arrives. Raises :class:`JobsFailed` after every job
        has run when any failed."""
        keys = [job_key(func, job, self.stage_version) for job in jobs]
        results: list = [self.load(key) if reuse else None for key in keys]
        missing = [k for k, result in enumerate(results) if result is None]
        self.reused = len(jobs) - len(missing)
        self.computed = 0
        if progress and self.reused:
            progress(self.reused)
        failures = []
        for index, result, error in executor.outcomes(func, [jobs[k] for k in missing]):
            k = missing[index]
            if error is not None:
                label = _label(jobs[k])
                failures.append((k, label, f"{type(error).__name__}: {error}" if not isinstance(error, StageError)
                                 else str(error), isinstance(error, StageError)))
                continue
            result = tuple(result)
            self.save(keys[k], func, jobs[k], result)
            results[k] = result
            self.computed += 1
            if progress:
                progress(1)
        if failures:
            failures.sort()
            raise JobsFailed([(label, message) for _, label, message, _ in failures], len(jobs), results,
                             {k: message for k, _, message, _ in failures},
                             frozenset(k for k, _, _, stage in failures if stage))
        return results
