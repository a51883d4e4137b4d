"""No data loss outside the results, and a case file that cannot choose where work runs (issue 12, first group).

- fsi writes only into results folders it made (marker .fsi-results) and deletes only stage folders it made
  (marker .fsi-stage): a case whose output_directory and name point at someone's folder is refused with exit 2
  and the path, and the folder's files are left alone;
- a case file may not name a Dask scheduler ([run] scheduler is refused by `fsi check`; the command line's
  --scheduler decides, DESIGN.md section 4);
- result files follow the umask (not mkstemp's 0600);
- output_directory = "~/..." is the home folder, as mesh_file's "~" is.
"""

import os
import shutil
import stat
import json
import tomllib

import tomli_w

from fsi.cli import main


def _case(tmp_path, **run):
    data = {
        "case": {"name": "myproject"},
        "flight": {"velocity": 5.0},
        "vehicle": {"mass": 0.05, "pitch_inertia": 1e-4},
        "wing": {"planform": "rectangle", "semi_span": 0.15, "root_chord": 0.08, "chordwise_panels": 2,
                 "spanwise_panels": 4},
        "kinematics": {"frequency_hz": 10.0, "flap_amplitude_deg": 30.0},
        "run": run,
    }
    path = tmp_path / "case.toml"
    path.write_text(tomli_w.dumps(data))
    return path


def test_a_folder_fsi_did_not_make_is_neither_written_nor_deleted(tmp_path, capsys):
    some = tmp_path / "some"
    (some / "myproject" / "geometry").mkdir(parents=True)
    thesis = some / "myproject" / "geometry" / "thesis.tex"
    thesis.write_text("years of work")
    case = _case(tmp_path, output_directory=str(some))
    assert main(["geometry", str(case)]) == 2
    err = capsys.readouterr().err
    assert str(some / "myproject") in err and "not made by fsi" in err
    assert thesis.read_text() == "years of work"
    assert not (some / "myproject" / "case.toml").exists()


def test_a_stage_folder_fsi_did_not_make_is_not_deleted(tmp_path, capsys):
    case = _case(tmp_path, output_directory=str(tmp_path / "out"))
    assert main(["geometry", str(case), "-q"]) == 0
    folder = tmp_path / "out" / "myproject"
    assert (folder / ".fsi-results").is_file() and (folder / "geometry" / ".fsi-stage").is_file()
    assert main(["geometry", str(case), "-q", "--force"]) == 0  # its own stage folder: rewritten
    notes = folder / "aero"
    notes.mkdir()
    (notes / "notes.txt").write_text("mine")
    assert main(["aero", str(case), "-q"]) == 2
    assert "not made by fsi" in capsys.readouterr().err and (notes / "notes.txt").read_text() == "mine"



def test_links_inside_a_results_folder_are_not_followed(tmp_path, capsys):
    """A stage folder or the lock that is a symbolic link is refused (exit 2, naming it), a report folder that is one
    is not written (a warning naming it), and what they point to is left alone: through a link a rerun would empty another case's stage folder or write beside a user's
    files (found in a review: the other folder was emptied, marker and all)."""
    case = _case(tmp_path, output_directory=str(tmp_path / "out"))
    (tmp_path / "other").mkdir()
    other = _case(tmp_path / "other", output_directory=str(tmp_path / "elsewhere"))
    assert main(["geometry", str(case), "-q"]) == 0 and main(["geometry", str(other), "-q"]) == 0
    folder, theirs = tmp_path / "out" / "myproject", tmp_path / "elsewhere" / "myproject" / "geometry"
    before = sorted(p.name for p in theirs.iterdir())
    for name in ("geometry", ".lock", "report"):
        target = theirs if name == "geometry" else tmp_path / f"victim{name}"
        path = folder / name
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)
        path.symlink_to(target)
        # the report is written after the stages: a run whose report is refused warns and keeps its exit status
        assert main(["run" if name == "report" else "geometry", str(case), "-q", "--force"]) == (
            0 if name == "report" else 2), name
        assert f"{path} is a symbolic link" in capsys.readouterr().err
        assert sorted(p.name for p in theirs.iterdir()) == before and not (tmp_path / f"victim{name}").exists()
        path.unlink()
    # the case's folder itself a link (a hostile-file trial: results/<name> pointing at an empty folder elsewhere,
    # which fsi adopted and wrote into)
    victim = tmp_path / "victim_empty"
    victim.mkdir()
    linked = tmp_path / "out2"
    linked.mkdir()
    (linked / "myproject").symlink_to(victim)
    assert main(["geometry", str(case), "-q", "--out", str(linked)]) == 2
    assert f"{linked / 'myproject'} is a symbolic link" in capsys.readouterr().err
    assert list(victim.iterdir()) == []


