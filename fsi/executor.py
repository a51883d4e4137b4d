"""One interface for independent jobs: serial, local processes, or a Dask cluster; the only place that decides
where jobs run.

``make_executor(workers, scheduler)`` returns an object with

- ``map(func, items)``: ``func(item)`` for every item, the results in order (the first failure raised);
- ``outcomes(func, items)``: (index, result, error) of every item as it completes, in completion order, a
  failing job's exception in ``error`` while the others go on (the job store, fsi.jobstore, writes each
  result the moment it arrives).

The function must be a picklable top-level function. Backends:

- ``workers == 1``, no scheduler: the jobs run in this process;
- ``workers > 1``: local processes forked from a fork server, each with ``cores // workers`` numba
  threads, so workers x threads never exceed the cores;
- ``scheduler = "local:N"``: a Dask ``LocalCluster`` of N single-thread worker processes started here, each
  with ``cores // N`` numba threads and one BLAS thread (``pip install '.[dask]'``);
- ``scheduler = "tcp://HOST:PORT"`` (or any Dask address): the running cluster there; its workers' thread
  counts are the cluster's (start them with ``--nthreads 1``, README "Running on a cluster");
- ``scheduler = "cluster"``: the batch-queue cluster that the case's [run.cluster] describes (dask-jobqueue,
  ``pip install '.[cluster]'``), started here and adapted between 0 and ``jobs`` queue jobs with the work
  waiting; each job runs ``cores`` single-thread workers with one numba and one BLAS thread each. Only the
  command line starts it: a case file (a document people share) describes the cluster but never submits
  anything by itself, and a job-script prologue (shell lines: code) comes from ``--cluster-prologue FILE``,
  never from the case.

An executor may be shared by threads of this process (``fsi batch`` flies several cases at once, each in its
own thread, on one executor): ``outcomes`` may be called from several threads at the same time, and one
caller that stops early cancels only its own queued jobs when the executor is ``shared``; ``stop()`` ends
every job in flight (Ctrl-C).

A Dask cluster that has had no worker for ``worker_timeout`` seconds (``--worker-timeout``) while runs wait,
or whose scheduler is lost, ends the stage with a StageError (exit 1) saying so; the job store keeps what
finished. On Dask a job whose worker is lost mid-job is run again on another by the scheduler (Dask's
``distributed.scheduler.allowed-failures``, 3 by default: the job counts as failed when that many workers
died running it); a job that raises is not repeated, its failure is the job's own (a diverging run fails
the same way every time) and is reported as it is.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
import time
from concurrent.futures import FIRST_COMPLETED, CancelledError, wait
from contextlib import contextmanager
from typing import Any, Callable, Iterable, Iterator, Optional

from .errors import StageError, UserError

WORKER_TIMEOUT_S = 120.0
"""Seconds a Dask cluster may have no worker while runs wait before the stage fails (``--worker-timeout``)."""
POLL_S = 1.0
"""Seconds between looks at a Dask cluster's workers, or at whether a local executor was stopped, while no run
finishes."""
STOP_WAIT_S = 30.0
"""Seconds a stopped Dask executor waits for the calls in flight on its client (each returns within POLL_S, or an
RPC's time to fail on a lost scheduler) before it closes the client anyway."""

Outcome = tuple[int, Any, Optional[BaseException]]
"""(index of the item, the job's result or None, the job's exception or None)."""


def single_blas_thread():
    """Limit every BLAS library of this process to one thread; returns the threadpoolctl limiter (its
    ``restore_original_limits()`` undoes it).

    The stages' dense algebra is small (hundreds of unknowns): a second OpenBLAS thread spinning beside
    numba's threads on two cores made a coupled run 1.6 times slower (measured on the flexible bird wing:
    2.9 s instead of 1.8 s). It is also a matter of reproducibility: a blocked QR (IQN-ILS) rounds
    differently with one and two threads, and the free wake carries that difference up to 0.1 % of the
    cycle-mean forces, so the same job must see the same thread count in the pipeline's process and in
    every local worker (Dask workers are the cluster's: their BLAS threads are not set here). threadpoolctl limits only the libraries loaded when it is called, so scipy.linalg (whose
    OpenBLAS is not numpy's) is loaded first; otherwise it would load later, unlimited.
    """
    import scipy.linalg  # noqa: F401  (loads scipy's own OpenBLAS, so that the limit reaches it)
    from threadpoolctl import threadpool_limits

    return threadpool_limits(limits=1, user_api="blas")


def thread_settings(_item=None) -> dict:
    """The thread pools of this process: numba's thread count and each loaded BLAS library's (a job function
    too, for asking the workers: ``executor.map(thread_settings, range(workers))``)."""
    import numba
    from threadpoolctl import threadpool_info

    return {"numba": numba.get_num_threads(),
            "blas": {info["filepath"]: info["num_threads"] for info in threadpool_info() if info["user_api"] == "blas"}}


TERMINATE_WAIT_S = 5.0
"""How long [s] terminated workers are given to run their finalizers (_end_worker) before they are killed: the 5 s the
stop waited for them before; a worker killed then leaves the resource tracker's leak warning (a loaded machine's
compilation, say), never a process behind."""


def _end_worker(signum, frame) -> None:
    """SIGTERM in a worker (LocalExecutor._abandon terminates them; a batch system's end of the job too): the
    process's finalizers, then its end. Python's default ends it at once, and the semaphores made in it (numba's
    thread-launch lock, tqdm's write lock) stayed registered with the resource tracker, which reported them as leaked
    after every interrupted fsi batch (a user's trial: 'There appear to be 4 leaked semaphore objects'). A SystemExit
    cannot do this: the pool's worker loop catches it inside a job and goes on. Python runs the handler between
    bytecodes, so a worker inside a compiled kernel or a LAPACK call ends when that call returns (the solvers' calls
    take milliseconds); LocalExecutor._abandon kills one that has not ended within TERMINATE_WAIT_S. Before Python
    3.11.7 the resource tracker's lock could not be taken again by a handler that interrupted its holder (CPython
    gh-109629): there the worker ends at once, as by default."""
    try:
        if sys.version_info >= (3, 11, 7):
            import multiprocessing.util

            multiprocessing.util._exit_function()  # a worker's normal end: the finalizers with an exit priority
    finally:
        os._exit(128 + signum)


def _init_worker(threads: int) -> None:
    # Ctrl-C reaches the whole process group: the pipeline's process stops its workers (LocalExecutor._abandon); a
    # worker of its own would print a KeyboardInterrupt traceback, idle or not
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, _end_worker)
    single_blas_thread()  # as in the pipeline (fsi.pipeline)
    if "numba" not in sys.modules:
        os.environ["NUMBA_NUM_THREADS"] = str(threads)  # read when numba is imported: its thread pool's size
        return
    # The pool's forkserver imported numba (with the job function's module) under the parent's environment: numba's
    # pool has that size, and the variable must keep it (every compilation re-reads it, and a changed value once the
    # threads run is an error: a first run with a cold cache failed so); the threads used are set instead.
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))


