"""``fsi batch``: many cases (and the sweeps they declare, fsi.case.batch), one results folder each, and a table.

Every case file is read and every case of its sweep validated before anything runs. Then the cases fly
together on one executor (``--workers N`` processes or ``--scheduler``): each case's pipeline runs in a
thread of this process (up to CASES_PER_WORKER x N cases at once), every stage that flies one run or none
computed as one job on the executor, and the runs of the ``parallel`` stages (the trim's flight points, the
derivatives' perturbations) as jobs of their own; so the jobs of every stage of every case are pooled on the
same workers, and a worker is never left idle while a case's single-run stage runs elsewhere (a trim's search
steps go there too). A Dask cluster is taken to have at least ELASTIC_WORKERS workers (more may join after the
start). With the jobs in this process (one worker, no scheduler) the cases run one after another here. A case
whose results folder is in use by another run fails at once, naming it (a thread waiting on the lock would not
hear Ctrl-C); Ctrl-C stops the executor, so that no case starts another job, and exits 130. Progress goes to stderr (fsi.batch_progress: cases and jobs
done, failed, elapsed, and the time left estimated from the finished jobs' own times). The key results of
every case are tabulated in ``batch.csv`` and ``batch.md`` beside the cases' folders (the ``--out`` folder, or
the first case's [run] output_directory): case, trim speed, incidence, mass, tail moment, the six derivatives,
the eigenvalues, stable, the critical CG positions of the sweep, and the case's state. A table file there that
fsi did not write is never overwritten (refused before any run). Paths are made absolute before the cases
leave this process: on a cluster the workers must see the same file system (the results folder and the files
the cases name).
"""

from __future__ import annotations

import copy
import csv
import hashlib
import io
import json
import math
import re
import sys
import tomllib
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Callable, Optional

from .batch_progress import BatchProgress, CaseRuns
from .errors import CaseError, StageError, UserError
from .executor import single_blas_thread
from .plausibility import batch_notes
from .store import FolderLocked, cannot_write, file_digest, folder_lock, read_json, text_or_none, write_text

COLUMNS = ("case", "velocity_m_s", "angle_of_attack_deg", "mass_kg", "tail_moment_N_m", "Xu", "Xw", "Zu", "Zw", "Mu",
           "Mw", "eigenvalues_1_s", "stable", "critical_cg", "critical_cg_measure", "aero_lift_N", "aero_thrust_N",
           "fsi_lift_N", "fsi_thrust_N", "state")
MD_TITLE = "# fsi batch results"
CASES_PER_WORKER = 2
"""Cases flown at once per worker: a case's stages come one after another and a trim's steps one run at a time, so
one case rarely keeps a worker busy; two per worker keep the queue full without starting every case at once."""
ELASTIC_WORKERS = 16
"""Workers counted for a Dask cluster with fewer at the start (its workers may join later: queue jobs starting)."""


def read_cases(paths: list[str]) -> list[tuple[str, dict, Path]]:
    """(name, raw case, source file) of every case of the files, sweeps expanded, each validated (CaseError)."""
    from .case import parse_case
    from .case.batch import expand

    cases = []
    for path in map(Path, paths):
        try:
            data = tomllib.loads(path.read_bytes().decode("utf-8"))
        except FileNotFoundError:
            raise CaseError(path, ["file not found"]) from None
        except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, RecursionError) as error:
            raise CaseError(path, [f"cannot read the case file: {error}"]) from None
        swept = _swept_paths(data)
        for name, raw in expand(data, path):
            try:
                case = parse_case(raw, path)  # names the key (e.g. a misspelt key path of the sweep) and the file
            except CaseError as error:
                # a swept key's value came from [batch] vary, not from the key the message names (a user's trial
                # read its file's own velocity = 5 against "flight.velocity: ... (got -6)"); the file's own keys'
                # problems are said as they are
                raise CaseError(path, [f"batch.vary, case {name}: {problem}" if _about(problem, swept) else problem
                                       for problem in error.problems]) from None
            cases.append((case.case.name, raw, path))
    names = [name for name, _, _ in cases]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise UserError(f"several cases share the name(s) {', '.join(duplicates)}: their results folders would collide")
    return cases


def _swept_paths(data: dict) -> list[str]:
    """The key paths a raw case's [batch] vary sweeps, entries as ``rods.0`` ([] without a sweep)."""
    vary = data.get("batch", {}).get("vary", {}) if isinstance(data.get("batch"), dict) else {}
    return [re.sub(r"\[(\d+)\]", r".\1", str(path)) for path in vary] if isinstance(vary, dict) else []