def test_a_result_file_gone_or_changed_makes_its_stage_run_again(tmp_path, capsys):
    """A file a stage wrote that was deleted or replaced since (its size and digest are in the summary), or a summary
    that is not a JSON object, makes that stage not up to date: it is computed again, with a note naming the file, instead
    of failing the stages that read it with an internal error (found in a review)."""
    case = _case(tmp_path, output_directory=str(tmp_path / "out"))
    assert main(["aero", str(case), "-q"]) == 0
    geometry = tmp_path / "out" / "myproject" / "geometry"
    (geometry / "lattice.npz").unlink()
    assert main(["aero", str(case)]) == 0
    err = capsys.readouterr().err
    assert f"{geometry / 'lattice.npz'} is missing or changed since the stage wrote it: computed again" in err
    assert (geometry / "lattice.npz").is_file()
    (geometry / "lattice.npz").write_bytes(b"junk")
    (tmp_path / "out" / "myproject" / "aero" / "summary.json").write_text("[]")
    assert main(["aero", str(case), "-q"]) == 0
    assert main(["aero", str(case), "-v"]) == 0  # both computed again: now up to date
    out = capsys.readouterr().out
    assert "[geometry] up to date" in out and "[aero] up to date" in out
    # one byte changed in place, the size kept (a user's trial: aero/history.h5 stayed "up to date", unreadable):
    # the summary's digests find it
    history = tmp_path / "out" / "myproject" / "aero" / "history.h5"
    data = bytearray(history.read_bytes())
    data[len(data) // 2] ^= 0xFF
    history.write_bytes(bytes(data))
    assert main(["aero", str(case)]) == 0
    assert f"{history} is missing or changed since the stage wrote it: computed again" in capsys.readouterr().err
    assert bytes(data) != history.read_bytes()
    # a summary edited by hand (a user's trial set aero's lift to 999 and its mean Z to NaN: "up to date", the report
    # showing 999 N) no longer matches the digest it keeps (fsi.store.record_digest): computed again
    summary_path = tmp_path / "out" / "myproject" / "aero" / "summary.json"
    summary = json.loads(summary_path.read_text())
    lift = summary["lift"]
    summary_path.write_text(summary_path.read_text().replace(f'"lift": {json.dumps(lift)}', '"lift": 999'))
    assert json.loads(summary_path.read_text())["lift"] == 999
    assert main(["aero", str(case)]) == 0
    assert f"{summary_path} is missing or changed since the stage wrote it: computed again" in capsys.readouterr().err
    assert json.loads(summary_path.read_text())["lift"] == lift
    # cut short or deleted, the summary is named too (a user's trial: recomputed without a word)
    summary_path.write_text(summary_path.read_text()[:100])
    assert main(["aero", str(case)]) == 0
    assert f"{summary_path} is missing or changed since the stage wrote it: computed again" in capsys.readouterr().err
    summary_path.unlink()
    assert main(["aero", str(case)]) == 0
    assert f"{summary_path} is missing or changed since the stage wrote it: computed again" in capsys.readouterr().err
    # the folder's marker deleted: the result, intact, is taken and marked again, so that its next recomputation may
    # replace the folder (a user's trial: taken as up to date, then refused as "not made by fsi")
    (summary_path.parent / ".fsi-stage").unlink()
    assert main(["aero", str(case), "-v"]) == 0
    assert "[aero] up to date" in capsys.readouterr().out and (summary_path.parent / ".fsi-stage").is_file()
    assert main(["aero", str(case), "-q", "--force"]) == 0


def test_paths_no_file_system_takes_are_refused_naming_the_key(tmp_path, capsys):
    """A NUL in a path key, or a file name longer than the file system takes, is a case error naming the key (exit 2),
    not an internal error (found in a review)."""
    assert main(["check", str(_case(tmp_path, output_directory="a\x00b"))]) == 2
    assert "run.output_directory: a path cannot hold a NUL character" in capsys.readouterr().err
    path = _case(tmp_path)
    data = tomllib.loads(path.read_text())
    data["wing"].update(planform="mesh", mesh_file="w" * 300 + ".stl")
    path.write_text(tomli_w.dumps(data))
    assert main(["check", str(path)]) == 2
    assert "wing.mesh_file: not a usable path (File name too long)" in capsys.readouterr().err


def test_numbers_beyond_any_flight_are_case_errors_naming_the_key(tmp_path, capsys):
    """A trim bound of 1e300 m/s or a given derivative of 1e308 passed fsi check and failed in the run (a diverged
    free wake for a prescribed one, an infinite eigenvalue; found in a review): now case errors naming the key."""
    path = _case(tmp_path)
    for section, values, key in (("trim", {"velocity_bounds": [3.0, 1e300]}, "trim.velocity_bounds[1]"),
                                 ("derivatives", {"Xu": 1e308}, "derivatives.Xu")):
        data = tomllib.loads(_case(tmp_path).read_text())
        data[section] = values
        path.write_text(tomli_w.dumps(data))
        assert main(["check", str(path)]) == 2
        assert f"{key}: Input should be less than or equal to" in capsys.readouterr().err

def test_a_case_file_cannot_name_a_scheduler(tmp_path, capsys):
    case = _case(tmp_path, scheduler="tcp://somewhere:8786")
    assert main(["check", str(case)]) == 2
    err = capsys.readouterr().err
    assert "run: `scheduler`: a case file may not choose where its work runs" in err
    assert "--scheduler" in err


def test_result_files_follow_the_umask(tmp_path):
    case = _case(tmp_path, output_directory=str(tmp_path / "out"))
    old = os.umask(0o022)
    try:
        assert main(["geometry", str(case), "-q"]) == 0
    finally:
        os.umask(old)
    mode = stat.S_IMODE((tmp_path / "out" / "myproject" / "geometry" / "summary.json").stat().st_mode)
    assert mode == 0o644


def test_output_directory_expands_the_home_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    monkeypatch.chdir(tmp_path)
    case = _case(tmp_path, output_directory="~/results")
    assert main(["geometry", str(case), "-q"]) == 0
    assert (tmp_path / "home" / "results" / "myproject" / "geometry" / "summary.json").is_file()
    assert not (tmp_path / "~").exists()


def test_an_empty_folder_is_adopted(tmp_path):
    (tmp_path / "out" / "myproject").mkdir(parents=True)
    case = _case(tmp_path, output_directory=str(tmp_path / "out"))
    assert main(["geometry", str(case), "-q"]) == 0
    assert (tmp_path / "out" / "myproject" / "case.toml").is_file()


def test_an_out_that_is_a_file_or_unwritable_is_a_user_error(tmp_path, capsys):
    case = _case(tmp_path)
    readme = tmp_path / "README.md"
    readme.write_text("# mine")
    assert main(["geometry", str(case), "--out", str(readme)]) == 2
    assert "cannot use the results folder" in capsys.readouterr().err and readme.read_text() == "# mine"
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):  # running as root: permissions do not bind
            return
        assert main(["geometry", str(case), "--out", str(locked)]) == 2
        assert "cannot use the results folder" in capsys.readouterr().err
    finally:
        locked.chmod(0o700)


