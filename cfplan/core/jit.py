"""`kernel`: numba.njit with an on-disk cache that a change in any kernel source invalidates.

numba stamps each cached kernel with its own source file only. A kernel that calls (and so
inlines) a kernel of another file keeps its stale machine code when only that other file
changes. Every cfplan kernel is therefore stamped with one hash of all the package's kernel
sources (the files that use this decorator): kernels live in the module of their concern,
and an edit anywhere recompiles what depends on it. The caches stay where numba puts them
(`__pycache__` beside the source, else the user-wide cache folder).
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

import numba
from numba.core import caching

try:
    import fcntl
except ImportError:  # Windows: each process compiles for itself
    fcntl = None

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


def _install() -> None:
    locators = caching.CacheImpl._locator_classes
    for locator in (UserWideLocator, InTreeLocator, UserProvidedLocator):  # first ends first
        if locator not in locators:
            locators.insert(0, locator)


_install()


def kernel(function=None, **options):
    """numba.njit(cache=True, **options) with the package-wide stamp, compiled by one
    process at a time (compiled_once); usable bare or called."""

    def decorate(fn):
        return compiled_once(numba.njit(cache=True, **options)(fn))

    return decorate if function is None else decorate(function)


_HELD: set[str] = set()  # the kernels' lock files this process holds


def compiled_once(dispatcher):
    """The dispatcher with its compile() (load from the on-disk cache, else compile and
    save) under a file lock beside its cache index: where several processes start on a cold
    cache (pytest's workers, labelling workers), one compiles a kernel and the others load
    it instead of compiling it too (a fresh `make test` compiled the closed loop's kernels
    in both workers at once, 25 s each). Locks follow calls (a kernel compiles the kernels
    it calls while it holds its own), and calls form no cycle: no two processes wait on
    each other. Without a writable cache folder, no lock."""
    compile_unlocked = dispatcher.compile
    lock_path = dispatcher._cache._cache_file._index_path + ".lock"

    def compile(sig):
        if fcntl is None or lock_path in _HELD:  # in its own compile: another signature
            return compile_unlocked(sig)
        try:
            handle = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError:
            return compile_unlocked(sig)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX)
            _HELD.add(lock_path)
            return compile_unlocked(sig)
        finally:
            _HELD.discard(lock_path)
            os.close(handle)  # releases the lock

    dispatcher.compile = compile
    return dispatcher