class Executor:
    """Runs independent jobs; subclasses decide where (this class: in this process, in order)."""

    workers: int = 1
    remote: bool = False  # the jobs run in other processes
    elastic: bool = False  # workers may join after it started (a Dask cluster): ``workers`` is the count at start
    local_cores: bool = True  # the workers share this machine's cores (a scheduler's elsewhere have their own)
    shared: bool = False  # set by a caller whose threads share this executor (module docstring)
    stopped: bool = False  # after stop(): no job starts any more

    def _refuse_when_stopped(self) -> None:
        if self.stopped:
            raise StageError("the runs were stopped (interrupted)")

    def outcomes(self, func: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Outcome]:
        """(index, result, error) of every item as its job completes (module docstring)."""
        self._refuse_when_stopped()
        for index, item in enumerate(items):
            try:
                yield index, func(item), None
            except Exception as error:  # a failed job is reported, the others still run
                yield index, None, error

    def map(self, func: Callable[[Any], Any], items: Iterable[Any], progress: Optional[Callable[[int], None]] = None) -> list:
        """The results of every item's job, in order; the first failure is raised (after the jobs in flight)."""
        items = list(items)
        results: list = [None] * len(items)
        failure = None
        for index, result, error in self.outcomes(func, items):
            if error is not None:
                failure = failure or error
                continue
            results[index] = result
            if progress:
                progress(1)
        if failure is not None:
            raise failure
        return results

    def stop(self) -> None:
        """End every job in flight now and start none after (Ctrl-C while threads share the executor: a thread
        between two stages must not start the next)."""
        self.stopped = True

    def close(self) -> None:
        pass


