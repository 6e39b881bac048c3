"""Where labelling and tuning work runs: a local process pool or Dask distributed.

Local workers die with their parent: each asks the kernel for SIGKILL when its parent dies
(Linux prctl PR_SET_PDEATHSIG) and watches its parent id as a fallback, so a killed
`cfplan label` or `tune-fixed` leaves nothing running."""

from __future__ import annotations

import ctypes
import os
import signal
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

from cfplan.errors import CfplanError

PR_SET_PDEATHSIG = 1
PARENT_POLL_S = 0.5
WORKER_DIED = (
    "a worker died (out of memory or killed); every result written so far is kept: rerun "
    "the same command to resume"
)


def die_with_parent(parent_pid: int) -> None:
    """Worker initialiser: end this process when `parent_pid` goes away."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the watcher below still works
        pass

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os.kill(os.getpid(), signal.SIGKILL)
            time.sleep(PARENT_POLL_S)

    if os.getppid() != parent_pid:  # the parent died before the initialiser ran
        os.kill(os.getpid(), signal.SIGKILL)
    threading.Thread(target=watch, daemon=True, name="die-with-parent").start()


def check_workers(workers: int) -> int:
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise CfplanError(f"--workers must be a positive integer, got {workers!r}")
    return workers


class LocalPool:
    """A process pool over this machine's cores (spawn: each worker its own interpreter)."""

    def __init__(self, workers: int):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        self.pool = ProcessPoolExecutor(
            max_workers=check_workers(workers),
            mp_context=mp.get_context("spawn"),
            initializer=die_with_parent,
            initargs=(os.getpid(),),
        )

    def map(self, fn: Callable, *iterables) -> list:
        """[fn(*args)] in order, waiting for all."""
        from concurrent.futures.process import BrokenProcessPool

        try:
            return list(self.pool.map(fn, *iterables))
        except BrokenProcessPool:
            raise CfplanError(WORKER_DIED) from None

    def run(self, fn: Callable, tasks: list[tuple]) -> Iterator[Any]:
        """fn(*task) for every task, yielded as they finish."""
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        futures = [self.pool.submit(fn, *task) for task in tasks]
        try:
            for fut in as_completed(futures):
                try:
                    yield fut.result()
                except BrokenProcessPool:
                    raise CfplanError(WORKER_DIED) from None
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class DaskPool:
    """Dask distributed: an existing scheduler (SSH, SLURM via dask-jobqueue, Kubernetes...)
    or a local cluster. One task per item, retried if its worker dies."""

    def __init__(self, workers: int, scheduler: str | None):
        from distributed import Client, LocalCluster

        self.cluster = None
        if scheduler:
            if "://" not in scheduler:
                raise CfplanError(
                    f"--scheduler must be an address like tcp://HOST:PORT, got '{scheduler}'"
                )
            try:
                self.client = Client(scheduler, timeout="5s")
            except (OSError, TimeoutError, ValueError) as exc:
                reason = " ".join(str(exc).split())[:200]
                raise CfplanError(
                    f"cannot reach the Dask scheduler at {scheduler}: {reason}"
                ) from None
        else:
            self.cluster = LocalCluster(
                n_workers=check_workers(workers),
                threads_per_worker=1,
                processes=True,
                dashboard_address=None,
            )
            self.client = Client(self.cluster)

    def run(self, fn: Callable, tasks: list[tuple]) -> Iterator[Any]:
        from distributed import as_completed

        futures = [self.client.submit(fn, *task, retries=2, pure=False) for task in tasks]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            self.client.cancel(futures)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def open_pool(backend: str, workers: int, scheduler: str | None) -> LocalPool | DaskPool:
    if backend == "local":
        if scheduler:
            raise CfplanError("--scheduler needs --backend dask")
        return LocalPool(workers)
    if backend == "dask":
        return DaskPool(workers, scheduler)
    raise CfplanError(f"--backend must be local or dask, got '{backend}'")
