"""HDF5 files that hand work from stage to stage: versioned, crash-safe, resumable.

Every file carries its kind, schema version, the resolved config (YAML) and the code version
as root attributes. Records are groups named `scene_NNNNNN`; a record counts only once its
`committed` attribute is set, which happens after its datasets are written and flushed
(two-phase), so a writer killed at any moment leaves every earlier record readable and the
half-written one is ignored by readers and replaced by the next writer.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path
from typing import Any

import h5py
import numpy as np

import cfplan
from cfplan.config import Config, config_from_yaml
from cfplan.errors import ConfigError, StoreError

SCENES_KIND = "cfplan.scenes"
SCENES_SCHEMA = 2  # 2: family, goal clearance, blocked straight line, attempts
LABELS_KIND = "cfplan.labels"
LABELS_SCHEMA = 1
COMMITTED = "committed"


def code_version() -> str:
    """Package version plus the git commit when run from a checkout."""
    root = Path(__file__).resolve().parents[2]
    try:
        sha = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        sha = ""
    return f"{cfplan.__version__}+{sha}" if sha else cfplan.__version__


def stored_config(text: str, path: str | Path) -> Config:
    """The config stored in an output file; a StoreError naming the fix if this cfplan
    cannot read it (the file was made by another version)."""
    try:
        return config_from_yaml(text)
    except ConfigError as exc:
        raise StoreError(
            f"{path} was made by another cfplan version ({exc}); regenerate it with this one"
        ) from None


def record_name(index: int) -> str:
    return f"scene_{index:06d}"


def record_index(name: str) -> int:
    return int(name.split("_", 1)[1])


def partial_path(path: str | Path) -> Path:
    """Where an unfinished record file grows before it is renamed onto `path`."""
    path = Path(path)
    return path.with_name(path.name + ".partial")


class RecordWriter:
    """The one writer of a record file.

    resumable (gen-scenes, label): an existing file of the same kind and header is extended
    in place; a new one grows as `OUT.partial` beside the target and is renamed onto it when
    the run completes. A failed run keeps a partial that holds records (the rerun resumes from
    it) and removes one that holds none, so nothing blocks the corrected rerun.
    Not resumable (evaluate): the file is written whole under a temporary name and renamed
    onto the target on success; a failure leaves the previous file as it was.
    """

    def __init__(
        self,
        path: str | Path,
        kind: str,
        schema: int,
        header: dict[str, Any],
        resumable: bool = True,
        stored: dict[str, Any] | None = None,
    ):
        """header: root attributes a resumed file must hold unchanged; stored: root
        attributes written when the file is made and not compared (the full config)."""
        self.path = Path(path)
        self._stored = stored or {}
        self.kind, self.schema = kind, schema
        self._file: h5py.File | None = None
        if self.path.is_dir():
            raise StoreError(f"{self.path} is a folder; name a file to write")
        if self.path.exists():  # read-only first: a foreign file is never opened for writing
            with _open(self.path, "r") as existing:
                _check_kind(existing, self.path, kind, schema)
        if resumable and self.path.exists():
            self.work = self.path
        elif resumable:
            self.work = partial_path(self.path)
        else:
            self.work = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        if self.work.exists() and resumable:
            self._file = _open(self.work, "a")
            _check_kind(self._file, self.work, kind, schema)
            self._check_header(header)
            try:
                self._drop_uncommitted()
            except (KeyError, OSError, RuntimeError):  # the file's own index is damaged
                self._file.close()
                self._file = None
                raise StoreError(
                    f"{self.work} was damaged by a writer killed inside an HDF5 update; "
                    "move it away and rerun to start over"
                ) from None
        else:
            self._file = self._create(header)

    def _create(self, header: dict[str, Any]) -> h5py.File:
        parent = self.path.parent
        if not parent.is_dir():
            raise StoreError(f"cannot write {self.path}: folder {parent} does not exist")
        if not os.access(parent, os.W_OK):
            raise StoreError(f"cannot write {self.path}: folder {parent} is not writable")
        f = _open(self.work, "w")
        f.attrs["kind"] = self.kind
        f.attrs["schema_version"] = self.schema
        f.attrs["code_version"] = code_version()
        for key, value in {**self._stored, **header}.items():
            f.attrs[key] = value
        f.flush()
        return f

    def _check_header(self, header: dict[str, Any]) -> None:
        for key, value in header.items():
            stored = self._file.attrs.get(key)
            if stored is None or not _same(stored, value):
                self._file.close()
                self._file = None
                raise StoreError(
                    f"{self.work} exists with a different '{key}'; rerun with the settings it "
                    f"was made with, choose another output file, or delete {self.work}"
                )

    def _drop_uncommitted(self) -> None:
        for name in list(self._file.keys()):
            if not _is_committed(self._file, name):
                del self._file[name]  # unlinking needs no readable object header
        self._file.flush()

    def committed(self) -> set[int]:
        return set(committed_indices(self._file))

    def committed_count(self) -> int:
        return len(committed_indices(self._file))

    def write(self, index: int, datasets: dict[str, np.ndarray], attrs: dict[str, Any]) -> None:
        """Write one record and commit it (datasets, flush, then the commit marker, flush)."""
        name = record_name(index)
        if name in self._file:
            del self._file[name]
        group = self._file.create_group(name)
        for key, value in datasets.items():
            value = np.asarray(value)
            big = value.size > 4096
            group.create_dataset(
                key,
                data=value,
                compression="gzip" if big else None,
                compression_opts=1 if big else None,
            )
        for key, value in attrs.items():
            group.attrs[key] = value
        self._file.flush()
        group.attrs[COMMITTED] = True
        self._file.flush()

    def close(self, completed: bool = True) -> None:
        """Close the file; on a completed run, rename the work file onto the target; on a
        failed one, drop a work file that has nothing worth resuming."""
        if self._file is None:
            return
        has_records = bool(committed_indices(self._file))
        self._file.close()
        self._file = None
        if self.work == self.path:
            return
        if completed:
            try:
                os.replace(self.work, self.path)
            except OSError as exc:
                raise StoreError(f"cannot write {self.path}: {exc.strerror}") from None
        elif not has_records or self.work.name.endswith(".tmp"):
            self.work.unlink(missing_ok=True)

    def __enter__(self) -> RecordWriter:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(completed=exc_type is None)


class RecordReader:
    """Read-only access to the committed records of one file of a known kind and schema."""

    def __init__(self, path: str | Path, kind: str, schema: int):
        self.path = Path(path)
        if not self.path.exists():
            raise StoreError(f"file not found: {self.path}")
        self._file = _open(self.path, "r")
        _check_kind(self._file, self.path, kind, schema)
        self.indices = committed_indices(self._file)

    @property
    def attrs(self) -> h5py.AttributeManager:
        return self._file.attrs

    def __len__(self) -> int:
        return len(self.indices)

    def group(self, index: int) -> h5py.Group:
        if index not in self.indices:
            known = f"0..{max(self.indices)}" if self.indices else "none"
            raise StoreError(f"{self.path} has no scene {index} (scenes present: {known})")
        return self._file[record_name(index)]

    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> RecordReader:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def committed_indices(f: h5py.File) -> list[int]:
    return sorted(
        record_index(name) for name in f if name.startswith("scene_") and _is_committed(f, name)
    )


def _is_committed(f: h5py.File, name: str) -> bool:
    """Whether record `name` carries its commit marker. A writer killed inside an HDF5 call
    can leave the record it was writing with a damaged object header; it was not
    committed, and counts as absent."""
    try:
        return bool(f[name].attrs.get(COMMITTED, False))
    except (KeyError, OSError, RuntimeError):
        return False


def _open(path: Path, mode: str) -> h5py.File:
    try:
        return h5py.File(path, mode)
    except (OSError, ValueError) as exc:
        what = "read" if mode == "r" else "write"
        reason = str(exc).split("(")[0].strip().rstrip(",") or type(exc).__name__
        raise StoreError(f"cannot {what} {path} as HDF5: {reason}") from None


def _check_kind(f: h5py.File, path: Path, kind: str, schema: int) -> None:
    found = f.attrs.get("kind")
    if found != kind:
        what = f"a '{found}' file" if found else "not a cfplan file"
        raise StoreError(f"{path} is {what}, expected a '{kind}' file")
    version = int(f.attrs.get("schema_version", -1))
    if version != schema:
        newer = "newer" if version > schema else "older"
        raise StoreError(
            f"{path} has {kind} schema version {version} ({newer}); this cfplan reads version "
            f"{schema}: regenerate the file with this version"
        )


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bytes):
        a = a.decode()
    if isinstance(a, np.ndarray | np.generic) or isinstance(b, np.ndarray):
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    return a == b