class Timed:
    """The job function ``func`` that also measures itself: ``Timed(func)(item)`` is (func(item), the seconds it
    took where it ran), for a progress estimate made from the jobs' own times rather than from their waits in the
    queue."""

    def __init__(self, func: Callable[[Any], Any]):
        self.func = func

    def __call__(self, item):
        start = time.perf_counter()
        result = self.func(item)
        return result, time.perf_counter() - start


def _module_of(func) -> str:
    """The module a job function comes from (the one a Timed wraps)."""
    return _module_of(func.func) if isinstance(func, Timed) else func.__module__


class LocalExecutor(Executor):
    """Local worker processes, forked from a fork server.

    The fork server is a fresh interpreter that imports the job's module once (numpy,
    numba, the solver) and starts no threads, so forking it is safe with numba's
    thread pools and each worker starts in milliseconds instead of importing
    everything again (as spawned workers do).
    """

    remote = True

    def __init__(self, workers: int):
        import multiprocessing

        self.workers = workers
        self._context = multiprocessing.get_context("forkserver")
        self._pool: Optional[ProcessPoolExecutor] = None  # started on first use
        self._lock = threading.Lock()  # the pool is started, and abandoned, by one thread at a time

    def _started_pool(self, func) -> ProcessPoolExecutor:
        with self._lock:
            self._refuse_when_stopped()
            if self._pool is None:
                self._context.set_forkserver_preload([_module_of(func)])
                self._pool = ProcessPoolExecutor(
                    max_workers=self.workers, mp_context=self._context, initializer=_init_worker,
                    initargs=(threads_per_worker(self.workers),))
            return self._pool

    def outcomes(self, func, items):
        pool = self._started_pool(func)
        futures: dict = {}
        finished = False
        try:
            for index, item in enumerate(items):
                try:
                    futures[pool.submit(func, item)] = index
                except RuntimeError:  # shut down meanwhile by another thread that found it broken
                    raise BrokenProcessPool("the pool was shut down") from None
            for future in self._completed(futures):
                error = future.exception()
                if isinstance(error, BrokenProcessPool):
                    raise error
                yield futures[future], (None if error is not None else future.result()), error
            finished = True
        except BrokenProcessPool:
            self._abandon(pool)
            self._refuse_when_stopped()  # its workers were ended by stop(), not lost
            raise StageError("a worker process died (killed, or out of memory: each worker needs the memory of one run, "
                             "fsi check's estimate; fewer --workers need less); the runs that finished are kept and a "
                             "rerun computes only the missing ones") from None
        finally:
            if not finished:  # interrupted (Ctrl-C, an error, the caller stopped)
                if self.shared:  # the other threads' jobs go on: only this caller's queued ones are dropped
                    for future in futures:
                        future.cancel()
                else:  # the runs in flight are stopped too
                    self._abandon(pool)

    def _completed(self, futures) -> Iterator:
        """``futures`` as they complete, as as_completed gives them, but ending in StageError once the executor is
        stopped: a pool abandoned by stop() from another thread (fsi batch's Ctrl-C) never completes the futures
        its terminated workers were running, and a caller waiting on them would hang (a user's trial: fsi batch
        --workers 2 did not exit after SIGINT in 5 of 6 tries)."""
        pending = set(futures)
        while pending:
            done, pending = wait(pending, timeout=POLL_S, return_when=FIRST_COMPLETED)
            yield from done
            if not done:
                self._refuse_when_stopped()

    def stop(self) -> None:
        with self._lock:  # a pool being started now sees stopped, or is the one abandoned
            self.stopped = True
            pool = self._pool
        self._abandon(pool)

    def _abandon(self, pool: Optional[ProcessPoolExecutor]) -> None:
        """Stop ``pool`` now, if it is still this executor's: queued runs cancelled, running ones ended with their
        processes (a new pool starts on the next map)."""
        with self._lock:
            if pool is None or pool is not self._pool:
                return
            self._pool = None
        processes = list(getattr(pool, "_processes", {}).values())  # ProcessPoolExecutor keeps them here
        try:
            pool.shutdown(wait=False, cancel_futures=True)
        finally:  # the workers ignore SIGINT: a second Ctrl-C here must not leave them running
            for process in processes:
                if process.is_alive():
                    process.terminate()
            deadline = time.monotonic() + TERMINATE_WAIT_S
            for process in processes:
                process.join(max(0.0, deadline - time.monotonic()))
            for process in processes:  # still in a long compiled call (_end_worker): at once, leaving the warning
                if process.is_alive():
                    process.kill()
                    process.join(5)

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()


