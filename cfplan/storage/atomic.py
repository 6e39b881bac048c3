"""Writing a file so that a reader (or a crash) sees the old file or the new one, never half.

Every output of cfplan goes through `atomic_write`: the content is written to a hidden
temporary file beside the target and renamed over it only once it is complete; a failure
removes the temporary file and leaves the target as it was.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator
from pathlib import Path

from cfplan.errors import CfplanError


def temporary_beside(path: Path) -> Path:
    """The hidden temporary name used while `path` is being written (same folder)."""
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


@contextlib.contextmanager
def atomic_target(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it onto `path` when the block succeeds,
    delete it when the block raises."""
    path = Path(path)
    tmp = temporary_beside(path)
    try:
        yield tmp
        os.replace(tmp, path)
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