def _about(problem: str, paths: list[str]) -> bool:
    """Whether a case problem ("key.path: ...") is about one of the swept ``paths`` (the key, a key inside it, or
    the section holding it)."""
    key = re.sub(r"\[(\d+)\]", r".\1", problem.split(":", 1)[0].strip())
    return any(key == p or key.startswith(p + ".") or p.startswith(key + ".") for p in paths)


def _run_case(case, out: Optional[str], stages, force: bool, runs, interrupted: Callable[[], bool]) -> str:
    """One case's pipeline, its stages and their runs on ``runs`` (the case's CaseRuns); its state ('done' or
    'failed: ...'). After a Ctrl-C (``interrupted()``) a failure is raised as the interruption it is."""
    from .pipeline import run_pipeline

    try:
        # a folder in use by another run fails the case at once: a thread waiting on its lock would not hear Ctrl-C
        run_pipeline(case, out or case.run.output_directory, stages=stages, force=force, quiet=True, executor=runs,
                     stages_on_executor=True, observer=runs, wait_for_lock=False, interrupted=interrupted)
    except (UserError, StageError) as error:
        if interrupted():
            raise KeyboardInterrupt from error
        return f"failed: {error}"
    except Exception as error:  # a bug in one case: the others still run, and the table says which
        if interrupted():
            raise KeyboardInterrupt from error
        return f"failed: internal error: {type(error).__name__}: {error}"
    return "done"


def _run_threads(run_case: Callable[[int], str], count: int, states: list, progress: BatchProgress, executor,
                 names: list[str]) -> None:
    """``run_case(k)`` of the ``count`` cases in threads of this process, all their jobs on the shared ``executor``
    (module docstring); ``states`` filled in as they end. Ctrl-C stops the executor, so that no case starts another
    job."""
    workers = max(executor.workers, ELASTIC_WORKERS) if executor.elastic else executor.workers
    with ThreadPoolExecutor(max_workers=min(count, CASES_PER_WORKER * workers), thread_name_prefix="fsi-batch") as threads:
        futures = {threads.submit(run_case, k): k for k in range(count)}
        try:
            for future in as_completed(futures):
                k = futures[future]
                states[k] = future.result()  # a case's KeyboardInterrupt comes out here
                progress.case_done(names[k], states[k])
        except BaseException:
            executor.stop()
            for future in futures:
                future.cancel()
            raise


TABLE_DIGESTS = ".batch-tables.json"
"""Beside the tables: the SHA-256 of each table as fsi batch last wrote it, so that a table edited since is not
overwritten (a hostile-file trial's notes added to batch.md were lost: the first line alone was judged)."""


def _written_digests(table_dir: Path) -> dict:
    try:
        found = json.loads((table_dir / TABLE_DIGESTS).read_text())
    except (OSError, ValueError):
        return {}
    return found if isinstance(found, dict) else {}


def _ours(path: Path, first_line: str) -> bool:
    """Whether ``path`` is absent or a table fsi wrote (its first line) and, where its digest was kept
    (TABLE_DIGESTS), not changed since."""
    if not path.exists():
        return True
    try:
        with open(path) as handle:
            if handle.readline().rstrip("\n") != first_line:
                return False
        kept = _written_digests(path.parent).get(path.name)
        return kept is None or kept == file_digest(path)
    except (OSError, UnicodeDecodeError):
        return False


def run_batch(paths: list[str], out: Optional[str], stages: Optional[list[str]], force: bool, workers: Optional[int],
              scheduler: Optional[str], quiet: bool, cluster_prologue: tuple[str, ...] = (),
              worker_timeout: float = 120.0, interrupted: Callable[[], bool] = lambda: False) -> int:
    """The ``fsi batch`` command (module docstring); exit status 0, or 1 when a case failed. ``workers``: None takes
    the first case's ``[run] workers`` (as its ``[run.cluster]``: one pool serves every case)."""
    from .case import parse_case

    cases = read_cases(paths)
    first = parse_case(cases[0][1], cases[0][2])
    if not quiet:  # the runs' own pipelines are quiet; the paths as the files give them (_run_batch resolves them)
        notes = batch_notes({name: parse_case(copy.deepcopy(raw), source) for name, raw, source in cases}, out)
        for note in notes:
            print(f"fsi: note: {note}", file=sys.stderr, flush=True)
    table_dir = Path(out or first.run.output_directory).expanduser()
    csv_path, md_path = table_dir / "batch.csv", table_dir / "batch.md"
    for path, line in ((csv_path, ",".join(COLUMNS)), (md_path, MD_TITLE)):
        if not _ours(path, line):
            raise UserError(f"{path} exists and was not written by fsi batch, or was changed since: it is not "
                            "overwritten; move it away or give another --out")
    return _run_batch(cases, first, table_dir, out, stages, force, workers, scheduler, quiet, cluster_prologue,
                      worker_timeout, interrupted)


