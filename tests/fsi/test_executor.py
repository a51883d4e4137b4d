"""The executor (fsi/executor.py): results in order, and the same thread pools in every worker as in the
pipeline's process, which the same results on any worker count need."""

import math
import os

import pytest

from fsi.executor import LocalExecutor, make_executor, single_blas_thread, thread_settings, threads_per_worker


def test_serial_and_local_executors_return_results_in_order():
    items = [4.0, 9.0, 16.0, 25.0, 36.0]
    assert make_executor(1).map(math.sqrt, items) == [2.0, 3.0, 4.0, 5.0, 6.0]
    executor = make_executor(2)
    try:
        assert isinstance(executor, LocalExecutor)
        done = []
        assert executor.map(math.sqrt, items, progress=done.append) == [2.0, 3.0, 4.0, 5.0, 6.0]
        assert sum(done) == len(items)
    finally:
        executor.close()


@pytest.mark.parametrize("backend", ["processes", "dask local:2"])
def test_workers_run_one_blas_thread_in_every_blas_library(backend):
    """Every worker (local processes, a local Dask cluster) limits numpy's and scipy's own OpenBLAS to one thread
    (scipy's is loaded only by scipy.linalg: a limit set before it loads would miss it, and a blocked QR rounds
    differently with two threads, which the free wake carried to 0.1 % of a flexible run's mean forces), and runs
    cores // workers numba threads."""
    import scipy.linalg  # noqa: F401  (every BLAS library a run can load is loaded here too)

    if backend != "processes":
        pytest.importorskip("distributed")
    libraries = set(thread_settings()["blas"])
    executor = LocalExecutor(2) if backend == "processes" else make_executor(1, "local:2")
    try:
        reports = executor.map(thread_settings, range(2))
    finally:
        executor.close()
    for report in reports:
        assert report["numba"] == threads_per_worker(2)  # the usable cores (affinity) // 2
        if backend == "processes":
            assert libraries <= set(report["blas"]), report
        assert set(report["blas"].values()) == {1}, report


def test_a_worker_compiles_kernels_after_its_pool_preloaded_numba(tmp_path):
    """A process pool's forkserver imports the job function's module, and numba with it, before a worker sets its
    thread count: numba has read NUMBA_NUM_THREADS then, and the worker must not change the variable (numba's next
    compilation, a first run with a cold cache, refused to run: 'Cannot set NUMBA_NUM_THREADS to a different value
    once the threads have been launched'). In a process of its own: a process has one forkserver, whose preload the
    first pool of the process sets."""
    import subprocess
    import sys

    script = ("from fsi.executor import LocalExecutor\n"
              "from jobsamples import compiled_sum\n"
              "executor = LocalExecutor(2)\n"
              "try:\n"
              "    print(executor.map(compiled_sum, [10, 20, 30]))\n"
              "finally:\n"
              "    executor.close()\n")
    env = {key: value for key, value in os.environ.items() if key != "NUMBA_NUM_THREADS"}
    env["PYTHONPATH"] = os.pathsep.join([os.path.dirname(__file__), *sys.path])
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, cwd=tmp_path,
                          timeout=300)
    threads = threads_per_worker(2)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip() == str([(45.0, threads), (190.0, threads), (435.0, threads)])


def test_single_blas_thread_reaches_every_library_and_is_undone():
    import scipy.linalg  # noqa: F401

    before = thread_settings()["blas"]
    limiter = single_blas_thread()
    try:
        blas = thread_settings()["blas"]
        assert set(blas) == set(before) and set(blas.values()) == {1}
    finally:
        limiter.restore_original_limits()
    assert thread_settings()["blas"] == before


