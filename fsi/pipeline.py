"""Runs stages in order with the results store as a cache.

Layout (DESIGN.md §6): ``DIR/<case name>/case.toml`` and ``DIR/<case name>/<stage>/``.
A stage is complete when its ``summary.json`` exists (written last, atomically).
Before a stage recomputes, its old summary is removed first and then its folder
cleared, so a run killed mid-stage leaves a folder without summary, which the
next run recomputes; every other stage keeps its complete result.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np

from . import __version__
from .case import Case, case_to_toml, sections_hash
from .errors import CaseError, StageError, UserError
from .executor import WORKER_TIMEOUT_S, Executor, make_executor, single_blas_thread
from .plausibility import case_notes
from .resources import WARN_SECONDS, memory_problem, modes_memory_problem, stage_seconds
from .stages import ORDER, REGISTRY, Stage, StageContext, StageResult
from .stages.derivatives import hover_reference_error
from .store import (FAILURE_RECORD, RESULTS_MARKER, SELF_DIGEST, STAGE_MARKER, FolderLocked, cannot_write,
                    claim_results_folder, discard_stage_folders, discard_staging, file_digest, folder_lock,
                    fresh_stage_folder, install_stage_folder, read_json, record_digest, recover_stage_folder,
                    result_digests, result_files, staging_folder, text_or_none, write_json, write_stage_marker,
                    write_text)


@dataclass
class StageOutcome:
    name: str
    result: StageResult
    computed: bool


class PipelineObserver:
    """Told where a pipeline is (fsi.batch's progress): a stage starts computing, a stage ends (computed, or found up
    to date). The methods do nothing here."""

    def stage_started(self, name: str) -> None:
        pass

    def stage_ended(self, name: str, computed: bool) -> None:
        pass


@dataclass(frozen=True)
class StageJob:
    """One stage computed as a job on the executor (``run_pipeline(stages_on_executor=True)``): what ``_compute``
    needs, picklable; the worker writes the stage's folder (the same file system as this process: fsi.batch makes
    the paths absolute)."""

    case: Case
    stage: str
    dir: Path
    inputs: dict
    digest: str
    verbose: bool
    reuse_jobs: bool


def compute_stage(job: StageJob) -> dict:
    """Job function: the stage of ``job`` computed where the job runs (its own runs, if any, in that process); its
    summary. Its warnings name the case."""
    result = _compute(REGISTRY[job.stage], job.case, job.dir, job.inputs, job.digest, Executor(), 1, True, job.verbose,
                      reuse_jobs=job.reuse_jobs, pooled=True, fresh=False)  # the sender made the folder fresh
    return result.summary


def available_stages() -> list[str]:
    return [name for name in ORDER if name in REGISTRY]


def resolve_order(requested: list[str]) -> list[str]:
    """The requested stages and everything they need, in pipeline order."""
    wanted: set[str] = set()

    def visit(name: str) -> None:
        if name not in REGISTRY:
            known = ", ".join(available_stages())
            raise UserError(f"unknown or unavailable stage {name!r}; available stages: {known}")
        if name in wanted:
            return
        wanted.add(name)
        for need in REGISTRY[name].needs:
            visit(need)

    for name in requested:
        visit(name)
    return [name for name in ORDER if name in wanted]


def default_stages(case: Case) -> list[str]:
    """The stages `fsi run` runs for a case: [run] stages, or every available stage that applies to it."""
    if case.run.stages:
        return list(case.run.stages)
    return [name for name in available_stages() if REGISTRY[name].applies(case)]


def plan_stages(case: Case, requested: list[str]) -> list[str]:
    """The stages to run for ``requested`` (with what they need, in order), or a UserError naming the stage
    asked for, the one it needs that does not apply, and what that one needs."""
    order = resolve_order(requested)
    if any(name in ("aero", "fsi", "trim", "derivatives") for name in order):
        problem = memory_problem(case)
        if problem:
            raise UserError(f"{case.source or 'case'}: {problem}")
    problem = modes_memory_problem(case) if "modes" in order else None
    if problem:
        raise UserError(f"{case.source or 'case'}: {problem}")
    _preflight(case, order)
    for name in order:
        stage = REGISTRY[name]
        if stage.applies(case):
            continue
        need = stage.requirement or f"a [{name}] section"
        where = f"case {case.case.name!r}" + (f" ({case.source})" if case.source else "")
        if name in requested:
            raise UserError(f"stage {name!r} does not apply to {where}: the stage needs {need}")
        asker = next(r for r in requested if name in resolve_order([r]))
        raise UserError(f"stage {asker!r} needs stage {name!r}, which does not apply to {where}: {name!r} needs {need}")
    return order


def _preflight(case: Case, order: list[str]) -> None:
    """What the stages would find wrong with the case only when they run, found before any runs (UserError): the
    derivatives' perturbed runs about a trim that is given, not computed; a beam skeleton that cannot be built
    (rods off the root or the planform, loose rods) or a transfer that cannot reach the lattice (rbf_radius)."""
    where = case.source or "case"
    d, t = case.derivatives, case.trim
    if "derivatives" in order and d is not None and not d.all_given() and t is not None and t.given:
        raise UserError(f"{where}: derivatives: perturbed runs need a computed trim ([trim] given = false) or all "
                        "six derivatives given")
    trim_speed_known = t is not None and (t.given or "velocity" not in t.unknowns)  # else solved within its bounds > 0
    if "derivatives" in order and d is not None and d.reference_speed is None and trim_speed_known \
            and not case.flight.velocity > 0.0:
        raise hover_reference_error(case)
    flexible = ("modes", "fsi", "trim", "derivatives")
    if case.structure.model == "beam" and any(name in order for name in ("geometry",) + flexible):
        from .builders import build_beam_model, build_transfer, case_skeleton, wing_lattice

        try:
            lattice = wing_lattice(case)
            skeleton = case_skeleton(case, lattice)  # the geometry stage's: rods within the planform
            if any(name in order for name in flexible):
                model = build_beam_model(case, skeleton)
                if any(name in order for name in flexible[1:]):
                    build_transfer(case, model, lattice)
        except UserError as error:  # the builders name the key; the message names the file too
            if isinstance(error, CaseError) or str(error).startswith(f"{where}:"):
                raise
            raise UserError(f"{where}: {error}") from None


def _kept(stage_dir: Path, kept: list[str]) -> None:
    """Say where the files a user had put in a stage folder went when it was computed again (fsi.store)."""
    if kept:
        print(f"fsi: note: {stage_dir} was computed again; the files fsi did not write there are kept in it: "
              f"{', '.join(kept)}", file=sys.stderr, flush=True)


def content_digest(path: Path) -> str:
    """SHA-256 of a result file's content (for .npz the arrays, not the zip's timestamps)."""
    if path.suffix != ".npz":
        return file_digest(path)
    digest = hashlib.sha256()
    with np.load(path) as data:
        for key in sorted(data.files):
            array = data[key]
            digest.update(f"{key}:{array.dtype.str}:{array.shape}".encode())
            digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


def stage_hash(stage: Stage, case: Case, inputs: dict[str, StageResult]) -> str:
    """Hash of the case keys the stage reads, what it consumes upstream and its version."""
    reads, uses = stage.inputs_of(case)
    upstream = {}
    for name, result in sorted(inputs.items()):
        files = uses.get(name)
        if files:
            upstream[name] = {f: content_digest(result.path(f)) if result.path(f).is_file() else "" for f in files}
        else:
            upstream[name] = result.summary.get("inputs_hash", "")
    return sections_hash(case, reads, extra={"stage": stage.name, "version": stage.version, "needs": upstream},
                         outputs=stage.writes_outputs)


def _locked(folder: Path, wait: bool, quiet: bool):
    """The results folder's lock, entered (fsi.store.folder_lock): at once, or after saying that another run holds it
    and waiting for that one (a second run on a busy folder waited without a word: a user's trial)."""
    lock = folder_lock(folder, wait=False)
    try:
        lock.__enter__()
        return lock
    except FolderLocked:
        if not wait:
            raise
    if not quiet:
        print(f"fsi: results folder {folder} is in use by another run: waiting for it (Ctrl-C stops)", file=sys.stderr,
              flush=True)
    lock = folder_lock(folder, wait=True)
    lock.__enter__()
    return lock


def _remove_new_folder(folder: Path) -> None:
    """Remove a results folder this run made and left with nothing but its marker, case.toml and lock (a user error
    found before anything was computed: 'nothing is written'); anything else in it keeps it."""
    ours = {RESULTS_MARKER, "case.toml", ".lock"}
    try:
        if any(p.name not in ours for p in folder.iterdir()):
            return
        for name in ours:
            (folder / name).unlink(missing_ok=True)
        folder.rmdir()
    except OSError:
        pass


def case_folder(case: Case, out: str | Path) -> Path:
    """The case's results folder: ``out`` (``~`` expanded, as for every path a user gives) / [case] name."""
    return Path(out).expanduser() / case.case.name


def run_pipeline(
    case: Case,
    out: str | Path,
    stages: Optional[list[str]] = None,
    force: bool = False,
    workers: Optional[int] = None,
    scheduler: Optional[str] = None,
    quiet: bool = False,
    verbose: bool = False,
    wait_for_lock: bool = True,
    executor: Optional[Executor] = None,
    cluster_prologue: tuple[str, ...] = (),
    worker_timeout: float = WORKER_TIMEOUT_S,
    stages_on_executor: bool = False,
    observer: Optional[PipelineObserver] = None,
    interrupted: Callable[[], bool] = lambda: False,
) -> list[StageOutcome]:
    """Run the stages (default: all that apply) and what they need; returns each stage's outcome.

    force: recompute the requested stages even when cached (what they need is
    reused when its inputs are unchanged). scheduler / cluster_prologue: where the jobs run
    (fsi.executor.make_executor; "cluster" starts the case's [run.cluster]). stages_on_executor: every stage
    that is not ``parallel`` (that flies one run or none) is computed as one job on the executor too, so that a
    caller flying several pipelines at once in threads (fsi.batch) keeps this process free of the solvers' work;
    the ``parallel`` stages run here and their runs there, and every stage's messages name the case. observer:
    told of every stage's start and end.
    """
    observer = observer or PipelineObserver()
    if case.batch is not None:
        raise UserError(f"{case.source or 'case'}: [batch] declares a sweep of cases: run it with `fsi batch`")
    requested = stages if stages is not None else default_stages(case)
    order = plan_stages(case, requested)
    if not quiet:
        for note in case_notes(case, out):
            print(f"fsi: note: {note}", file=sys.stderr, flush=True)
    workers = workers if workers is not None else case.run.workers
    # the scheduler is the caller's (the command line's): fsi.case refuses one in a case file (DESIGN.md §4)
    folder = case_folder(case, out)
    own_executor = executor is None
    executor = executor or make_executor(workers, scheduler, case.run.cluster, cluster_prologue,
                                      worker_timeout)  # before the folder is made: a scheduler not reached leaves none
    blas = None
    outcomes: list[StageOutcome] = []
    try:
        created = claim_results_folder(folder)  # whether this call made it
        blas = single_blas_thread()  # as in every local worker: the same results on any worker count
        read_only = None  # why the results folder cannot be written, when it cannot
        try:
            lock = _locked(folder, wait_for_lock, quiet)
        except FolderLocked:
            raise UserError(f"results folder {folder} is in use by another run") from None
        except OSError as error:
            if not cannot_write(error):
                raise UserError(f"cannot lock the results folder {folder}: {error.strerror or error}") from None
            lock, read_only = None, error.strerror or str(error)  # read-only: an up-to-date run only reads it
        try:
            resolved = case_to_toml(case)
            if not quiet:
                _note_another_case_file(case, folder, resolved)
            if read_only is None and text_or_none(folder / "case.toml") != resolved:
                write_text(folder / "case.toml", resolved)
            results: dict[str, StageResult] = {}
            for name in order:
                stage = REGISTRY[name]
                inputs = {need: results[need] for need in stage.needs}
                digest = stage_hash(stage, case, inputs)
                stage_dir = folder / name
                if read_only is None:
                    recover_stage_folder(stage_dir)  # a run killed while it put a result in place
                cached, damaged = StageResult.inspect(name, stage_dir)
                if damaged is not None and not quiet:
                    print(f"[{name}] {stage_dir / damaged} is missing or changed since the stage wrote it: computed "
                          "again", file=sys.stderr, flush=True)
                if cached is not None and cached.summary.get("inputs_hash") == digest and not (force and name in requested):
                    if read_only is None and not (stage_dir / STAGE_MARKER).is_file():
                        try:
                            write_stage_marker(stage_dir)
                        except (OSError, UserError):  # a full disk: the result is still taken, only read
                            pass
                    results[name] = cached
                    outcomes.append(StageOutcome(name, cached, computed=False))
                    observer.stage_ended(name, computed=False)
                    if not quiet and verbose:
                        print(f"[{name}] up to date", flush=True)
                    continue
                share = max(1, executor.workers) if stage.parallel else 1  # their runs in parallel
                estimate = stage_seconds(case, [name], share, local=executor.local_cores).get(name, 0.0)
                if estimate > WARN_SECONDS and not quiet:
                    print(f"[{name}] may take about {estimate / 60:.0f} min on {share} worker(s) (an estimate "
                          "from the case, fsi.resources)", file=sys.stderr, flush=True)
                if read_only is not None:
                    raise UserError(f"stage {name!r} is not up to date in {folder}, which cannot be written "
                                    f"({read_only}): a read-only results folder can only be read by an up-to-date run; "
                                    "give a writable --out")
                reuse_jobs = not (force and name in requested)
                observer.stage_started(name)
                if stages_on_executor and not stage.parallel:
                    if not quiet:
                        print(f"[{name}] running on the executor", flush=True)
                    fresh_stage_folder(stage_dir)  # here first: once (a shared file system of cluster nodes prefers it)
                    job = StageJob(case, name, stage_dir, inputs, digest, verbose, reuse_jobs)
                    results[name] = StageResult(name, stage_dir, executor.map(compute_stage, [job])[0])
                else:
                    results[name] = _compute(stage, case, stage_dir, inputs, digest, executor, workers, quiet, verbose,
                                             reuse_jobs=reuse_jobs, pooled=stages_on_executor, interrupted=interrupted)
                outcomes.append(StageOutcome(name, results[name], computed=True))
                observer.stage_ended(name, computed=True)
        except UserError:
            if created and lock is not None and not any(outcome.computed for outcome in outcomes):
                _remove_new_folder(folder)  # under the lock: no other run is using it
            raise
        finally:
            if lock is not None:
                try:
                    if folder.is_dir() and (folder / "case.toml").is_file():
                        _write_stage_states(case, folder, quiet)
                except (OSError, UserError) as error:  # a full disk (store.write_json says it as a UserError): the
                    # run's own outcome, or its own error, goes on
                    print(f"fsi: warning: {folder / STAGE_STATES} not written: "
                          f"{getattr(error, 'strerror', None) or error}", file=sys.stderr)
                finally:
                    lock.__exit__(None, None, None)
    finally:
        if own_executor:
            executor.close()
        if blas is not None:
            blas.restore_original_limits()
    return outcomes


STAGE_STATES = "stages.json"
"""Beside case.toml in a case's results folder: each stage folder's state against that case (stage_states), written
by every run: a stage a partial run left alone may hold a result of an earlier case (a user's script paired the new
case.toml with an older aero summary; a rigid case kept a beam case's modes and fsi folders)."""


def _write_stage_states(case: Case, folder: Path, quiet: bool) -> None:
    """stages.json, where it is fsi's or absent (a file of the user's of that name is left as it is, and said so)."""
    path = folder / STAGE_STATES
    try:
        ours = not path.exists() or (isinstance(old := read_json(path), dict) and old.get("case") == "case.toml"
                                     and isinstance(old.get("stages"), dict))
    except (OSError, ValueError):
        ours = False
    if ours:
        states = stage_states(case, folder)
        try:
            unchanged = path.exists() and read_json(path) == json.loads(json.dumps(states))
        except (OSError, ValueError):
            unchanged = False
        if not unchanged:  # as case.toml: written when it changes
            write_json(path, states)
    elif not quiet:
        print(f"fsi: note: {path} is not fsi's stage list: left as it is, not updated", file=sys.stderr)


def stage_states(case: Case, folder: Path) -> dict:
    """``{"case": "case.toml", "case_file": the case file it was written from (none for a case made in code),
    "stages": {name: {"state": ..., "inputs_hash": ...}}}`` (read_stages' states)."""
    return {"case": "case.toml", "case_file": None if case.source is None else str(case.source),
            "stages": read_stages(case, folder)[2]}


def _note_another_case_file(case: Case, folder: Path, resolved: str) -> None:
    """A note where ``folder`` holds the results of another case file of the same [case] name, with other keys: the
    run replaces them (a newcomer copied bird-wing.toml, edited it, and recomputed results/bird-wing/ without a
    word but "aero computed")."""
    try:
        previous = read_json(folder / STAGE_STATES).get("case_file")
    except (OSError, ValueError, AttributeError):
        return
    if (isinstance(previous, str) and case.source is not None and previous != str(case.source)
            and text_or_none(folder / "case.toml") not in (None, resolved)):
        print(f"fsi: note: {folder} holds the results of {previous}, another case file of the same [case] name "
              f"({case.case.name}); this run replaces the stages it computes with those of {case.source} (give it "
              "its own [case] name to keep both)", file=sys.stderr)


def read_stages(case: Case, folder: Path) -> tuple[dict[str, StageResult], dict[str, bool], dict[str, dict]]:
    """The stored results in ``folder`` of the stages that apply to ``case``, whether each is up to date, and the
    state of every stage that applies or has a folder there: "up to date" (its result's inputs hash is the case's,
    and the stages it needs are up to date), "stale" (computed for other inputs), "failed" (its last computation's
    ``error`` and ``inputs_hash``, fsi.store.FAILURE_RECORD), "not computed", or "not applicable" (a folder left by an
    earlier case to which the stage applied)."""
    results: dict[str, StageResult] = {}
    fresh: dict[str, bool] = {}
    states: dict[str, dict] = {}
    for name in ORDER:
        if name not in REGISTRY:
            continue
        stage, stage_dir = REGISTRY[name], folder / name
        if not stage.applies(case):
            if stage_dir.is_dir():
                states[name] = {"state": "not applicable"}
            continue
        result = StageResult.load(name, stage_dir)
        if result is None:
            try:
                record = read_json(stage_dir / FAILURE_RECORD)
            except (OSError, ValueError):
                record = None
            states[name] = ({"state": "failed", "error": str(record.get("error", "")),
                             "inputs_hash": record.get("inputs_hash")} if isinstance(record, dict)
                            else {"state": "not computed"})
            continue
        inputs = {n: results[n] for n in stage.needs if n in results}
        fresh[name] = (len(inputs) == len(stage.needs) and all(fresh[n] for n in inputs)
                       and result.summary.get("inputs_hash") == stage_hash(stage, case, inputs))
        results[name] = result
        states[name] = {"state": "up to date" if fresh[name] else "stale",
                        "inputs_hash": result.summary.get("inputs_hash")}
    return results, fresh, states


def _compute(stage, case, stage_dir: Path, inputs, digest, executor, workers, quiet, verbose,
             reuse_jobs: bool = True, pooled: bool = False, fresh: bool = True,
             interrupted: Callable[[], bool] = lambda: False) -> StageResult:
    """Compute ``stage`` into ``stage_dir``. ``pooled``: one of several pipelines flown at once by this process (fsi
    batch): the messages name the case, and a stage's lone runs go to the executor too. ``fresh``: make the stage's
    staging folder first (false where the caller did: once only, which a shared file system of cluster nodes prefers).

    The stage writes into its staging folder (fsi.store.fresh_stage_folder), which replaces the old result when the
    stage is done (DESIGN.md §6: a run killed at any moment leaves the old result or the new one). A computation that
    fails (StageError) replaces it too, with what it wrote (a diverged coupling's iterations.csv) and no summary (not up
    to date); one that fails on a problem of the case (UserError), or whose figures are not finite, leaves nothing.
    An interrupted run (``interrupted()``: Ctrl-C, which inside a numba kernel or a worker may surface as another
    exception) and any other exception leave the old result as it was."""
    work = fresh_stage_folder(stage_dir) if fresh else staging_folder(stage_dir)
    ctx = StageContext(case=case, dir=work, inputs=inputs, executor=executor, workers=workers, quiet=quiet,
                       verbose=verbose, stage=stage.name, reuse_jobs=reuse_jobs,
                       stage_version=stage.version, pooled=pooled)
    if not quiet:
        print(f"[{stage.name}] running", flush=True)
    start = time.perf_counter()
    try:
        try:
            summary = stage.func(ctx)
        except FloatingPointError as error:
            raise StageError(f"stage {stage.name!r}: numerical failure: {error}") from error
    except UserError:
        if not interrupted():
            discard_stage_folders(work, stage_dir)
        raise
    except StageError as error:
        if not interrupted():
            try:
                write_json(work / FAILURE_RECORD, {"error": str(error), "inputs_hash": digest,
                                                   "version": f"{__version__}/{stage.version}"})
            except (OSError, UserError):  # a full disk: the stage's own error is the one to say
                pass
            _kept(stage_dir, install_stage_folder(work, stage_dir))
        else:
            discard_staging(work)
        raise
    except KeyboardInterrupt:  # the stage's own process stopped: its partial files go (a user's trial found them)
        discard_staging(work)
        raise
    summary = dict(summary)
    if ctx.notes:
        summary.setdefault("warnings", []).extend(ctx.notes)
    summary["inputs_hash"] = digest
    summary["version"] = f"{__version__}/{stage.version}"
    summary["wall_time_s"] = time.perf_counter() - start
    summary["result_files"] = result_files(work)
    summary["result_digests"] = result_digests(work, summary["result_files"])
    try:
        summary[SELF_DIGEST] = record_digest(summary)
        write_json(work / "summary.json", summary)
    except ValueError as error:  # a NaN/inf in the figures: never written as a result, nor its files
        discard_stage_folders(work, stage_dir)
        raise StageError(f"stage {stage.name!r} produced a non-finite result ({error}); nothing was written") from None
    _kept(stage_dir, install_stage_folder(work, stage_dir))
    if not quiet:
        print(f"[{stage.name}] done in {summary['wall_time_s']:.2f} s", flush=True)
    return StageResult(stage.name, stage_dir, summary)
