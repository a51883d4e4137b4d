"""Crash safety: a run killed (SIGKILL) in the middle of a stage leaves only complete
files; the rerun finishes, and its results equal those of an uninterrupted run."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import zipfile

import numpy as np
import pytest
import tomli_w

from casedata import MINIMAL_CASE

CASE = {
    **MINIMAL_CASE,
    "case": {"name": "crash"},
    "wing": {**MINIMAL_CASE["wing"], "chordwise_panels": 3, "spanwise_panels": 6},
    "aero": {"steps_per_cycle": 20, "cycles": 6},
}


def fsi(args, **kw):
    return subprocess.Popen([sys.executable, "-m", "fsi.cli", *args, "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, **kw)


def finished(proc, timeout: float) -> tuple[int, str]:
    """(exit status, stderr) of a run, its pipe closed."""
    try:
        _, err = proc.communicate(timeout=timeout)
    finally:
        proc.kill()
        if proc.stderr:
            proc.stderr.close()
    return proc.returncode, err.decode(errors="replace")


def inside_stage(proc, stage_dir, delay: float) -> None:
    """Wait until the run has made the staging folder of ``stage_dir`` (the stage started: fsi.store.
    fresh_stage_folder), then ``delay`` seconds; the run still running."""
    staging = stage_dir.with_name(f".{stage_dir.name}.new")
    deadline = time.time() + 120
    while not staging.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.005)
    time.sleep(delay)
    assert proc.poll() is None, "the run ended before it could be stopped"


def all_files_complete(folder) -> None:
    for path in folder.rglob("*"):
        if not path.is_file() or path.name == ".lock":
            continue
        assert not path.name.endswith(".tmp") or path.name.startswith("."), path
        if path.name.startswith("."):
            continue  # a temporary file never renamed: not a result
        if path.suffix == ".json":
            json.loads(path.read_text())
        elif path.suffix == ".npz":
            with zipfile.ZipFile(path) as z:
                assert z.testzip() is None
        elif path.suffix == ".h5":
            import h5py

            with h5py.File(path, "r"):
                pass


@pytest.mark.slow
def test_killed_run_resumes_and_matches_an_uninterrupted_one(tmp_path):
    case_path = tmp_path / "crash.toml"
    case_path.write_text(tomli_w.dumps(CASE))
    reference = tmp_path / "reference"
    status, err = finished(fsi(["run", str(case_path), "--stages", "aero", "--out", str(reference)]), 300)
    assert status == 0, err

    out = tmp_path / "killed"
    proc = fsi(["run", str(case_path), "--stages", "aero", "--out", str(out)])
    aero_dir = out / "crash" / "aero"
    inside_stage(proc, aero_dir, 0.3)  # well inside the aero stage (several seconds long)
    os.kill(proc.pid, signal.SIGKILL)
    finished(proc, 30)

    assert (out / "crash" / "geometry" / "summary.json").is_file()
    assert not (aero_dir / "summary.json").exists()
    all_files_complete(out)

    status, err = finished(fsi(["run", str(case_path), "--stages", "aero", "--out", str(out)]), 300)
    assert status == 0, err
    all_files_complete(out)
    got = json.loads((aero_dir / "summary.json").read_text())
    want = json.loads((reference / "crash" / "aero" / "summary.json").read_text())
    for key in ("X", "Y", "Z", "L", "M", "N"):
        assert got["mean"][key] == pytest.approx(want["mean"][key], rel=1e-12, abs=1e-15)
    assert got["inputs_hash"] == want["inputs_hash"]
    import h5py

    with h5py.File(aero_dir / "history.h5") as a, h5py.File(reference / "crash" / "aero" / "history.h5") as b:
        np.testing.assert_allclose(a["forces"][...], b["forces"][...], rtol=1e-12, atol=1e-15)


@pytest.mark.slow
def test_a_recompute_killed_midway_leaves_the_old_result(tmp_path):
    """DESIGN.md §6: a run killed at any moment leaves the old result or the new one. A stage recomputed with
    --force writes into its staging folder and replaces the old result only when it is done: killed in the middle,
    the old result is still there, whole, and a rerun finds it up to date."""
    case_path = tmp_path / "crash.toml"
    case_path.write_text(tomli_w.dumps(CASE))
    status, err = finished(fsi(["run", str(case_path), "--stages", "aero", "--out", str(tmp_path)]), 300)
    assert status == 0, err
    aero_dir = tmp_path / "crash" / "aero"
    before = {p.name: p.read_bytes() for p in aero_dir.iterdir()}
    assert "summary.json" in before and "history.h5" in before

    proc = fsi(["run", str(case_path), "--stages", "aero", "--out", str(tmp_path), "--force"])
    inside_stage(proc, aero_dir, 0.3)
    os.kill(proc.pid, signal.SIGKILL)
    finished(proc, 30)
    assert {p.name: p.read_bytes() for p in aero_dir.iterdir()} == before
    all_files_complete(tmp_path)

    status, err = finished(fsi(["run", str(case_path), "--stages", "aero", "--out", str(tmp_path)]), 300)
    assert status == 0, err
    assert {p.name: p.read_bytes() for p in aero_dir.iterdir()} == before  # up to date: not computed again


@pytest.mark.parametrize("delay", [0.05, 0.4, 0.9])
def test_ctrl_c_during_the_kernels_exits_130_with_one_line(tmp_path, delay):
    """SIGINT while the aero stage's numba kernels run (issue 12: in 2 of 24 tries it surfaced as an internal error,
    a SystemError raised from the KeyboardInterrupt inside a kernel): always exit 130 and one line, no traceback,
    and no torn file."""
    case_path = tmp_path / "crash.toml"
    case_path.write_text(tomli_w.dumps({**CASE, "aero": {"steps_per_cycle": 40, "cycles": 12}}))  # ~3 s of kernels
    out = tmp_path / "out"
    proc = fsi(["run", str(case_path), "--stages", "aero", "--out", str(out)])
    aero_dir = out / "crash" / "aero"
    inside_stage(proc, aero_dir, delay)
    proc.send_signal(signal.SIGINT)
    status, err = finished(proc, 60)
    assert status == 130, err
    assert err.strip().splitlines()[-1] == "fsi: interrupted", err
    assert "Traceback" not in err and "internal error" not in err, err
    assert not (aero_dir / "summary.json").exists()  # interrupted inside the stage
    all_files_complete(out)


def test_ctrl_c_in_a_ctypes_callback_is_delivered_again():
    """A SIGINT handled while Python code called back through ctypes runs (llvmlite's object-cache callback as numba
    loads its cache: seen once in CI at 0.05 s, the KeyboardInterrupt printed as "Exception ignored on calling ctypes
    callback function" and dropped, and the run exited 0) is not raised there but delivered again a moment later, so
    the command still ends interrupted."""
    from fsi.cli import _in_ctypes_callback, _Interrupts

    namespace = {}
    exec(compile("def callback(): pass", "/venv/site-packages/llvmlite/binding/executionengine.py", "exec"), namespace)
    inside = type("Frame", (), {"f_code": namespace["callback"].__code__, "f_back": None})()
    assert _in_ctypes_callback(inside) and not _in_ctypes_callback(sys._getframe())
    with _Interrupts() as interrupts:
        interrupts._handler(signal.SIGINT, inside)  # returns: an exception raised here would be dropped
        with pytest.raises(KeyboardInterrupt):
            time.sleep(2.0)
    assert interrupts.seen


@pytest.mark.parametrize("signum, to_group, expected", [(signal.SIGINT, True, 130), (signal.SIGTERM, False, 143)])
def test_an_interruption_stops_a_pooled_batch_and_its_workers(tmp_path, signum, to_group, expected):
    """While two cases fly on two workers (fsi.batch: the cases in threads, their runs on one pool): SIGINT to the
    process group (a terminal's Ctrl-C) exits 130, SIGTERM to the fsi process alone (kill, timeout, a batch system
    ending a job) 143; either way the one line, no traceback, no torn file, no stage result, and no process of the
    group left behind: the pool is stopped and no case thread starts another job (SIGTERM, at Python's default, ended
    the process at once and left the fork server and its workers running, re-parented: a user's trial), and no
    semaphore of a terminated worker reported as leaked (another trial: 'There appear to be 4 leaked semaphore
    objects', numba's and tqdm's locks, left registered by workers ended without their finalizers)."""
    paths = []
    for name in ("c1", "c2"):
        path = tmp_path / f"{name}.toml"
        path.write_text(tomli_w.dumps({**CASE, "case": {"name": name}, "aero": {"steps_per_cycle": 40, "cycles": 12}}))
        paths.append(str(path))
    out = tmp_path / "out"
    proc = fsi(["batch", *paths, "--stages", "aero", "--out", str(out), "--workers", "2"], start_new_session=True)
    for name in ("c1", "c2"):
        inside_stage(proc, out / name / "aero", 0.0)
    time.sleep(0.3)
    if to_group:
        os.killpg(proc.pid, signum)
    else:
        proc.send_signal(signum)
    status, err = finished(proc, 60)
    assert status == expected, err
    assert "fsi: interrupted" in err and "Traceback" not in err and "internal error" not in err, err
    # stderr read to its end: the resource tracker's too, which reports leaks as it ends, after fsi
    assert "leaked" not in err, err
    deadline = time.time() + 10
    while time.time() < deadline:
        try:
            os.killpg(proc.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.1)
    else:
        raise AssertionError("processes of the batch's group are still running")
    assert not (out / "c1" / "aero" / "summary.json").exists() and not (out / "c2" / "aero" / "summary.json").exists()
    all_files_complete(out)
    # the table of what is there, each case interrupted (a user's trial found no table after a Ctrl-C)
    states = [line.rsplit(",", 1)[-1] for line in (out / "batch.csv").read_text().splitlines()[1:]]
    assert states == ["interrupted (Ctrl-C): rerun fsi batch to finish it"] * 2, states