def test_threads_share_a_local_executor_and_stop_ends_them_all(tmp_path):
    """fsi batch's threads share one pool: a caller that stops early drops only its own queued jobs (the other
    thread's job still returns), and stop() ends every job and refuses the next one (Ctrl-C)."""
    import threading

    from fsi.errors import StageError
    from jobsamples import CountedJob, square

    executor = make_executor(2)
    executor.shared = True
    try:
        results = {}
        slow = threading.Thread(target=lambda: results.setdefault(
            "slow", executor.map(square, [CountedJob(3.0, str(tmp_path / "a.log"), seconds=1.0)])))
        slow.start()
        quick = executor.outcomes(square, [CountedJob(float(k), str(tmp_path / "b.log"), seconds=0.2) for k in range(6)])
        next(quick)
        quick.close()  # this caller stops after its first result
        slow.join(30)
        assert results["slow"] == [(9.0, -3.0)]
        executor.stop()
        with pytest.raises(StageError, match="stopped"):
            executor.map(square, [CountedJob(2.0, str(tmp_path / "c.log"))])
        assert not (tmp_path / "c.log").exists()
    finally:
        executor.close()


def test_a_caller_waiting_on_runs_that_stop_ends_is_told_so(tmp_path):
    """stop() from another thread (fsi batch's Ctrl-C) terminates the workers of a shared pool; a case's thread
    waiting on the runs those workers had must end too, with the StageError of a stop (not of a lost worker), and
    not wait for them forever: a user's trial found fsi batch --workers 2 hung after SIGINT in 5 of 6 tries, its case
    threads in as_completed on futures the abandoned pool never completed (LocalExecutor._completed; after it 0 of
    5 hung, measured with the trial's script). That race is not reproduced here: the pool notices its workers' end
    first (a review: 3 of 3 ended with the old wait too), so this checks that the caller ends and that the stop's
    error is the one it is told (the old code told it a worker had died)."""
    import threading
    import time

    from fsi.errors import StageError
    from jobsamples import CountedJob, square

    executor = make_executor(2)
    executor.shared = True
    outcome = {}

    def wait_for_runs():
        try:
            list(executor.outcomes(square, [CountedJob(float(k), str(tmp_path / "a.log"), seconds=60.0)
                                            for k in range(2)]))
        except StageError as error:
            outcome["error"] = error

    try:
        waiting = threading.Thread(target=wait_for_runs, daemon=True)
        waiting.start()
        deadline = time.monotonic() + 30.0
        while not (tmp_path / "a.log").exists() or len((tmp_path / "a.log").read_text().splitlines()) < 2:
            assert time.monotonic() < deadline, "the runs did not start"
            time.sleep(0.05)
        executor.stop()
        waiting.join(10.0)
        assert not waiting.is_alive(), "the caller still waits on runs whose workers were stopped"
        assert "stopped" in str(outcome["error"])
    finally:
        executor.close()


def test_stopped_workers_inside_a_long_compiled_call_are_killed(tmp_path):
    """A terminated worker runs its finalizers (fsi.executor._end_worker: no semaphore left for the resource tracker
    to report as leaked) only between bytecodes: one inside a compiled call that runs on would keep its process
    alive past stop() (a review measured 5.6 s for a 6 s kernel, and the parent's exit waiting on it). stop() kills
    what has not ended within TERMINATE_WAIT_S."""
    import threading
    import time

    from fsi.executor import TERMINATE_WAIT_S
    from jobsamples import long_compiled_call

    log = tmp_path / "started.log"
    executor = make_executor(2)
    executor.shared = True
    from fsi.errors import StageError

    def run():
        with pytest.raises(StageError, match="stopped"):
            list(executor.outcomes(long_compiled_call, [(str(log), 10**11)]))

    runner = threading.Thread(target=run, daemon=True)
    try:
        runner.start()
        deadline = time.monotonic() + 60.0
        while not log.exists():
            assert time.monotonic() < deadline, "the job did not start"
            time.sleep(0.05)
        processes = list(executor._pool._processes.values())
        start = time.monotonic()
        executor.stop()
        took = time.monotonic() - start
        assert not any(p.is_alive() for p in processes), "a worker outlived stop()"
        assert took < TERMINATE_WAIT_S + 5.0, took
        runner.join(10.0)
        assert not runner.is_alive()
    finally:
        executor.close()