BATCH_LOCK = ".batch-lock"
"""The lock file of fsi batch in its tables' folder (fsi.store.folder_lock): not a case folder's `.lock`, which a
run of that case takes."""


def _batch_lock(table_dir: Path):
    """The tables' folder locked for this batch (entered), or None where it cannot be written (an up-to-date batch
    then only reads; its tables are rewritten only if they change). One batch at a time on a folder: two would share
    out its cases and fail the others as "in use", and the last to end would write a table of the two (a user's
    trial). The lock dies with its process."""
    lock = folder_lock(table_dir, wait=False, name=BATCH_LOCK)
    try:
        lock.__enter__()
    except FolderLocked:
        raise UserError(f"{table_dir} is in use by another fsi batch (its tables batch.csv and batch.md would be "
                        "written by both): wait for it, or give another --out") from None
    except OSError as error:
        if not cannot_write(error):
            raise
        return None
    return lock


def _run_batch(cases, first, table_dir: Path, out: Optional[str], stages, force: bool, workers: Optional[int],
               scheduler: Optional[str], quiet: bool, cluster_prologue: tuple[str, ...], worker_timeout: float,
               interrupted: Callable[[], bool]) -> int:
    """The cases' runs and the tables (:func:`run_batch`), the tables' folder locked once the workers are reached
    (a scheduler not reached leaves nothing behind)."""
    from .case import parse_case
    from .executor import make_executor

    csv_path, md_path = table_dir / "batch.csv", table_dir / "batch.md"
    # paths absolute before the jobs leave this process: a worker (a cluster node) resolves them in its own folder
    out = str(Path(out).expanduser().resolve()) if out else None
    for _, raw, _source in cases:
        run = raw.setdefault("run", {})
        run["output_directory"] = str(Path(run.get("output_directory", "results")).expanduser().resolve())
    parsed = [parse_case(raw, str(Path(source).resolve())) for _, raw, source in cases]
    names = [name for name, _, _ in cases]
    states: list = [None] * len(parsed)
    workers = first.run.workers if workers is None else workers
    executor = make_executor(workers, scheduler, first.run.cluster, cluster_prologue, worker_timeout)  # the first case's cluster
    try:
        lock = _batch_lock(table_dir)
    except BaseException:
        executor.close()
        raise
    executor.shared = True
    blas = single_blas_thread()  # here once, before the case threads (their pipelines' own limits then keep it)
    try:
        progress = BatchProgress(dict(zip(names, parsed)), stages, executor.workers, quiet)
        runs = [CaseRuns(executor, progress, name) for name in names]

        def run_case(k: int) -> str:
            return _run_case(parsed[k], out, stages, force, runs[k], interrupted)

        try:
            if not executor.remote:  # the jobs run in this process: the cases one after another, here
                for k in range(len(parsed)):
                    states[k] = run_case(k)
                    progress.case_done(names[k], states[k])
            else:
                _run_threads(run_case, len(parsed), states, progress, executor, names)
        except KeyboardInterrupt:  # the table of what is there (a user's trial found none after Ctrl-C)
            states[:] = [INTERRUPTED if state is None else state for state in states]
            executor.stop()
            _write_tables(names, parsed, states, out, table_dir, say=False)
            raise
        _write_tables(names, parsed, states, out, table_dir, say=True)
    finally:
        executor.close()
        blas.restore_original_limits()
        if lock is not None:  # the tables written
            lock.__exit__(None, None, None)
    if not quiet:
        print(f"table: {csv_path} and {md_path}")
    return 1 if any(state != "done" for state in states) else 0


INTERRUPTED = "interrupted (Ctrl-C): rerun fsi batch to finish it"
"""The state of a case that a Ctrl-C stopped or kept from starting."""


def _write_tables(names, parsed, states, out: Optional[str], table_dir: Path, say: bool) -> None:
    """batch.csv and batch.md of the cases' states and stored results (each written only where it changes); ``say``:
    print each case's state."""
    from .report import load_results

    rows = []
    for name, case, state in zip(names, parsed, states):
        found = load_results(case, out or case.run.output_directory)
        rows.append(table_row(name, found.folder, state, found.fresh))
        if say:
            print(f"{name}: {state}")
    table_dir.mkdir(parents=True, exist_ok=True)
    digests = {}
    for path, text in ((table_dir / "batch.csv", _csv(rows)), (table_dir / "batch.md", _markdown(rows))):
        if text_or_none(path) != text:  # an up-to-date batch writes nothing: it also reads a read-only folder
            write_text(path, text)
        digests[path.name] = hashlib.sha256(text.encode()).hexdigest()
    if _written_digests(table_dir) != digests:
        write_text(table_dir / TABLE_DIGESTS, json.dumps(digests) + "\n")


