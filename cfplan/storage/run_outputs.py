"""The files of one planning run (plan --scenes, plan --depth): trajectory.csv and
summary.json in an output folder."""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from cfplan.config import Config, config_to_yaml
from cfplan.errors import CfplanError
from cfplan.storage.atomic import atomic_write, atomic_write_text
from cfplan.storage.version import code_version

RUN_FILES = ("trajectory.csv", "summary.json", "trajectory.png", "trajectory.gif")
JOINTS = range(1, 8)
TRAJECTORY_COLUMNS = (
    ["t"]
    + [f"q{i}" for i in JOINTS]
    + [f"dq{i}" for i in JOINTS]
    + [f"ddq{i}" for i in JOINTS]
    + ["x", "y", "z"]
)


def prepare_out(out: str | Path) -> Path:
    """The output folder `out`, created if missing; CfplanError if it cannot be written."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise CfplanError(f"--out {out} is a file, not a folder; name a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CfplanError(f"cannot create output folder {out}: {exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise CfplanError(f"output folder {out} is not writable")
    return out


@contextlib.contextmanager
def output_folder(out: str | Path) -> Iterator[Path]:
    """prepare_out for a command that fills the folder as it goes: a folder it made and
    left empty is removed again when the command fails (nothing to trip over on rerun)."""
    out = Path(out)
    made = not out.exists()
    out = prepare_out(out)
    try:
        yield out
    except BaseException:
        if made and not any(out.iterdir()):
            out.rmdir()
        raise


def write_trajectory_csv(path: Path, trajectory, ee: np.ndarray) -> None:
    """A timed trajectory (robot.timing.Trajectory: t (N,), q, qd, qdd (N, 7)) and the end
    effector's path ee (N, 3) as fixed-point text (byte-stable), one row per sample: what
    a robot program sends at trajectory.rate."""
    tr = trajectory
    table = np.column_stack([tr.t, tr.q, tr.qd, tr.qdd, ee])

    def write(tmp: Path) -> None:
        np.savetxt(
            tmp, table, fmt="%.9f", delimiter=",", header=",".join(TRAJECTORY_COLUMNS), comments=""
        )

    atomic_write(path, write)


def read_trajectory_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(t (N,), q (N, 7)) of a trajectory.csv; CfplanError naming what is wrong."""
    try:
        with open(path) as f:
            header = f.readline().strip().split(",")
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise CfplanError(f"cannot read trajectory {path}: {exc}") from None
    if header[:8] != TRAJECTORY_COLUMNS[:8] or table.shape[1] < 8 or len(table) < 1:
        raise CfplanError(f"{path} is not a trajectory.csv (columns t, q1..q7 first)")
    if not np.isfinite(table[:, :8]).all():
        raise CfplanError(f"{path} holds values that are not finite numbers")
    return table[:, 0], table[:, 1:8]


def write_run(out: Path, trajectory, ee: np.ndarray, summary: dict) -> None:
    """trajectory.csv and summary.json in the folder `out`."""
    write_trajectory_csv(out / "trajectory.csv", trajectory, ee)
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2) + "\n")


def provenance(gains: np.ndarray, cfg: Config) -> dict:
    """What made a run: its gains (36), the code version and the resolved config."""
    return {
        "gains": [float(g) for g in gains],
        "code_version": code_version(),
        "config": config_to_yaml(cfg),
    }
