"""One compile per kernel and signature across the xdist workers of one test run.

Both workers start on files that call the same kernels, and each compiled its own copy
(a cold `make test` spent most of its time so). Here a cached kernel's compile takes a
file lock named after the kernel and its signature: the second worker waits for the
first, then loads what the first saved to numba's cache instead of compiling it again,
and the core it would have spent compiling is left to the other worker.

Why it cannot deadlock: a kernel's compile only asks for the kernels it calls (no kernel
calls itself), so locks are taken along the call graph; only the main thread takes them
(another thread could hold numba's in-process compiler lock), and a lock not had within
LOCK_WAIT seconds is given up on (that worker compiles as before).
"""

from __future__ import annotations

import hashlib
import shutil
import tempfile
import threading
import time
from pathlib import Path

LOCK_WAIT = 300.0


def install(controller_pid: int) -> bool:
    """Wrap numba's Dispatcher.compile for this worker process; False where it cannot (no
    fcntl, or a numba without the attributes relied on)."""
    try:
        import fcntl

        from numba.core.caching import FunctionCache
        from numba.core.dispatcher import Dispatcher
    except ImportError:
        return False
    original = getattr(Dispatcher, "compile", None)
    if original is None or getattr(original, "_cfplan_compile_once", False):
        return False
    folder = folder_of(controller_pid)
    folder.mkdir(exist_ok=True)
    main = threading.main_thread()

    def compile_once(self, sig):
        if not isinstance(self._cache, FunctionCache) or threading.current_thread() is not main:
            return original(self, sig)
        func = self.py_func
        key = f"{func.__module__}.{func.__qualname__}|{sig}".encode()
        path = folder / hashlib.sha1(key).hexdigest()
        with open(path, "a") as handle:
            locked = _lock(fcntl, handle.fileno())
            try:
                return original(self, sig)
            finally:
                if locked:
                    fcntl.flock(handle.fileno(), fcntl.LOCK_UN)

    compile_once._cfplan_compile_once = True
    Dispatcher.compile = compile_once
    return True


def _lock(fcntl, fd: int) -> bool:
    deadline = time.monotonic() + LOCK_WAIT
    while True:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            return True
        except BlockingIOError:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.01)


def folder_of(controller_pid: int) -> Path:
    """Where the locks of the test run whose xdist controller has this pid live."""
    return Path(tempfile.gettempdir()) / f"cfplan-compile-{controller_pid}"


def remove(controller_pid: int) -> None:
    """The run's locks, once its workers are gone (the controller's unconfigure)."""
    shutil.rmtree(folder_of(controller_pid), ignore_errors=True)


def make_scheduler(config, log):
    """xdist's whole-file scheduling with the second worker taking files from the other end
    of the queue: the two start on different concerns, so they compile different kernels at
    once instead of waiting for each other's."""
    from xdist.scheduler import LoadFileScheduling

    class FromBothEnds(LoadFileScheduling):
        def _assign_work_unit(self, node):
            if self.nodes.index(node) % 2 == 0:
                return super()._assign_work_unit(node)
            self.workqueue.move_to_end(next(reversed(self.workqueue)), last=False)
            return super()._assign_work_unit(node)

    return FromBothEnds(config, log)
