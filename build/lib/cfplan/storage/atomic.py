"""Writing a file so that a reader (or a crash) sees the old file or the new one, never half.

Every output of cfplan goes through `atomic_write`: the content is written to a hidden
temporary file beside the target and renamed over it only once it is complete; a failure
removes the temporary file and leaves the target as it was.
"""

from __future__ import annotations

import contextlib
import fcntl
import glob
import os
from collections.abc import Callable, Iterator
from pathlib import Path

from cfplan.errors import CfplanError


def temporary_beside(path: Path) -> Path:
    """The hidden temporary name used while `path` is being written (same folder)."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def remove_stale_temporaries(path: Path) -> None:
    """Delete the temporaries of `path` that a killed run left (their process is gone): a
    finished rerun leaves the folder as an uninterrupted run would."""
    for tmp in path.parent.glob(f".{glob.escape(path.name)}.*.tmp"):
        pid = tmp.name[len(path.name) + 2 : -len(".tmp")]
        if pid.isdigit() and int(pid) != os.getpid() and not _alive(int(pid)):
            tmp.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


@contextlib.contextmanager
def output_lock(path: str | Path) -> Iterator[None]:
    """Hold an exclusive lock on the output `path` for the block: a second cfplan run on
    the same output is refused at once instead of interleaving its writes with this one.
    The lock (an flock on a hidden file beside) dies with the process; the file is removed
    when the block ends, and one left by a killed run is taken over."""
    path = Path(path)
    lock = path.with_name(f".{path.name}.lock")
    try:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as exc:
        raise CfplanError(f"cannot write beside {path}: {exc.strerror}") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise CfplanError(
                f"another cfplan run is writing {path} now; wait for it to end or choose "
                "another --out"
            ) from None
        try:
            yield
        finally:
            lock.unlink(missing_ok=True)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_target(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it onto `path` when the block succeeds,
    delete it when the block raises."""
    path = Path(path)
    tmp = temporary_beside(path)
    try:
        yield tmp
        os.replace(tmp, path)
        remove_stale_temporaries(path)
    except OSError as exc:
        tmp.unlink(missing_ok=True)
        raise CfplanError(f"cannot write {path}: {exc.strerror or exc}") from None
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write(path: str | Path, write: Callable[[Path], None]) -> None:
    """Call write(tmp) and rename tmp onto `path` when it returns."""
    with atomic_target(path) as tmp:
        write(tmp)


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write(path, lambda tmp: tmp.write_text(text))
