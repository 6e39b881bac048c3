"""Fingerprint a folder of cfplan outputs, leaving out what a clock writes.

A refactor that must keep behaviour ("the same trajectories and reports bit for bit") is
checked by running the same commands before and after and comparing the two prints:

    python scripts/tools/fingerprint_outputs.py OUT_BEFORE > before.txt
    python scripts/tools/fingerprint_outputs.py OUT_AFTER > after.txt
    diff before.txt after.txt

Every HDF5 dataset and attribute, every CSV, JSON and YAML value is hashed, except wall
times, the code version (the commit changes) and file names of inputs (paths differ).
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import h5py
import numpy as np

CLOCK_WORDS = ("wall_time", "code_version", "seconds", "elapsed", "timings", "timing_s", "_ms")
# inputs named by path: the same file lies elsewhere in another checkout
PATH_KEYS = ("scenes_file", "labels_file", "model_file", "depth", "gains_source", "scenes")


def _skipped(name: str) -> bool:
    return any(word in name for word in CLOCK_WORDS) or name.split("/")[-1] in PATH_KEYS


def _digest(value) -> str:
    array = np.asarray(value)
    if array.dtype.kind in "OSU":
        return hashlib.sha256(repr(array.tolist()).encode()).hexdigest()[:16]
    return hashlib.sha256(np.ascontiguousarray(array).tobytes()).hexdigest()[:16]


def _h5_lines(path: Path, label: str) -> list[str]:
    lines = []
    with h5py.File(path, "r") as h5:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset) and not _skipped(name):
                lines.append(f"{label}:{name} {_digest(obj[()])}")
            for key, value in obj.attrs.items():
                if not _skipped(key):
                    lines.append(f"{label}:{name}@{key} {_digest(value)}")
        for key, value in h5.attrs.items():
            if not _skipped(key):
                lines.append(f"{label}:@{key} {_digest(_without_clock_text(value))}")
        h5.visititems(visit)
    return lines


def _without_clock_text(value):
    if isinstance(value, bytes):
        value = value.decode()
    if isinstance(value, str) and value.lstrip().startswith("{"):
        try:
            return json.dumps(_drop_clock(json.loads(value)), sort_keys=True)
        except json.JSONDecodeError:
            return value
    return value


def _drop_clock(tree):
    if isinstance(tree, dict):
        return {k: _drop_clock(v) for k, v in tree.items() if not _skipped(k)}
    if isinstance(tree, list):
        return [_drop_clock(v) for v in tree]
    return tree


def _csv_without_clock(text: str) -> str:
    """The CSV without the columns a clock writes (run --stream's per-tick map_ms, ...)."""
    rows = [line.split(",") for line in text.splitlines()]
    if not rows:
        return text
    keep = [i for i, name in enumerate(rows[0]) if not _skipped(name)]
    return "\n".join(",".join(row[i] for i in keep if i < len(row)) for row in rows)


def fingerprint(folder: Path) -> list[str]:
    lines = []
    for path in sorted(folder.rglob("*")):
        label = str(path.relative_to(folder))
        if path.suffix == ".h5":
            lines += _h5_lines(path, label)
        elif path.suffix == ".json":
            tree = _drop_clock(json.loads(path.read_text()))
            lines.append(f"{label} {_digest(json.dumps(tree, sort_keys=True))}")
        elif path.suffix == ".csv":
            lines.append(f"{label} {_digest(_csv_without_clock(path.read_text()))}")
        elif path.suffix == ".yaml":
            lines.append(f"{label} {_digest(path.read_bytes())}")
        elif path.suffix == ".pt":
            import torch

            state = torch.load(path, map_location="cpu", weights_only=True)
            tensors = state.get("model", state) if isinstance(state, dict) else state
            for key in sorted(tensors) if isinstance(tensors, dict) else []:
                value = tensors[key]
                if hasattr(value, "numpy"):
                    lines.append(f"{label}:{key} {_digest(value.numpy())}")
    return lines


if __name__ == "__main__":
    print("\n".join(fingerprint(Path(sys.argv[1]))))
