"""The `fsi` command (DESIGN.md §5).

    fsi check CASE.toml...              validate and print the resolved case
    fsi run CASE.toml [--stages a,b] [--out DIR] [--workers N] [--scheduler ADDR] [--force]
    fsi <stage> CASE.toml [...]         one stage and whatever it needs that is not cached
    fsi batch CASE.toml... [...]        many cases, one results folder each, in parallel
    fsi report CASE.toml                a summary of what has been computed

Exit status: 0 success, 2 user error (bad case file, unknown stage, ...),
1 failure of a computation, 130 interrupted (143 terminated by SIGTERM).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import traceback
from pathlib import Path
from typing import Optional

from . import __version__
from .errors import StageError, UserError


def _common(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--out", metavar="DIR", help="results folder (default: [run] output_directory, 'results')")
    parser.add_argument("--force", action="store_true", help="recompute the requested stages even when up to date")
    parser.add_argument("--workers", type=int, metavar="N", help="parallel worker processes (default: [run] workers)")
    parser.add_argument("--scheduler", metavar="ADDR", help="where jobs run: a Dask scheduler address (tcp://HOST:PORT), "
                        "local:N (N local Dask workers), or cluster (start the case's [run.cluster])")
    parser.add_argument("--worker-timeout", type=float, metavar="S", default=120.0,
                        help="seconds a Dask cluster may have no worker while runs wait before the stage fails (120)")
    parser.add_argument("--cluster-prologue", metavar="FILE", help="shell lines put at the top of every queue job's "
                        "script with --scheduler cluster (e.g. module loads)")
    parser.add_argument("-v", "--verbose", action="store_true", help="more messages; tracebacks on failures")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress output")


def build_parser() -> argparse.ArgumentParser:
    from .stages import ORDER, REGISTRY

    parser = argparse.ArgumentParser(prog="fsi", description="Aeroelastic stability analysis of flapping-wing micro air vehicles.")
    parser.add_argument("--version", action="version", version=f"fsi {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("check", help="validate case files and print the resolved case")
    p.add_argument("cases", nargs="+", metavar="CASE.toml")
    p.add_argument("-v", "--verbose", action="store_true", help="tracebacks on failures")

    p = sub.add_parser("run", help="run the pipeline (all stages that apply, or --stages)")
    p.add_argument("case", metavar="CASE.toml")
    p.add_argument("--stages", metavar="a,b", help="comma-separated stages to run (and what they need)")
    _common(p)

    for name in ORDER:
        if name in REGISTRY:
            p = sub.add_parser(name, help=f"run stage '{name}' (and what it needs)")
            p.add_argument("case", metavar="CASE.toml")
            _common(p)

    p = sub.add_parser("batch", help="run many cases in parallel, one results folder each")
    p.add_argument("cases", nargs="+", metavar="CASE.toml")
    p.add_argument("--stages", metavar="a,b", help="comma-separated stages to run")
    _common(p)

    p = sub.add_parser("report", help="summarise what has been computed for one case or several side by side: "
                                      "report.html (self-contained) and report.md")
    p.add_argument("cases", nargs="+", metavar="CASE.toml")
    p.add_argument("--out", metavar="DIR", help="results folder")
    p.add_argument("-v", "--verbose", action="store_true", help="tracebacks on failures")
    return parser


def _check_parallel_options(args) -> None:
    """--workers and --worker-timeout as the command line gave them, or a UserError."""
    if args.workers is not None and args.workers < 1:
        raise UserError("--workers must be at least 1")
    if not args.worker_timeout > 0:
        raise UserError("--worker-timeout must be a positive number of seconds")


def _prologue(args) -> tuple[str, ...]:
    """The lines of --cluster-prologue FILE (none without it)."""
    path = getattr(args, "cluster_prologue", None)
    if not path:
        return ()
    try:
        return tuple(Path(path).expanduser().read_text().splitlines())
    except (OSError, UnicodeDecodeError) as error:
        raise UserError(f"--cluster-prologue {path}: cannot read it: {error}") from None


def _stages_arg(value: Optional[str]) -> Optional[list[str]]:
    if value is None:
        return None
    stages = [s.strip() for s in value.split(",") if s.strip()]
    if not stages:  # `--stages ,,,` ran nothing and said nothing (a hostile-file trial)
        raise UserError(f"--stages {value!r} names no stage: give stage names separated by commas, e.g. "
                        "--stages geometry,aero")
    return stages


def _out(args, case) -> Path:
    """The results folder of --out or [run] output_directory, ``~`` expanded (as every path a user gives)."""
    return (Path(args.out) if getattr(args, "out", None) else Path(case.run.output_directory)).expanduser()


def _check(args) -> int:
    from .batch import read_cases
    from .case import case_to_toml, load_case, parse_case

    from .pipeline import default_stages, plan_stages
    from .plausibility import batch_notes, case_notes
    from .resources import time_warning

    cases = [load_case(path) for path in args.cases]
    sweeps = {}
    for path, case in zip(args.cases, cases):
        if case.batch is not None:  # every case of the sweep validated, as fsi batch will run them
            swept = read_cases([path])
            print(f"# {path} declares a sweep of {len(swept)} cases (fsi batch): {', '.join(n for n, _, _ in swept)}")
            sweeps[path] = {name: parse_case(raw, source) for name, raw, source in swept}
    plans = [plan_stages(case, default_stages(case)) for case in cases]  # what `fsi run` would refuse, refused here
    for path, case, plan in zip(args.cases, cases, plans):
        if len(cases) > 1:
            print(f"# {path}")
        print(case_to_toml(case))
        runner = "fsi batch" if case.batch is not None else "fsi run"  # fsi run refuses a sweep (a user's trial)
        each = " of each case" if case.batch is not None else ""
        print(f"# {runner} {path} runs the stages{each}: {', '.join(plan)}")
        # on the error stream, as fsi run's: the resolved case on the output (a file, or 250 lines on a terminal)
        # hid them (a user's trial: "fsi check case.toml > /dev/null" showed nothing of a modulus typed in GPa)
        note = time_warning(case, plan, case.run.workers)
        # valid but implausible values (fsi.plausibility), of every case a sweep runs
        notes = batch_notes(sweeps[path]) if path in sweeps else case_notes(case)
        for note in ([note] if note else []) + notes:
            print(f"fsi: note: {note}", file=sys.stderr)
    return 0


def _run(args, stages: Optional[list[str]], interrupted=lambda: False) -> int:
    from .case import load_case
    from .pipeline import case_folder, run_pipeline

    case = load_case(args.case)
    _check_parallel_options(args)
    outcomes = run_pipeline(
        case, _out(args, case), stages=stages, force=args.force, workers=args.workers, scheduler=args.scheduler,
        quiet=args.quiet, verbose=args.verbose, cluster_prologue=_prologue(args), worker_timeout=args.worker_timeout,
        interrupted=interrupted)
    if not args.quiet:
        for outcome in outcomes:
            state = "computed" if outcome.computed else "up to date"
            print(f"{outcome.name:12s} {state:10s} {outcome.result.dir}")
    out = _out(args, case)
    # the whole pipeline: its report, written again only when a result changed; with --stages too where the case has
    # one, which would otherwise show the results from before (a user's trial: a stale eigenvalue, no word)
    if stages is None or (case_folder(case, out) / "report" / "report.html").is_file():
        from .report import load_results

        try:
            html, written = _write_report([load_results(case, out)], out, only_if_changed=True)
        except Exception as error:  # the stages' results stand (e.g. a read-only results folder read up to date)
            print(f"fsi: warning: the report was not written: {error}", file=sys.stderr)
        else:
            if not args.quiet:
                print(f"report       {'written' if written else 'up to date':10s} {html}")
    return 0


def _batch(args, interrupted) -> int:
    from .batch import run_batch

    _check_parallel_options(args)
    return run_batch(args.cases, args.out, _stages_arg(args.stages), args.force, args.workers, args.scheduler,
                     args.quiet, _prologue(args), args.worker_timeout, interrupted)


def _report(args) -> int:
    from .batch import read_cases
    from .case import load_case, parse_case
    from .report import load_results, report_text

    cases = []
    for path in args.cases:  # a case file declaring a sweep reports its cases, as fsi batch ran them
        case = load_case(path)
        cases += [case] if case.batch is None else [parse_case(raw, source) for _, raw, source in read_cases([path])]
    names = [case.case.name for case in cases]
    if len(set(names)) < len(names):
        raise UserError(f"fsi report: two of the cases have the same [case] name ({', '.join(names)}): "
                        "they share a results folder")
    found = [load_results(case, _out(args, case)) for case in cases]
    for results in found:
        print(report_text(results))
    html, _ = _write_report(found, _out(args, cases[0]))
    print(f"report: {html} (and report.md beside it)")
    return 0


def _write_report(found, out: Path, only_if_changed: bool = False):
    """write_study_report, a folder that cannot be written to reported as a user's error naming it."""
    from .report_study import write_study_report

    try:
        return write_study_report(found, out, only_if_changed)
    except OSError as error:
        raise UserError(f"cannot write the report: {error.strerror or error} ({error.filename or out})") from None


