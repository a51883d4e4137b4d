"""The job store (fsi/jobstore.py): each job's result kept under the hash of its inputs as it arrives, so an
interrupted stage computes only the missing jobs again, and a failed job is named while the others are kept
(issue 13). Executions are counted by the jobs themselves (tests/fsi/jobsamples.py), in any process."""

from __future__ import annotations

import json
import pickle

import pytest

from fsi.executor import LocalExecutor, make_executor
from fsi.jobstore import JobsFailed, JobStore, job_key
from jobsamples import CountedJob, executions, square


def _jobs(tmp_path, values=(1.0, 2.0, 3.0), **kw):
    return [CountedJob(v, str(tmp_path / "log"), **kw) for v in values]


def test_results_are_stored_and_a_second_map_computes_nothing(tmp_path):
    store = JobStore(tmp_path / "jobs")
    jobs = _jobs(tmp_path)
    assert store.map(make_executor(1), square, jobs) == [(1.0, -1.0), (4.0, -2.0), (9.0, -3.0)]
    assert (store.computed, store.reused) == (3, 0)
    again = JobStore(tmp_path / "jobs")
    assert again.map(make_executor(1), square, jobs) == [(1.0, -1.0), (4.0, -2.0), (9.0, -3.0)]
    assert (again.computed, again.reused) == (0, 3)
    assert executions(tmp_path / "log") == [1.0, 2.0, 3.0]  # each job ran once
    record = json.loads(store.path(job_key(square, jobs[1])).read_text())
    assert record["result"] == [4.0, -2.0] and record["job"] == "value = 2"


def test_only_the_missing_jobs_run_and_reuse_false_recomputes(tmp_path):
    store = JobStore(tmp_path / "jobs")
    store.map(make_executor(1), square, _jobs(tmp_path, (1.0, 2.0)))
    assert store.map(make_executor(1), square, _jobs(tmp_path, (1.0, 2.0, 5.0))) == [(1.0, -1.0), (4.0, -2.0),
                                                                                  (25.0, -5.0)]
    assert executions(tmp_path / "log") == [1.0, 2.0, 5.0]
    store.map(make_executor(1), square, _jobs(tmp_path, (1.0,)), reuse=False)  # --force
    assert executions(tmp_path / "log") == [1.0, 2.0, 5.0, 1.0]


def test_a_result_file_that_does_not_read_back_is_computed_again(tmp_path):
    store = JobStore(tmp_path / "jobs")
    jobs = _jobs(tmp_path, (2.0,))
    store.map(make_executor(1), square, jobs)
    store.path(job_key(square, jobs[0])).write_text('{"result": [4.0')  # torn by hand (writes are atomic)
    assert store.map(make_executor(1), square, jobs) == [(4.0, -2.0)]
    assert executions(tmp_path / "log") == [2.0, 2.0]


def test_a_result_edited_since_it_was_written_is_computed_again(tmp_path):
    """A record changed by hand (a user's trial added 1 N to a derivatives run's X: Xu turned from -0.008 to +0.989,
    taken without a word) no longer matches the digest it keeps (fsi.store.record_digest) and is computed again, as is
    one holding a string where a number was; one without the digest (an earlier version's) is taken as it is, as a
    summary without one is (hours of runs are not flown again for the change of format)."""
    store = JobStore(tmp_path / "jobs")
    jobs = _jobs(tmp_path, (2.0,))
    store.map(make_executor(1), square, jobs)
    path = store.path(job_key(square, jobs[0]))
    for edit in (lambda r: r["result"].__setitem__(0, 5.0), lambda r: r["result"].__setitem__(1, "lots")):
        record = json.loads(path.read_text())
        edit(record)
        path.write_text(json.dumps(record))
        assert store.map(make_executor(1), square, jobs) == [(4.0, -2.0)]
    assert executions(tmp_path / "log") == [2.0] * 3
    assert (store.computed, store.reused) == (1, 0)
    record = json.loads(path.read_text())
    record.pop("record_digest")
    path.write_text(json.dumps(record))
    assert store.map(make_executor(1), square, jobs) == [(4.0, -2.0)] and store.reused == 1
    assert executions(tmp_path / "log") == [2.0] * 3

