"""HDF5 files that hand work from stage to stage: versioned, crash-safe, resumable.

Every file carries its kind, schema version, the resolved config (YAML) and the code version
as root attributes. Records are groups named `scene_NNNNNN`; a record counts only once its
`committed` attribute is set, which happens after its datasets are written and flushed
(two-phase), so a writer killed at any moment leaves every earlier record readable and the
half-written one is ignored by readers and replaced by the next writer.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from cfplan.config import Config
from cfplan.errors import StoreError
from cfplan.storage.atomic import output_lock, remove_stale_temporaries, temporary_beside
from cfplan.storage.version import code_version, stored_config

SCENES_KIND = "cfplan.scenes"
SCENES_SCHEMA = 2  # 2: family, goal clearance, blocked straight line, attempts
LABELS_KIND = "cfplan.labels"
LABELS_SCHEMA = 1
COMMITTED = "committed"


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

    resumable (gen-scenes, label): records grow in the folder `OUT.partial/`, one small HDF5
    file per record, each written under a temporary name and renamed when complete (a
    writer killed at any moment leaves every earlier record whole, and nothing half-written
    that a reader could take for a record). When the run completes, the records are merged
    into one file, written under a temporary name and renamed onto OUT; a finished OUT that
    a later run extends is never written in place: the merge copies it and adds the new
    records. A failed run keeps a partial that holds records (the rerun resumes from it)
    and removes one that holds none, so nothing blocks the corrected rerun.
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
        self.kind, self.schema = kind, schema
        self.resumable = resumable
        self._file: h5py.File | None = None
        self._added = False
        if self.path.is_dir():
            raise StoreError(f"{self.path} is a folder; name a file to write")
        self._check_folder()
        self._lock = contextlib.ExitStack()  # one writer per target, released by close()
        self._lock.enter_context(output_lock(self.path))
        try:
            self._open(header, stored)
        except BaseException:
            self._lock.close()
            raise

    def _open(self, header: dict[str, Any], stored: dict[str, Any] | None) -> None:
        kind, schema, resumable = self.kind, self.schema, self.resumable
        if self.path.exists():  # read-only: a finished file is never opened for writing
            with _open(self.path, "r") as existing:
                # A whole file of an older schema is what regenerating replaces; a newer
                # one (a newer cfplan's) is left alone.
                older_ok = not resumable and _schema(existing) < schema
                _check_kind(existing, self.path, kind, _schema(existing) if older_ok else schema)
                if resumable:
                    _check_header(existing.attrs, header, self.path)
                    self._finished = set(committed_indices(existing))
                    root = dict(existing.attrs)
        if not resumable:
            self.work = temporary_beside(self.path)
            self._file = _open(self.work, "w")
            _write_root(self._file.attrs, self._root(header, stored))
            return
        self.work = partial_path(self.path)
        if not self.path.exists():
            self._finished = set()
            root = self._root(header, stored)
        if self.work.is_file():
            raise StoreError(
                f"{self.work} is the partial file of an older cfplan; move it away and rerun"
            )
        if self.work.is_dir():
            with _open(self.work / HEADER, "r") as head:
                _check_kind(head, self.work, kind, schema)
                _check_header(head.attrs, header, self.work)
            for stale in self.work.glob(".*.tmp"):  # a record a killed writer left half-done
                stale.unlink()
        else:
            self.work.mkdir()
            _write_whole(self.work / HEADER, lambda f: _write_root(f.attrs, root))

    def _root(self, header: dict[str, Any], stored: dict[str, Any] | None) -> dict[str, Any]:
        root = {"kind": self.kind, "schema_version": self.schema, "code_version": code_version()}
        return {**root, **(stored or {}), **header}

    def _check_folder(self) -> None:
        parent = self.path.parent
        if not parent.is_dir():
            raise StoreError(f"cannot write {self.path}: folder {parent} does not exist")
        if not os.access(parent, os.W_OK):
            raise StoreError(f"cannot write {self.path}: folder {parent} is not writable")

    def committed(self) -> set[int]:
        if not self.resumable:
            return set(committed_indices(self._file))
        return self._finished | set(_partial_indices(self.work))

    def committed_count(self) -> int:
        return len(self.committed())

    def write(self, index: int, datasets: dict[str, np.ndarray], attrs: dict[str, Any]) -> None:
        """Write one record and commit it: its own file renamed into the partial folder
        (resumable), or a group whose commit marker is set after its datasets (whole)."""
        if not self.resumable:
            name = record_name(index)
            if name in self._file:
                del self._file[name]
            group = self._file.create_group(name)
            _fill(group, datasets, attrs)
            group.attrs[COMMITTED] = True
            return
        target = self.work / f"{record_name(index)}.h5"

        def fill(f: h5py.File) -> None:
            _fill(f, datasets, attrs)
            f.attrs[COMMITTED] = True

        _write_whole(target, fill)
        self._added = True

    def close(self, completed: bool = True) -> None:
        """Finish: on a completed run, write the target whole and rename it into place; on
        a failed one, keep a partial worth resuming and drop one that is not."""
        try:
            self._finish(completed)
        finally:
            self._lock.close()

    def _finish(self, completed: bool) -> None:
        if not self.resumable:
            if self._file is None:
                return
            self._file.close()
            self._file = None
            if completed:
                _replace(self.work, self.path)
                remove_stale_temporaries(self.path)
            else:
                self.work.unlink(missing_ok=True)
            return
        if not self.work.is_dir():
            return
        partial = _partial_indices(self.work)
        if completed:
            if partial or not self.path.exists():
                self._merge(partial)
            shutil.rmtree(self.work)
        elif not partial:
            shutil.rmtree(self.work)

    def _merge(self, partial: list[int]) -> None:
        """One file: the finished target's records (if any) and the partial's, whole."""
        tmp = temporary_beside(self.path)
        try:
            with _open(tmp, "w") as out:
                with _open(self.work / HEADER, "r") as head:
                    _write_root(out.attrs, dict(head.attrs))
                if self.path.exists():
                    with _open(self.path, "r") as old:
                        for k in committed_indices(old):
                            if k not in partial:
                                old.copy(old[record_name(k)], out, record_name(k))
                for k in partial:
                    with _open(self.work / f"{record_name(k)}.h5", "r") as rec:
                        out.copy(rec["/"], out, record_name(k))
            _replace(tmp, self.path)
            remove_stale_temporaries(self.path)
        finally:
            tmp.unlink(missing_ok=True)

    def __enter__(self) -> RecordWriter:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(completed=exc_type is None)


HEADER = "header.h5"  # the root attributes of a partial folder


def _fill(group, datasets: dict[str, np.ndarray], attrs: dict[str, Any]) -> None:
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


def _write_root(attrs, values: dict[str, Any]) -> None:
    for key, value in values.items():
        attrs[key] = value


def _write_whole(target: Path, fill) -> None:
    """An HDF5 file written under a temporary name beside `target`, then renamed onto it."""
    tmp = temporary_beside(target)
    try:
        with _open(tmp, "w") as f:
            fill(f)
        _replace(tmp, target)
        remove_stale_temporaries(target)
    finally:
        tmp.unlink(missing_ok=True)


def _replace(src: Path, dst: Path) -> None:
    try:
        os.replace(src, dst)
    except OSError as exc:
        raise StoreError(f"cannot write {dst}: {exc.strerror}") from None


def _check_header(stored, header: dict[str, Any], where: Path) -> None:
    for key, value in header.items():
        found = stored.get(key)
        if found is None or not _same(found, value):
            raise StoreError(
                f"{where} exists with a different '{key}'; rerun with the settings it "
                f"was made with, choose another output file, or delete {where}"
            )


def _partial_indices(folder: Path) -> list[int]:
    return sorted(
        record_index(p.name[: -len(".h5")]) for p in folder.glob("scene_*.h5") if p.is_file()
    )


class RecordReader:
    """Read-only access to the committed records of one file of a known kind and schema,
    or of a partial folder (`OUT.partial/`) that a writer is growing or left behind."""

    def __init__(self, path: str | Path, kind: str, schema: int):
        self.path = Path(path)
        if not self.path.exists():
            raise StoreError(f"file not found: {self.path}")
        self._records: dict[int, h5py.File] = {}
        if self.path.is_dir():
            head = self.path / HEADER
            if not head.exists():
                raise StoreError(f"{self.path} is a folder, not a cfplan file")
            self._file = _open(head, "r")
            _check_kind(self._file, self.path, kind, schema)
            self.indices = _partial_indices(self.path)
            self._folder = True
        else:
            self._file = _open(self.path, "r")
            _check_kind(self._file, self.path, kind, schema)
            self.indices = committed_indices(self._file)
            self._folder = False

    @property
    def attrs(self) -> h5py.AttributeManager:
        return self._file.attrs

    def __len__(self) -> int:
        return len(self.indices)

    def group(self, index: int) -> h5py.Group:
        if index not in self.indices:
            known = f"0..{max(self.indices)}" if self.indices else "none"
            raise StoreError(f"{self.path} has no scene {index} (scenes present: {known})")
        if not self._folder:
            return self._file[record_name(index)]
        if index not in self._records:
            self._records[index] = _open(self.path / f"{record_name(index)}.h5", "r")
        return self._records[index]

    def close(self) -> None:
        for f in self._records.values():
            f.close()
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
    version = _schema(f)
    if version != schema:
        newer = "newer" if version > schema else "older"
        raise StoreError(
            f"{path} has {kind} schema version {version} ({newer}); this cfplan reads version "
            f"{schema}: regenerate the file with this version"
        )


def _schema(f: h5py.File) -> int:
    return int(f.attrs.get("schema_version", -1))


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, bytes):
        a = a.decode()
    if isinstance(a, np.ndarray | np.generic) or isinstance(b, np.ndarray):
        return bool(np.array_equal(np.asarray(a), np.asarray(b)))
    return a == b


class SceneDerivedFile:
    """A record file made from a scenes file (labels, a bank's outcomes), opened for
    reading: its records, stored config and the fingerprint of the scenes it came from.
    Subclasses name KIND, SCHEMA and MADE (how the file came from its scenes, for errors)."""

    KIND: str
    SCHEMA: int
    MADE: str

    def __init__(self, path: str | Path):
        self.reader = RecordReader(path, self.KIND, self.SCHEMA)
        self.path = self.reader.path
        self.config: Config = stored_config(self.reader.attrs["config"], self.path)
        self.scenes_fingerprint = str(self.reader.attrs["scenes_fingerprint"])

    @property
    def indices(self) -> list[int]:
        return self.reader.indices

    def check_scenes(self, fingerprint: str, scenes_path: str | Path) -> None:
        """StoreError unless this file was made from the scenes with `fingerprint`."""
        if fingerprint != self.scenes_fingerprint:
            raise StoreError(
                f"{self.path} was {self.MADE} other scenes than {scenes_path} "
                f"(made from '{self.reader.attrs.get('scenes_file', '?')}')"
            )

    def close(self) -> None:
        self.reader.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()
