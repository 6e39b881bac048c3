"""`kernel`: numba.njit with an on-disk cache that a change in any kernel source invalidates.

numba stamps each cached kernel with its own source file only. A kernel that calls (and so
inlines) a kernel of another file keeps its stale machine code when only that other file
changes. Every cfplan kernel is therefore stamped with one hash of all the package's kernel
sources (the files that use this decorator): kernels live in the module of their concern,
and an edit anywhere recompiles what depends on it. The caches stay where numba puts them
(`__pycache__` beside the source, else the user-wide cache folder).

Compile time counts on a fresh install (every process that finds no cache compiles: a
cold `make test` spends most of its time here). Kernels copy arrays into rows element by
element instead of assigning an array or tuple to a slice: for each such assignment numba
compiles an error path that formats both shapes as text, 1-2 s a process.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

import numba
from numba.core import caching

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
    """numba.njit(cache=True, **options) with the package-wide stamp; usable bare or called."""
    decorate = numba.njit(cache=True, **options)
    return decorate if function is None else decorate(function)