def test_verbose_internal_errors_do_not_ask_for_verbose(tmp_path, capsys, monkeypatch):
    import fsi.cli

    def broken(args, stages, interrupted):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(fsi.cli, "_run", broken)
    assert main(["geometry", str(_case(tmp_path)), "-v"]) == 1
    err = capsys.readouterr().err
    assert "internal error: ZeroDivisionError: a bug" in err and "run with -v" not in err
    assert main(["geometry", str(_case(tmp_path))]) == 1
    assert "run with -v" in capsys.readouterr().err


def test_a_case_too_large_for_the_machine_is_refused_before_it_runs(tmp_path, capsys):
    """The size guard (issue 12): 200 x 500 panels per wing need a 2e5-square influence matrix (hundreds of GiB):
    `fsi check` refuses it with the estimate and the keys that drive it, and nothing is written; the bundled
    cases fit."""
    import tomllib

    from casedata import CASES
    from fsi.case import load_case
    from fsi.resources import GIB, memory_estimate, memory_problem

    path = _case(tmp_path)
    data = tomllib.loads(path.read_text())
    data["wing"].update(chordwise_panels=200, spanwise_panels=500)
    data["aero"] = {"max_cycles": 200}
    path.write_text(tomli_w.dumps(data))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "GiB of memory" in err and "wing.chordwise_panels x wing.spanwise_panels" in err
    assert main(["geometry", str(path), "--out", str(tmp_path / "out")]) == 0  # geometry alone needs no solver
    assert main(["aero", str(path), "--out", str(tmp_path / "out2")]) == 2 and not (tmp_path / "out2").exists()
    for case_path in CASES.glob("*.toml"):
        case = load_case(case_path)
        assert memory_problem(case, available=8 * GIB) is None, case_path
        assert memory_estimate(case).total < GIB
    # a fine skeleton whose skin moves with the lattice, or whose strong coupling takes the air's apparent mass: a dense
    # step matrix per phase (either couples every DOF)
    from fsi.case import parse_case

    flexible = tomllib.loads((CASES / "flexible-bird-wing.toml").read_text())
    for rod in flexible["structure"]["rods"]:
        rod["elements"] = 400
    problem = memory_problem(parse_case(flexible, CASES / "flexible-bird-wing.toml"), available=8 * GIB)
    assert problem is not None and 'structure.skin_mass = "interpolated"' in problem
    assert 'coupling.added_mass = "apparent"' in problem
    flexible["structure"]["skin_mass"] = "nodes"
    assert memory_problem(parse_case(flexible, CASES / "flexible-bird-wing.toml"), available=8 * GIB) is not None
    flexible["coupling"]["added_mass"] = "none"
    assert memory_problem(parse_case(flexible, CASES / "flexible-bird-wing.toml"), available=8 * GIB) is None
    flexible["structure"]["skin_mass"] = "interpolated"
    assert memory_problem(parse_case(flexible, CASES / "flexible-bird-wing.toml"), available=8 * GIB) is not None
    # the modes stage alone: its mass matrix is dense with the interpolated skin (a hostile-file trial: a rod of 10000
    # elements asked for 27 GiB, an internal error, where `fsi check` had refused the coupled run)
    from fsi.resources import modes_memory_problem

    for rod in flexible["structure"]["rods"]:
        rod["elements"] = 4000
    fine = parse_case(flexible, CASES / "flexible-bird-wing.toml")
    assert 'skin_mass = "nodes"' in modes_memory_problem(fine, available=8 * GIB)
    flexible["structure"]["skin_mass"] = "nodes"
    assert modes_memory_problem(parse_case(flexible, CASES / "flexible-bird-wing.toml"), available=8 * GIB) is None
    for case_path in CASES.glob("*.toml"):
        assert modes_memory_problem(load_case(case_path), available=8 * GIB) is None, case_path
    flexible["structure"]["skin_mass"] = "interpolated"
    fine_path = tmp_path / "fine.toml"
    fine_path.write_text(tomli_w.dumps(flexible))
    capsys.readouterr()
    assert main(["modes", str(fine_path), "--out", str(tmp_path / "out3")]) == 2 and not (tmp_path / "out3").exists()
    assert "the modes stage would need about" in capsys.readouterr().err