def _summary(folder: Path, stage: str) -> dict:
    try:
        return read_json(folder / stage / "summary.json")
    except (OSError, ValueError):
        return {}


def _number(value) -> str:
    """A number of the table as Python writes it back exactly (batch.csv is read by scripts: 6 digits lost the
    summaries' precision, a user's trial); batch.md shortens it (_short)."""
    return "" if value is None else repr(float(value)) if isinstance(value, float) else str(value)


def _complex(real: float, imag: float) -> str:
    """``a+bj`` as Python reads it back exactly (-0.0 too: "-1.0+-0.0j" did not parse)."""
    sign = "-" if math.copysign(1.0, imag) < 0 else "+"
    return f"{float(real)!r}{sign}{abs(float(imag))!r}j"


def _short(cell: str) -> str:
    """A cell of batch.md: its numbers (and the complex eigenvalues' parts) to 6 significant digits."""
    def one(token: str) -> str:
        try:
            if token.endswith("j"):
                value = complex(token)
                return f"{value.real:.6g}{value.imag:+.6g}j"
            return f"{float(token):.6g}"
        except ValueError:
            return token
    return " ".join(one(token) for token in cell.split(" ")) if cell else cell


def table_row(name: str, folder: Path, state: str, fresh: Optional[dict] = None) -> dict:
    """The table's row of a case from its stages' summaries (blank where a stage did not run). ``fresh``: whether each
    stored stage is up to date with the case (fsi.report.load_results): a stale stage's figures are left blank and the
    state names it (a batch that reran the trim alone showed the old trim's derivatives beside the new trim)."""
    stale = [] if fresh is None else [stage for stage in TABLE_STAGES
                                      if (folder / stage / "summary.json").is_file() and not fresh.get(stage, False)]

    def summary(stage: str) -> dict:
        return {} if stage in stale else _summary(folder, stage)

    trim, deriv, aero, fsi = summary("trim"), summary("derivatives"), summary("aero"), summary("fsi")
    stab, sweep = summary("stability"), summary("sweep")
    eig = stab.get("eigenvalues") or []
    row = {"case": name, "velocity_m_s": _number(trim.get("velocity")),
           "angle_of_attack_deg": _number(trim.get("angle_of_attack_deg")), "mass_kg": _number(trim.get("mass")),
           "tail_moment_N_m": _number(trim.get("tail_moment"))}
    row.update({k: _number(deriv.get(k)) for k in ("Xu", "Xw", "Zu", "Zw", "Mu", "Mw")})
    row["eigenvalues_1_s"] = " ".join(_complex(real, imag) for real, imag in eig)
    row["stable"] = "" if "stable" not in stab else ("yes" if stab["stable"] else "no")
    row["critical_cg"] = " ".join(_number(float(v)) for v in sweep.get("critical", []) or [])
    # in the sweep's own measure, which the values alone do not say (a user's trial read chord fractions as metres)
    row["critical_cg_measure"] = " ".join(str(sweep[k]) for k in ("parameter", "unit") if sweep.get(k))
    # the cycle means at the case's own flight point (a newcomer's sweep of the flapping frequency through the aero
    # stage alone gave a table of blank columns)
    for stage, means in (("aero", aero), ("fsi", fsi)):
        row[f"{stage}_lift_N"], row[f"{stage}_thrust_N"] = _number(means.get("lift")), _number(means.get("thrust"))
    row["state"] = state + (f" (not up to date, left blank: {', '.join(stale)})" if stale else "")
    return row


TABLE_STAGES = ("aero", "fsi", "trim", "derivatives", "stability", "sweep")
"""The stages whose figures the table shows."""


def _csv(rows: list[dict]) -> str:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buffer.getvalue()


def _markdown(rows: list[dict]) -> str:
    lines = [MD_TITLE, "", "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for row in rows:
        cells = (str(row[c]) if c in ("case", "state", "critical_cg_measure") else _short(str(row[c])) for c in COLUMNS)
        lines.append("| " + " | ".join(cell.replace("|", "/").replace("\n", " ") for cell in cells) + " |")
    return "\n".join(lines) + "\n"