class _Interrupts:
    """Ctrl-C noted as it arrives (then raised as usual): a SIGINT that lands inside a numba kernel surfaces as
    whatever exception the kernel's caller then meets (a SystemError "returned a result with an exception set", not
    always chained to the KeyboardInterrupt: measured in 2 of 6 tries, tests/fsi/test_crash_safety.py), so whether
    the run was interrupted is read from this note, not from the exception. SIGTERM (kill, timeout, a batch
    system's end of a job) is taken the same way, so that the workers are stopped before the process ends (Python's
    default ends it at once and left the fork server and its workers running: a user's trial); its exit status is
    143."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self):
        self.seen = False
        self.signum = None
        self._previous = None
        self._lock = threading.Lock()  # a redelivery and the command's end exclude each other (_redeliver, __exit__)
        self._timers: list[threading.Timer] = []
        self._done = False

    @property
    def status(self) -> int:
        """The exit status of the interruption: 128 + the signal's number (130 for SIGINT, 143 for SIGTERM)."""
        return 128 + int(self.signum if self.signum is not None else signal.SIGINT)

    def _handler(self, signum, frame):
        if self._done:  # a redelivery pending as the command ended: it is over, so nothing is left to interrupt
            return
        self.seen = True
        self.signum = self.signum or signum
        if _in_ctypes_callback(frame):
            # An exception raised in a ctypes callback is printed and dropped ("Exception ignored on calling ctypes
            # callback function") and the run goes on to exit 0 (seen once in CI: llvmlite's object-cache callback,
            # numba loading its cache as the aero stage starts): deliver the signal again once it has returned.
            timer = threading.Timer(_REDELIVER_S, self._redeliver, (signum,))
            timer.daemon = True
            self._timers.append(timer)
            timer.start()
            return
        for timer in self._timers:  # this interruption is the one they were to deliver
            timer.cancel()
        raise KeyboardInterrupt

    def _redeliver(self, signum):
        # the check and the signal under one lock: a signal raised after the command had restored the previous
        # handlers would end the process by SIGINT (exit -2) after it printed "interrupted" (seen once in CI)
        with self._lock:
            if self._previous is not None:  # still inside the command
                signal.raise_signal(signum)

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._previous = {signum: signal.signal(signum, self._handler) for signum in self.SIGNALS}
        return self

    def __exit__(self, *exc):
        self._done = True
        with self._lock:
            for timer in self._timers:
                timer.cancel()
            if self._previous is not None:
                previous, self._previous = self._previous, None
                for signum, handler in previous.items():
                    signal.signal(signum, handler)
        return False


