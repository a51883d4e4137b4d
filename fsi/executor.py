"""One interface for independent jobs: serial, local processes, or a Dask cluster.

``make_executor(workers, scheduler)`` returns an object with ``map(func, items)``
that calls ``func(item)`` for every item and returns the results in order. The
function must be a picklable top-level function. With ``workers == 1`` and no
scheduler the jobs run in this process; with more workers they run in local
processes (forked from a fork server, each with ``cores // workers`` numba threads
so the cores are not oversubscribed); with a scheduler address they are submitted to that
Dask cluster (``pip install '.[dask]'``).
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Callable, Iterable, Optional

from .errors import UserError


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


def _init_worker(threads: int) -> None:
    single_blas_thread()  # as in the pipeline (fsi.pipeline)
    os.environ["NUMBA_NUM_THREADS"] = str(threads)
    try:
        import numba

        numba.set_num_threads(threads)
    except Exception:  # numba not imported yet or threads fixed: the env var applies
        pass


class Executor:
    """Runs independent jobs; subclasses decide where."""

    workers: int = 1

    def map(self, func: Callable[[Any], Any], items: Iterable[Any], progress: Optional[Callable[[int], None]] = None) -> list:
        results = []
        for item in items:
            results.append(func(item))
            if progress:
                progress(1)
        return results

    def close(self) -> None:
        pass


class LocalExecutor(Executor):
    """Local worker processes, forked from a fork server.

    The fork server is a fresh interpreter that imports the job's module once (numpy,
    numba, the solver) and starts no threads, so forking it is safe with numba's
    thread pools and each worker starts in milliseconds instead of importing
    everything again (as spawned workers do).
    """

    def __init__(self, workers: int):
        import multiprocessing

        self.workers = workers
        self._context = multiprocessing.get_context("forkserver")
        self._pool: Optional[ProcessPoolExecutor] = None  # started on first use

    def map(self, func, items, progress=None):
        if self._pool is None:
            self._context.set_forkserver_preload([func.__module__])
            threads = max(1, (os.cpu_count() or 1) // self.workers)
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers, mp_context=self._context, initializer=_init_worker, initargs=(threads,)
            )
        futures = [self._pool.submit(func, item) for item in items]
        results = []
        for future in futures:
            results.append(future.result())
            if progress:
                progress(1)
        return results

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()


class DaskExecutor(Executor):
    """Jobs submitted to a Dask distributed scheduler."""

    def __init__(self, address: str):
        try:
            from dask.distributed import Client
        except ImportError:
            raise UserError("a Dask scheduler was given but dask.distributed is not installed: pip install '.[dask]'") from None
        try:
            self._client = Client(address, timeout="10s")
        except OSError as error:
            raise UserError(f"cannot reach the Dask scheduler at {address}: {error}") from None
        self.workers = max(1, len(self._client.scheduler_info().get("workers", {})))

    def map(self, func, items, progress=None):
        futures = self._client.map(func, list(items), pure=False)
        results = self._client.gather(futures)
        if progress:
            progress(len(results))
        return list(results)

    def close(self) -> None:
        self._client.close()


def make_executor(workers: int = 1, scheduler: Optional[str] = None) -> Executor:
    """The executor for `workers` local processes, or for the Dask cluster at `scheduler`."""
    if scheduler:
        return DaskExecutor(scheduler)
    if workers <= 1:
        return Executor()
    return LocalExecutor(workers)