def usable_cores() -> int:
    """The cores this process may run on: its CPU affinity (a container's or a batch job's cpuset), as numba counts
    them for its default thread count, else the machine's."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def threads_per_worker(workers: int) -> int:
    """numba threads of each of ``workers`` processes on this machine: usable cores // workers (at least 1)."""
    return max(1, usable_cores() // max(1, workers))


def _dask():
    try:
        from dask import distributed
    except ImportError:
        raise UserError("a Dask scheduler was given but dask.distributed is not installed: pip install '.[dask]'") from None
    return distributed


class DaskExecutor(Executor):
    """Jobs submitted to a Dask distributed scheduler: one at ``address``, or (``local_workers``) a
    ``LocalCluster`` of that many single-thread worker processes started for this executor and closed with it."""

    remote = True
    elastic = True

    def __init__(self, address: Optional[str] = None, local_workers: Optional[int] = None,
                 worker_timeout: float = WORKER_TIMEOUT_S):
        distributed = _dask()
        self._cluster = None
        self._open_gate()
        self.worker_timeout = float(worker_timeout)
        self.local_cores = local_workers is not None  # a LocalCluster's; a scheduler's workers run elsewhere
        if local_workers is not None:
            threads = threads_per_worker(local_workers)
            # Environment of the worker processes, read before their first kernel (cfd: OMP_WAIT_POLICY) and BLAS
            # call: one BLAS thread (the pipeline's own limit, fsi.executor.single_blas_thread) and cores // N numba
            # threads; the scheduler and its status pages (Dask always serves them) listen on the loopback only, the
            # pages at a free port (Dask's default 8787 may be taken). Any user of this machine can reach a loopback
            # scheduler: on a shared login node, use --workers instead.
            env = {"NUMBA_NUM_THREADS": str(threads), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                   "MKL_NUM_THREADS": "1"}
            self._cluster = distributed.LocalCluster(
                n_workers=local_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                dashboard_address="127.0.0.1:0", silence_logs=40, env=env)
            address = self._cluster.scheduler_address
        self.address = address
        try:
            self._client = distributed.Client(address, timeout="10s")
        except (OSError, ValueError, TypeError) as error:  # unreachable, or no Dask address at all
            self._close_cluster()
            raise UserError(f"--scheduler {address}: cannot reach a Dask scheduler there ({type(error).__name__}: "
                            f"{error}); give tcp://HOST:PORT, local:N or cluster") from None
        self.workers = max(1, len(self._client.scheduler_info().get("workers", {})))

    def outcomes(self, func, items):
        distributed = _dask()
        with self._calling():
            futures = self._client.map(func, list(items), pure=False)
        index = {future.key: k for k, future in enumerate(futures)}
        pending = set(futures)
        no_workers_since = [None]  # this call's own: several threads may wait on the cluster at once
        try:
            while pending:
                try:
                    with self._calling():
                        done, pending = distributed.wait(pending, timeout=POLL_S, return_when="FIRST_COMPLETED")
                except TimeoutError:
                    self._check_workers(len(pending), len(futures), no_workers_since)
                    continue
                # every finished run's result fetched before the first is handed on: a worker lost meanwhile would
                # take the results it holds with it
                batch = [(future, *self._result(future, len(pending) + len(done), len(futures), no_workers_since))
                         for future in done]
                for future, result, error in batch:
                    yield index[future.key], result, error
        except (CancelledError, OSError, distributed.comm.core.CommClosedError) as error:
            raise StageError(f"lost the Dask scheduler at {self.address} ({type(error).__name__}) with "
                             f"{len(pending)} of {len(futures)} runs left; run again when it is back: the finished "
                             "runs are kept and only the missing ones are computed") from None
        finally:
            self._cancel(pending)

    def _open_gate(self) -> None:
        """stop() closes the client while case threads may be calling it: a call that starts as the client's loop
        stops waits for ever (Client.cancel, in 2 of 8 Ctrl-Cs of fsi batch --scheduler local:2), so every call
        passes :meth:`_calling`, and stop() closes the client once the calls in flight are back."""
        self._calls = threading.Condition()
        self._in_flight = 0

    @contextmanager
    def _calling(self):
        """The span of one call on the client (each returns within POLL_S while the client runs); StageError once
        stop() was called."""
        with self._calls:
            self._refuse_when_stopped()
            self._in_flight += 1
        try:
            yield
        finally:
            with self._calls:
                self._in_flight -= 1
                self._calls.notify_all()

    def _cancel(self, futures) -> None:
        """Cancel ``futures`` on the scheduler, unless stop() closes the client (which cancels every future) or the
        client is not connected (the scheduler is gone: nothing to cancel)."""
        try:
            with self._calling():
                if self._client.status == "running":
                    self._client.cancel(list(futures))
        except Exception:  # stopped, or the scheduler went away meanwhile
            pass

    def _result(self, future, left: int, total: int, no_workers_since: list):
        """(result, None) or (None, the job's exception) of a finished future; waits while a lost worker's result is
        computed again, within the no-worker timeout."""
        while True:
            if future.status == "cancelled":
                raise CancelledError()
            if future.status == "error":
                with self._calling():
                    return None, future.exception()
            try:
                with self._calling():
                    return future.result(timeout=POLL_S), None
            except TimeoutError:
                if future.status == "error":
                    continue
                self._check_workers(left, total, no_workers_since)
            except (CancelledError, StageError):  # StageError: stopped
                raise
            except Exception as error:  # the job's failure, or Dask's (KilledWorker: its workers kept dying)
                if future.status in ("error", "lost", "finished"):
                    return None, error
                raise

    def _check_workers(self, left: int, total: int, no_workers_since: list) -> None:
        """StageError once the cluster has had no worker for ``worker_timeout`` seconds, counted from
        ``no_workers_since[0]`` (the caller's; set here) (an RPC: raises OSError when the scheduler is gone)."""
        with self._calling():
            working = bool(self._client.nthreads())
        if working:
            no_workers_since[0] = None
            return
        no_workers_since[0] = no_workers_since[0] or time.monotonic()
        if time.monotonic() - no_workers_since[0] > self.worker_timeout:
            raise StageError(
                f"the Dask cluster at {self.address} has had no worker for {self.worker_timeout:g} s with {left} of "
                f"{total} runs left; start workers (or raise --worker-timeout) and run again: the finished runs are "
                "kept and only the missing ones are computed")

    def stop(self) -> None:
        with self._calls:  # no call starts any more; the ones in flight come back before the client closes
            self.stopped = True
            self._calls.wait_for(lambda: self._in_flight == 0, timeout=STOP_WAIT_S)
        self.close()  # the client's futures are cancelled with it; the waiting threads end with a StageError

    def _close_cluster(self) -> None:
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def close(self) -> None:
        try:
            self._client.close()
        finally:
            self._close_cluster()


WORKER_ENVIRONMENT = {"NUMBA_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                      "MKL_NUM_THREADS": "1"}
"""The environment of a batch-queue job's workers: one thread of each kind per single-thread worker."""


def jobqueue_cluster(cluster, prologue: tuple[str, ...] = ()):
    """The dask-jobqueue cluster object of a [run.cluster] section (``fsi.case.general.Cluster``), not scaled: no
    job is submitted until it adapts to work. ``prologue``: the user's own job-script lines (--cluster-prologue)."""
    try:
        import dask_jobqueue
    except ImportError:
        raise UserError("run.cluster needs dask-jobqueue: pip install '.[cluster]'") from None
    kinds = {"slurm": dask_jobqueue.SLURMCluster, "pbs": dask_jobqueue.PBSCluster, "sge": dask_jobqueue.SGECluster}
    options = dict(cores=cluster.cores, processes=cluster.cores, memory=cluster.memory, walltime=cluster.walltime,
                   job_script_prologue=[*prologue, *(f"export {k}={v}" for k, v in WORKER_ENVIRONMENT.items())],
                   silence_logs="error")
    if cluster.queue:
        options["queue"] = cluster.queue
    if cluster.account:
        options["account"] = cluster.account
    return kinds[cluster.kind](**options)


class JobqueueExecutor(DaskExecutor):
    """Jobs on a batch-queue cluster of Dask workers (module docstring), closed with the executor."""

    def __init__(self, cluster, prologue: tuple[str, ...] = ()):
        _dask()
        self._open_gate()  # DaskExecutor.__init__ is not called: its client is another's
        self.worker_timeout = float("inf")  # queue jobs may wait for hours before their workers start
        self.local_cores = False  # the queue's nodes
        self._cluster = jobqueue_cluster(cluster, prologue)
        self.address = f"{self._cluster.scheduler_address} ([run.cluster], {cluster.kind})"
        self._cluster.adapt(minimum_jobs=0, maximum_jobs=cluster.jobs)
        from dask.distributed import Client

        try:
            self._client = Client(self._cluster)
        except Exception:
            self._close_cluster()
            raise
        self.workers = cluster.jobs * cluster.cores


def make_executor(workers: int = 1, scheduler: Optional[str] = None, cluster=None,
                  prologue: tuple[str, ...] = (), worker_timeout: float = WORKER_TIMEOUT_S) -> Executor:
    """The executor of the command line's ``--workers`` / ``--scheduler`` (module docstring); ``cluster``: the case's
    [run.cluster] (used only with ``scheduler = "cluster"``); ``prologue``: the job-script lines of
    --cluster-prologue."""
    if scheduler == "cluster":
        if cluster is None:
            raise UserError("--scheduler cluster starts the cluster of the case's [run.cluster], and the case has none")
        return JobqueueExecutor(cluster, prologue)
    if scheduler:
        if scheduler.startswith("local:"):
            count = scheduler[len("local:"):]
            if not count.isdigit() or int(count) < 1:
                raise UserError(f"--scheduler {scheduler}: 'local:N' starts N local Dask workers, N a positive integer")
            return DaskExecutor(local_workers=int(count), worker_timeout=worker_timeout)
        return DaskExecutor(scheduler, worker_timeout=worker_timeout)
    if workers <= 1:
        return Executor()
    return LocalExecutor(workers)