def main(argv: Optional[list[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    with _Interrupts() as interrupts:
        try:
            if args.command == "check":
                return _check(args)
            if args.command == "run":
                return _run(args, _stages_arg(args.stages), lambda: interrupts.seen)
            if args.command == "batch":
                return _batch(args, lambda: interrupts.seen)
            if args.command == "report":
                return _report(args)
            return _run(args, [args.command], lambda: interrupts.seen)
        except KeyboardInterrupt:
            print("fsi: interrupted", file=sys.stderr)
            return interrupts.status
        except (UserError, StageError) as error:
            if interrupts.seen:  # e.g. a worker's job failed because Ctrl-C reached it too
                print("fsi: interrupted", file=sys.stderr)
                return interrupts.status
            print(f"fsi: {'error' if isinstance(error, UserError) else 'failed'}: {error}", file=sys.stderr)
            return error.exit_status
        except Exception as error:  # a bug: one line, the traceback with -v
            if interrupts.seen or _from_interrupt(error):
                print("fsi: interrupted", file=sys.stderr)
                return interrupts.status
            return _internal_error(args, error)


_REDELIVER_S = 0.05  # a Ctrl-C that lands in a ctypes callback is delivered again after this [s]


def _in_ctypes_callback(frame) -> bool:
    """Whether Python code called back from compiled code through ctypes is running at ``frame``: llvmlite's
    callbacks (the object cache's, while numba compiles or loads its cache), the ones met in this program."""
    while frame is not None:
        if "llvmlite" in frame.f_code.co_filename.replace("\\", "/").split("/"):
            return True
        frame = frame.f_back
    return False


def _from_interrupt(error: BaseException) -> bool:
    """Whether a KeyboardInterrupt is in the exception's chain (causes and contexts)."""
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return True
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return False


def _internal_error(args, error: Exception) -> int:
    """A bug: one line, the traceback with -v; exit 1."""
    verbose = getattr(args, "verbose", False)
    if verbose:
        traceback.print_exc()
    hint = "" if verbose else " (run with -v for the traceback)"
    print(f"fsi: internal error: {type(error).__name__}: {error}{hint}", file=sys.stderr)
    return 1


if __name__ == "__main__":
    sys.exit(main())