def test_a_full_disk_is_a_user_error_and_leaves_no_temporary_file(tmp_path, capsys, monkeypatch):
    """Issue 12: HDF5 crashed the process on a full disk; the space a result needs is now checked before the
    write, and a write that fails anyway (ENOSPC) ends as a user error with the path, without a .tmp left."""
    import errno
    import shutil
    from collections import namedtuple

    import fsi.store

    case = _case(tmp_path, output_directory=str(tmp_path / "out"))
    assert main(["geometry", str(case), "-q"]) == 0
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(fsi.store.shutil, "disk_usage", lambda path: usage(10**9, 10**9 - 1000, 1000))
    assert main(["aero", str(case), "-q"]) == 2  # its history.h5 needs more than 1 kB
    assert "not enough free space" in capsys.readouterr().err
    monkeypatch.setattr(fsi.store.shutil, "disk_usage", shutil.disk_usage)

    def full(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(fsi.store.os, "replace", full)
    assert main(["geometry", str(case), "-q", "--force"]) == 2
    assert "No space left on device" in capsys.readouterr().err
    assert not list((tmp_path / "out").rglob("*.tmp"))


def test_ctrl_c_inside_a_kernel_exits_130(tmp_path, capsys, monkeypatch):
    """numba turns a KeyboardInterrupt inside a kernel into a SystemError raised from it (issue 12: 2 of 24 Ctrl-Cs
    ended as 'internal error: SystemError'): the command exits 130 like any interrupt."""
    import fsi.cli

    def interrupted(args, stages, seen):
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as interrupt:
            raise SystemError("<numba kernel> returned a result with an exception set") from interrupt

    monkeypatch.setattr(fsi.cli, "_run", interrupted)
    assert main(["geometry", str(_case(tmp_path))]) == 130
    assert "interrupted" in capsys.readouterr().err


def _read_only(folder, monkeypatch):
    """Make the results folder unwritable: by its permissions, or (as root, whom permissions do not stop) by an
    injected EACCES on every open for writing below it."""
    if os.geteuid() != 0:
        for path in [folder, *folder.rglob("*")]:
            path.chmod(path.stat().st_mode & ~0o222)
        return
    import builtins

    real_open = builtins.open

    def guarded(file, mode="r", *args, **kwargs):
        if any(c in mode for c in "wax+") and str(folder) in str(os.path.abspath(file)):
            raise PermissionError(13, "Permission denied", str(file))
        return real_open(file, mode, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", guarded)
    import fsi.store

    def refuse(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(fsi.store.tempfile, "mkstemp", refuse)


def test_a_finished_read_only_results_folder_is_read_by_an_up_to_date_run(tmp_path, monkeypatch, capsys):
    case = _case(tmp_path, output_directory=str(tmp_path / "out"))
    assert main(["geometry", str(case), "-q"]) == 0
    folder = tmp_path / "out" / "myproject"
    before = {p: p.stat().st_mtime_ns for p in folder.rglob("*")}
    _read_only(folder, monkeypatch)
    try:
        assert main(["geometry", str(case)]) == 0, capsys.readouterr().err
        assert "up to date" in capsys.readouterr().out
        status = main(["geometry", str(case), "--force"])
        err = capsys.readouterr().err
        assert status == 2 and "not up to date" in err and "cannot be written" in err
    finally:
        monkeypatch.undo()
        for path in [folder, *folder.rglob("*")]:
            path.chmod(path.stat().st_mode | 0o200)
    assert {p: p.stat().st_mtime_ns for p in folder.rglob("*")} == before


def test_an_up_to_date_fsi_run_keeps_its_report_in_a_read_only_folder(tmp_path, monkeypatch, capsys):
    """`fsi run` (the whole pipeline) writes its report; run again on the read-only folder it writes nothing and
    exits 0, and with the report gone it still exits 0, with a warning that the report could not be written."""
    case = _case(tmp_path, output_directory=str(tmp_path / "out"), stages=["geometry"])
    assert main(["run", str(case), "-q"]) == 0
    folder = tmp_path / "out" / "myproject"
    assert (folder / "report" / "report.html").is_file()
    before = {p: p.stat().st_mtime_ns for p in folder.rglob("*")}
    _read_only(folder, monkeypatch)
    try:
        assert main(["run", str(case)]) == 0, capsys.readouterr().err
        assert "report       up to date" in capsys.readouterr().out
    finally:
        monkeypatch.undo()
        for path in [folder, *folder.rglob("*")]:
            path.chmod(path.stat().st_mode | 0o200)
    assert {p: p.stat().st_mtime_ns for p in folder.rglob("*")} == before
    (folder / "report" / "report.html").unlink()
    _read_only(folder, monkeypatch)
    try:
        assert main(["run", str(case)]) == 0
        err = capsys.readouterr().err
        assert "warning: the report was not written: cannot write" in err and "report.md" in err
    finally:
        monkeypatch.undo()
        for path in [folder, *folder.rglob("*")]:
            path.chmod(path.stat().st_mode | 0o200)


def test_a_case_problem_found_by_a_stage_leaves_nothing_of_that_run(tmp_path, monkeypatch, capsys):
    """Exit 2 means nothing was written: a stage that finds a problem of the case (fsi.errors.UserError) removes its
    own folder, and a results folder this run made is removed when nothing else was computed; stages computed
    before keep their results."""
    import dataclasses

    from fsi.errors import UserError
    from fsi.stages import REGISTRY

    def refuse(ctx):
        (ctx.dir / "half-written.npz").write_bytes(b"")
        raise UserError("aero: a problem of the case found while running")

    case = _case(tmp_path, output_directory=str(tmp_path / "out"))
    def replace(name):  # the registry loads a stage module once and keeps its Stage
        monkeypatch.setitem(REGISTRY._stages, name, dataclasses.replace(REGISTRY[name], func=refuse))

    replace("geometry")
    assert main(["geometry", str(case), "-q"]) == 2
    assert "found while running" in capsys.readouterr().err
    assert not (tmp_path / "out").joinpath("myproject").exists()
    monkeypatch.undo()
    assert main(["geometry", str(case), "-q"]) == 0
    replace("aero")
    assert main(["aero", str(case), "-q"]) == 2
    folder = tmp_path / "out" / "myproject"
    assert (folder / "geometry" / "summary.json").is_file() and not (folder / "aero").exists()


def test_what_a_stage_would_refuse_is_refused_by_fsi_check(tmp_path, capsys):
    """Problems the stages used to find only when they ran: the derivatives' runs about a given trim, a transfer whose
    RBF support reaches no skeleton node (coupling.rbf_radius), each naming the case file."""
    from casedata import spar_wing_case

    import tomllib

    data = tomllib.loads(_case(tmp_path).read_text())
    data["trim"] = {"given": True}
    data["derivatives"] = {"velocity_steps": [-0.5, 0.5], "alpha_steps_deg": [-1.0, 1.0]}
    path = tmp_path / "given.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["check", str(path)]) == 2
    assert "perturbed runs need a computed trim" in capsys.readouterr().err
    spar = spar_wing_case()
    spar["coupling"]["rbf_radius"] = 0.005  # stations 6.25 mm along the spar from its nearest node
    path = tmp_path / "spar.toml"
    path.write_text(tomli_w.dumps(spar))
    assert main(["check", str(path)]) == 2
    assert f"{path}: coupling.rbf_radius = 0.005 m" in capsys.readouterr().err  # the file named too


def test_a_case_that_will_take_long_says_so_and_the_quick_start_does_not(tmp_path, capsys):
    """The time estimate (fsi.resources.run_seconds, calibrated on benchmarks/uvlm.py's runs) makes fsi check and fsi
    run say how long a slow case may take, and which keys drive it; the bundled quick-start case gets no note."""
    import tomllib

    from casedata import CASES
    from fsi.case import load_case
    from fsi.resources import run_seconds

    data = tomllib.loads(_case(tmp_path).read_text())
    data["wing"]["spanwise_panels"] = 24
    data["aero"] = {"steps_per_cycle": 200}
    path = tmp_path / "long.toml"
    path.write_text(tomli_w.dumps(data))
    assert main(["check", str(path)]) == 0
    err = capsys.readouterr().err
    assert "fsi: note: this case may take long" in err and "aero.steps_per_cycle" in err
    assert main(["check", str(CASES / "bird-wing.toml")]) == 0
    assert "note" not in capsys.readouterr().err
    quick, slow = load_case(CASES / "bird-wing.toml"), load_case(path)
    assert run_seconds(quick) < 5.0 < 60.0 < run_seconds(slow)


def test_the_stage_estimates_divide_only_the_parallel_runs_over_the_workers():
    """fsi.resources.stage_seconds: the work (workers None) counts every run; the wall time on N workers divides the
    parallel batches (the trim's scan, the derivatives' perturbations) over them and not the trim's search, whose
    steps follow one another (on cases/dove-flexible.toml, trim with the tail incidence: 5 scan runs, then 14 in
    sequence, measured 2026-12-24), and every run on a worker takes its share of the cores: on 2 cores the one thread
    of each of 2 workers runs 1.33 times as long as the 2 threads of a serial run (docs/parallel.md; a trial's fsi
    check on 2 workers estimated half the wall time of the stages)."""
    import math

    import pytest

    from casedata import CASES
    from fsi.case import load_case
    from fsi.resources import TAIL_BALANCE_RUNS, run_seconds, stage_seconds, worker_slowdown

    case = load_case(CASES / "dove-flexible.toml")
    one = run_seconds(case)
    work, wall = stage_seconds(case, ["trim", "derivatives"]), stage_seconds(case, ["trim", "derivatives"], 2)
    scan, search = case.trim.scan_points, 4 * TAIL_BALANCE_RUNS
    slower = worker_slowdown(2)
    assert work["trim"] == pytest.approx(one * (scan + search))
    assert wall["trim"] == pytest.approx(one * slower * (math.ceil(scan / 2) + search))
    runs = len(case.derivatives.velocity_steps) + len(case.derivatives.alpha_steps_deg)
    assert work["derivatives"] == pytest.approx(one * runs)
    assert wall["derivatives"] == pytest.approx(one * slower * math.ceil(runs / 2))
    assert stage_seconds(case, ["aero"], 2) == stage_seconds(case, ["aero"])  # a stage of one run, in the process
    remote = stage_seconds(case, ["derivatives"], 2, local=False)  # a cluster's workers: cores of their own
    assert remote["derivatives"] == pytest.approx(one * math.ceil(runs / 2))
    assert worker_slowdown(1) == 1.0


def test_a_run_on_a_worker_takes_the_time_of_its_share_of_the_cores(monkeypatch):
    """On 2 cores each of 2 workers has one thread: 2^0.41 = 1.33 times a serial run's time (the rigid bird wing's
    derivative runs, 5.19 s on one thread against 3.91 s on two); on 16 cores, 2 workers of 8 threads, the same; 4
    workers on 2 cores share them, twice as slow again."""
    import pytest

    import fsi.executor as executor
    import fsi.resources as resources

    from fsi.resources import worker_slowdown

    for module in (executor, resources):
        monkeypatch.setattr(module, "usable_cores", lambda: 2)
    assert worker_slowdown(2) == pytest.approx(5.19 / 3.91, rel=0.01)
    assert worker_slowdown(4) == pytest.approx(2 * 5.19 / 3.91, rel=0.01)  # two one-thread runs on each core
    for module in (executor, resources):
        monkeypatch.setattr(module, "usable_cores", lambda: 16)
    assert worker_slowdown(2) == pytest.approx(2 ** 0.41)


def test_a_users_file_in_a_stage_folder_survives_its_recompute(tmp_path, capsys):
    """A hostile-file trial put aero/my_notes.txt in a stage folder, and a recompute deleted it without a word: the
    files a stage's summary does not list as its own are moved into the new result (a note says so), under a name
    the new result uses kept as .kept, and a stage that fails on the case keeps an old folder holding them."""
    case = _case(tmp_path, output_directory=str(tmp_path / "out"))
    assert main(["aero", str(case), "-q"]) == 0
    aero = tmp_path / "out" / "myproject" / "aero"
    (aero / "my_notes.txt").write_text("mine")
    (aero / "sub").mkdir()
    (aero / "sub" / "more.txt").write_text("also mine")
    capsys.readouterr()
    assert main(["aero", str(case), "-q", "--force"]) == 0
    err = capsys.readouterr().err
    assert "the files fsi did not write there are kept in it: my_notes.txt, sub/more.txt" in err
    assert (aero / "my_notes.txt").read_text() == "mine" and (aero / "sub" / "more.txt").read_text() == "also mine"
    assert main(["aero", str(case), "-v"]) == 0 and "[aero] up to date" in capsys.readouterr().out  # not a result file
    # a user's file under a name the new result writes (the old result did not list it): kept beside, as .kept
    from fsi.store import install_stage_folder

    new = tmp_path / "out" / "myproject" / ".aero.new"
    shutil.copytree(aero, new)
    (new / "my_notes.txt").write_text("the new result's own file of that name")
    assert install_stage_folder(new, aero) == ["my_notes.txt.kept", "sub/more.txt.kept"]
    assert (aero / "my_notes.txt.kept").read_text() == "mine"
    # a failed stage's partial result (no summary) took them: they are still known as the user's when it is replaced
    partial = tmp_path / "out" / "myproject" / ".aero.partial"
    partial.mkdir()
    (partial / ".fsi-stage").write_text("")
    assert install_stage_folder(partial, aero) == ["my_notes.txt", "my_notes.txt.kept", "sub/more.txt",
                                                   "sub/more.txt.kept"]
    again = tmp_path / "out" / "myproject" / ".aero.again"
    again.mkdir()
    (again / ".fsi-stage").write_text("")
    assert install_stage_folder(again, aero) == ["my_notes.txt", "my_notes.txt.kept", "sub/more.txt",
                                                 "sub/more.txt.kept"]
    # a stage that fails on a problem of the case discards its old result, but not one holding a user's files
    from fsi.store import discard_stage_folders

    discard_stage_folders(tmp_path / "out" / "myproject" / ".aero.new", aero)
    assert (aero / "my_notes.txt.kept").read_text() == "mine"