def test_a_failed_job_is_named_the_others_kept_and_a_rerun_computes_only_it(tmp_path):
    block = tmp_path / "block"
    block.write_text("")
    jobs = _jobs(tmp_path) + [CountedJob(4.0, str(tmp_path / "log"), fail_while=str(block))]
    store = JobStore(tmp_path / "jobs")
    with pytest.raises(JobsFailed) as failed:
        store.map(make_executor(1), square, jobs)
    assert failed.value.failures == [("value = 4", "RuntimeError: cannot square 4 now")]
    assert "1 of 4 runs failed" in str(failed.value) and "value = 4" in str(failed.value)
    assert failed.value.exit_status == 1
    # every job's result by position, the failed one's message (a trim's scan leaves it out: stability.trim)
    assert failed.value.results == [(1.0, -1.0), (4.0, -2.0), (9.0, -3.0), None]
    assert failed.value.errors == {3: "RuntimeError: cannot square 4 now"}
    assert failed.value.stopped == frozenset()  # an internal error, not a run its case stopped (a StageError)
    copy = pickle.loads(pickle.dumps(failed.value))
    assert (copy.results, copy.errors, copy.stopped, str(copy)) == (failed.value.results, failed.value.errors,
                                                                    failed.value.stopped, str(failed.value))
    block.unlink()
    assert store.map(make_executor(1), square, jobs)[-1] == (16.0, -4.0)
    assert executions(tmp_path / "log") == [1.0, 2.0, 3.0, 4.0, 4.0]


def test_process_workers_store_every_result_in_any_completion_order(tmp_path):
    executor = LocalExecutor(2)
    try:
        store = JobStore(tmp_path / "jobs")
        values = [float(v) for v in range(1, 9)]
        assert store.map(executor, square, _jobs(tmp_path, values)) == [(v * v, -v) for v in values]
    finally:
        executor.close()
    assert sorted(executions(tmp_path / "log")) == values
    assert len(list((tmp_path / "jobs").glob("*.json"))) == 8


def test_a_new_stage_version_or_solver_code_makes_new_keys(tmp_path):
    """A stage whose version changed (its results change for the same inputs) never reuses the runs stored before."""
    jobs = _jobs(tmp_path, (2.0,))
    JobStore(tmp_path / "jobs", "1").map(make_executor(1), square, jobs)
    again = JobStore(tmp_path / "jobs", "2")
    again.map(make_executor(1), square, jobs)
    assert (again.computed, again.reused) == (1, 0) and executions(tmp_path / "log") == [2.0, 2.0]
    assert job_key(square, jobs[0], "1") != job_key(square, jobs[0], "2")


def test_a_changed_solver_source_makes_new_keys(monkeypatch):
    import fsi.jobstore

    job = CountedJob(2.0, "unused")
    before = job_key(square, job)
    monkeypatch.setattr(fsi.jobstore, "code_digest", lambda: "another solver")
    assert job_key(square, job) != before


def test_a_worker_process_that_dies_fails_the_map_with_a_message_and_the_pool_recovers(tmp_path):
    from fsi.errors import StageError

    executor = LocalExecutor(2)
    try:
        store = JobStore(tmp_path / "jobs")
        jobs = _jobs(tmp_path, (1.0,)) + [CountedJob(2.0, str(tmp_path / "log"), kill_once=str(tmp_path / "k"))]
        with pytest.raises(StageError, match="a worker process died"):
            store.map(executor, square, jobs)
        assert store.map(executor, square, jobs) == [(1.0, -1.0), (4.0, -2.0)]  # a new pool; the job runs again
    finally:
        executor.close()


def test_a_scheduler_address_that_is_none_is_a_user_error(tmp_path, capsys):
    pytest.importorskip("distributed")
    import tomli_w

    from casedata import MINIMAL_CASE
    from fsi.cli import main

    path = tmp_path / "c.toml"
    path.write_text(tomli_w.dumps(MINIMAL_CASE))
    assert main(["geometry", str(path), "--scheduler", "not-an-address", "--out", str(tmp_path / "o")]) == 2
    assert "--scheduler not-an-address" in capsys.readouterr().err and not (tmp_path / "o").exists()
