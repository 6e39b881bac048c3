"""`kernel`: numba.njit with an on-disk cache that a change in any kernel source invalidates.

numba stamps each cached kernel with its own source file only. A kernel that calls (and so
inlines) a kernel of another file keeps its stale machine code when only that other file
changes. Every cfplan kernel is therefore stamped with one hash of all the package's kernel
sources (the files that use this decorator): kernels live in the module of their concern,
and an edit anywhere recompiles what depends on it. The caches stay where numba puts them
(`__pycache__` beside the source, else the user-wide cache folder).

Compile time counts on a fresh install (every process that finds no cache compiles: a
cold `make test` spends most of its time here). Processes that start together (label's
workers, the closed loop's re-plan worker beside its loop, the test workers and the
commands they run) would each compile the same kernels at once: a kernel's compile
therefore takes a file lock named after it and its signature, and a process that finds it
held waits, then loads what the holder saved to the cache (compile_once).

Kernels copy arrays into rows element by element instead of assigning an array or tuple to
a slice: for each such assignment numba compiles an error path that formats both shapes as
text, 1-2 s a process.
"""

from __future__ import annotations

import functools
import hashlib
import os
import tempfile
import threading
import time
from pathlib import Path

import numba
from numba.core import caching, event

from cfplan.core import first_compile

PACKAGE = Path(__file__).resolve().parents[1]
MARKER = b"from cfplan.core.jit import"


@functools.lru_cache(maxsize=4)
def package_stamp(root: Path = PACKAGE) -> bytes:
    """sha256 over the sources under root of every module with kernels (and this one's);
    computed once per process (the sources of a running process do not change under it)."""
    digest = hashlib.sha256(numba.__version__.encode())
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if MARKER in text or path.name == "jit.py":
            digest.update(str(path.relative_to(root)).encode() + b"\0" + text)
    return digest.digest()


def _in_package(py_file: str) -> bool:
    return Path(py_file).resolve().is_relative_to(PACKAGE)


class _PackageStamped:
    """Mixin for numba's source-backed locators: the stamp is the package's, not the file's."""

    def get_source_stamp(self):
        return package_stamp()

    @classmethod
    def from_function(cls, py_func, py_file):
        if not _in_package(py_file):
            return None
        return super().from_function(py_func, py_file)


class UserProvidedLocator(_PackageStamped, caching.UserProvidedCacheLocator):
    pass  # NUMBA_CACHE_DIR, when set


class InTreeLocator(_PackageStamped, caching.InTreeCacheLocator):
    pass


class UserWideLocator(_PackageStamped, caching.UserWideCacheLocator):
    pass


LOCK_WAIT = 300.0  # s: a lock not had by then is given up on (the process compiles itself)


def lock_folder() -> Path:
    """Where the compile locks of this user's processes live (one empty file a kernel and
    signature; a lock dies with the process that holds it)."""
    user = os.getuid() if hasattr(os, "getuid") else 0
    return Path(tempfile.gettempdir()) / f"cfplan-compile-locks-{user}"


def lock_path(dispatcher, sig) -> Path:
    """The lock file of one kernel's compile for one signature."""
    func = dispatcher.py_func
    key = f"{func.__module__}.{func.__qualname__}|{sig}".encode()
    return lock_folder() / hashlib.sha1(key).hexdigest()


def _stamped(dispatcher) -> bool:
    """A cfplan kernel that numba caches under the package stamp."""
    locator = getattr(getattr(dispatcher._cache, "_impl", None), "locator", None)
    return isinstance(locator, _PackageStamped)


def compile_once(original):
    """Dispatcher.compile, taking the kernel's lock around it. Cannot deadlock: a kernel's
    compile asks only for the kernels it calls (none calls itself), so locks are taken
    along the call graph; only the main thread takes them (another thread may hold numba's
    in-process compiler lock); and waits end after LOCK_WAIT."""
    import fcntl

    main = threading.main_thread()

    def compile(self, sig):
        if threading.current_thread() is not main or not _stamped(self):
            return original(self, sig)
        try:
            lock_folder().mkdir(mode=0o700, exist_ok=True)
            handle = open(lock_path(self, sig), "a")  # noqa: SIM115  (closed just below)
        except OSError:  # no writable temp folder: compile without
            return original(self, sig)
        with handle:
            locked = _lock(fcntl, handle.fileno())
            try:
                return original(self, sig)  # loads what a holder before saved, if it did
            finally:
                if locked:
                    fcntl.flock(handle.fileno(), fcntl.LOCK_UN)

    compile._cfplan_compile_once = True
    return compile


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


class _FirstCompile(event.Listener):
    """Tells cfplan.core.first_compile when a cfplan kernel's compile starts (numba sends
    the event only after its cache had nothing to load)."""

    def on_start(self, ev) -> None:
        if _in_package(ev.data["dispatcher"].py_func.__code__.co_filename):
            first_compile.started()

    def on_end(self, ev) -> None:
        pass


def _install() -> None:
    event.register("numba:compile", _FirstCompile())
    locators = caching.CacheImpl._locator_classes
    for locator in (UserWideLocator, InTreeLocator, UserProvidedLocator):  # first ends first
        if locator not in locators:
            locators.insert(0, locator)
    try:
        import fcntl  # noqa: F401  (POSIX; elsewhere each process compiles alone)

        from numba.core.dispatcher import Dispatcher
    except ImportError:
        return
    current = getattr(Dispatcher, "compile", None)
    if current is not None and not getattr(current, "_cfplan_compile_once", False):
        Dispatcher.compile = compile_once(current)


_install()


def kernel(function=None, **options):
    """numba.njit(cache=True, **options) with the package-wide stamp; usable bare or called."""
    decorate = numba.njit(cache=True, **options)
    return decorate if function is None else decorate(function)
