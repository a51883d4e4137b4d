"""What a pipeline stage is, and what it sees while it runs.

A stage is a function of (resolved case, results of the stages it needs) that
returns its summary. The pipeline (fsi/pipeline.py) decides whether it must run:
its ``inputs_hash`` covers exactly the case sections it ``reads``, the hashes of
the stages it ``needs`` and its ``version``.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Iterable, Optional

from ..store import FAILURE_RECORD, STAGE_MARKER, file_digest, read_json, self_digest_holds

if TYPE_CHECKING:  # pragma: no cover
    from ..case import Case
    from ..executor import Executor


@dataclass(frozen=True)
class Stage:
    """A pipeline stage.

    name: the stage name (DESIGN.md §5).
    reads: case sections whose values enter the stage (and its hash).
    needs: stages whose results it consumes.
    version: bump when the stage's results change for the same inputs.
    func: run(ctx) -> summary dict (JSON-serialisable).
    applies: whether `fsi run` runs it for a case (e.g. only with a [dynamics] section).
    requirement: what the case needs for the stage to apply, a noun phrase (shown to the user when `applies` is false).
    parallel: its runs are independent jobs that it maps over the executor (``StageContext.map_jobs``: the trim
    scan, the derivatives' perturbations); a stage without runs of its own, or with one, is not.
    """

    name: str
    reads: tuple[str, ...]
    needs: tuple[str, ...]
    version: str
    func: Callable[["StageContext"], dict]
    applies: Callable[["Case"], bool] = lambda case: True
    requirement: str = ""
    parallel: bool = False
    uses: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """Files of a needed stage it reads, e.g. {"geometry": ("lattice.npz",)}: for that
    stage the hash covers the content of these files instead of the stage's inputs, so
    a change upstream that leaves them equal does not recompute this stage."""
    flexible_reads: tuple[str, ...] = ()
    """Case sections read in addition when the wing is flexible (structure.model = "beam"): the
    stage's runs are then coupled fluid-structure runs."""
    flexible_uses: dict[str, tuple[str, ...]] = field(default_factory=dict)
    """``uses`` for a flexible wing (replaces ``uses`` when not empty)."""
    writes_outputs: bool = True
    """Whether the case's output-only keys (fsi.case.OUTPUT_KEYS: [aero] vtk) choose some of its files; a stage
    that writes none of them is not recomputed for them."""

    def inputs_of(self, case: "Case") -> tuple[tuple[str, ...], dict[str, tuple[str, ...]]]:
        """(case sections, files of needed stages) that enter this stage for ``case``."""
        if case.structure.model == "beam" and (self.flexible_reads or self.flexible_uses):
            return self.reads + self.flexible_reads, self.flexible_uses or self.uses
        return self.reads, self.uses


@dataclass
class StageResult:
    """The stored result of a stage: its folder and summary."""

    name: str
    dir: Path
    summary: dict

    def path(self, filename: str) -> Path:
        return self.dir / filename

    @classmethod
    def load(cls, name: str, folder: Path) -> Optional["StageResult"]:
        """The stored result in ``folder``, or None (:meth:`inspect`)."""
        return cls.inspect(name, folder)[0]

    @classmethod
    def inspect(cls, name: str, folder: Path) -> tuple[Optional["StageResult"], Optional[str]]:
        """(the stored result in ``folder`` or None, and when a summary is there but the result is not taken, the file
        to blame): no summary, or one that does not read back (None, None); one that reads back but is no JSON object
        (None, "summary.json"), as is one changed since it was written (its content digest, fsi.store.record_digest);
        a file the stage wrote that is gone or changed size since (None, its name,
        :meth:`damaged`). Such a stage is not up to date."""
        summary_path = folder / "summary.json"
        # a stage folder fsi made (its marker) always holds a summary (results are put in place whole): one gone or
        # unreadable is named as an edited one is (a user's trial: truncated or deleted, it was recomputed silently)
        made = (folder / STAGE_MARKER).is_file() and not (folder / FAILURE_RECORD).is_file()  # not a failed one's
        if not summary_path.is_file():
            return None, "summary.json" if made else None
        try:
            summary = read_json(summary_path)
        except (OSError, ValueError):
            return None, "summary.json" if made else None
        if not isinstance(summary, dict):
            return None, "summary.json"
        if not self_digest_holds(summary):  # edited since it was written
            return None, "summary.json"
        damaged = cls.damaged(folder, summary)
        if damaged is not None:
            return None, damaged
        return cls(name, folder, summary), None

    @staticmethod
    def damaged(folder: Path, summary: dict) -> Optional[str]:
        """The first of the files listed in ``summary['result_files']`` (fsi.store.result_files) that is missing,
        not a plain file, of another size in ``folder`` or, where the summary keeps its digest
        (``result_digests``, fsi.store.result_digests), of other bytes; or None (all there; a summary without the
        lists, written by an earlier version, is taken as it is)."""
        files = summary.get("result_files")
        if not isinstance(files, dict):
            return None
        digests = summary.get("result_digests")
        digests = digests if isinstance(digests, dict) else {}
        for name, size in files.items():
            path = folder / name
            try:
                if path.is_symlink() or not path.is_file() or path.stat().st_size != size:
                    return name
                if name in digests and file_digest(path) != digests[name]:
                    return name
            except (OSError, ValueError):  # a name no file system takes
                return name
        return None


@dataclass
class StageContext:
    """What a running stage sees."""

    case: "Case"
    dir: Path
    inputs: dict[str, StageResult]
    executor: "Executor"
    workers: int = 1
    quiet: bool = False
    verbose: bool = False
    stage: str = ""
    notes: list[str] = field(default_factory=list)
    reuse_jobs: bool = True  # false with --force: every run of the stage is computed again
    stage_version: str = ""  # the running stage's version (part of its runs' keys in the job store)
    pooled: bool = False  # one of several pipelines flown at once by this process (fsi batch): messages name the case,
    # and a lone run (map_jobs(single=True)) goes to the executor, not to this process's cores

    @property
    def _prefix(self) -> str:
        return f"[{self.case.case.name}: {self.stage}]" if self.pooled else f"[{self.stage}]"

    def map_jobs(self, func: Callable[[Any], Any], jobs: list, progress: Optional[Callable[[int], None]] = None,
                 single: bool = False) -> list:
        """``func(job)`` of every job on the executor, through the results folder's job store (fsi.jobstore): results
        stored by an earlier, interrupted run are reused, the others are stored as they arrive. ``single``: one run
        that nothing runs beside (a trim's search step): in this process unless ``pooled`` (``fsi run``:
        its threaded kernels on every core, where a worker has its share), else on the executor too (``fsi
        batch``, whose process flies several cases' pipelines at once and leaves the solvers to the workers)."""
        from ..executor import Executor
        from ..jobstore import JOBS_FOLDER, JobStore

        store = JobStore(self.dir.parent / JOBS_FOLDER, self.stage_version)
        executor = Executor() if single and not self.pooled else self.executor
        results = store.map(executor, func, jobs, progress=progress, reuse=self.reuse_jobs)
        # a batch's reuse said at once (a user's trial resumed an interrupted trim and saw it only in the time taken);
        # a search's single steps only with --verbose, one line a step otherwise
        if store.reused and (self.verbose or not single):
            self.log(f"{store.reused} of {len(jobs)} runs reused from {store.folder}, {store.computed} computed")
        return results

    def progress(self, iterable: Iterable[Any] | None = None, total: int | None = None, desc: str = ""):
        """A tqdm progress bar on stderr (silent with --quiet)."""
        from tqdm import tqdm

        # disable=None: only on a terminal, none on a file or a pipe (their carriage returns filled a newcomer's log)
        return tqdm(iterable, total=total, desc=desc or self.stage, disable=True if self.quiet else None,
                    file=sys.stderr, leave=False, dynamic_ncols=True)

    def log(self, message: str) -> None:
        """A progress message on stderr (silent with --quiet)."""
        if not self.quiet:
            print(f"{self._prefix} {message}", file=sys.stderr, flush=True)

    def warn(self, message: str) -> None:
        """A warning: printed and kept in the summary's `warnings`."""
        self.notes.append(message)
        print(f"{self._prefix} warning: {message}", file=sys.stderr, flush=True)
