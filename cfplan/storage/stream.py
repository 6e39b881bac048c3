"""A recorded depth stream (what `cfplan run --stream DIR` reads):

    DIR/camera.yaml    the camera file (as plan --depth takes it)
    DIR/task.yaml      goal: [x, y, z] (m, base frame); optional where --goal is given
    DIR/frames.csv     t,depth,q1,...,q7: per frame its time (s, increasing), its depth
                       image (a 16-bit PNG or float .npy, relative to DIR) and the measured
                       joint angles (rad) at that time

written by write_stream (scripts/tools/make_stream.py records one in the simulator). A
folder holding a ROS 2 bag (metadata.yaml) is read by storage.rosbag instead.
"""

from __future__ import annotations

import csv
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from cfplan.core.validate import finite_vector
from cfplan.errors import CfplanError
from cfplan.storage.atomic import atomic_write_text
from cfplan.storage.camera import CameraFile, read_camera, read_depth, write_camera, write_depth_png

FRAME_COLUMNS = ["t", "depth"] + [f"q{i}" for i in range(1, 8)]


@dataclass(frozen=True)
class Stream:
    """folder, camera, goal (3,; None without task.yaml), t (F,), depth file names (F,),
    q (F, 7)."""

    folder: Path
    camera: CameraFile
    goal: np.ndarray | None
    t: np.ndarray
    depth_files: list[str]
    q: np.ndarray

    def frames(self) -> Iterator[tuple[float, np.ndarray, np.ndarray]]:
        """(t, depth (H, W) m, q (7,)) frame by frame, each image read when it is reached."""
        for t, name, q in zip(self.t, self.depth_files, self.q, strict=True):
            yield float(t), read_depth(self.folder / name, self.camera), q


def read_stream(folder: str | Path):
    """The stream in `folder` (a Stream, or a storage.rosbag.BagStream for a ROS 2 bag);
    CfplanError naming what is missing or malformed."""
    folder = Path(folder)
    if not folder.is_dir():
        raise CfplanError(
            f"--stream {folder} is not a folder (camera.yaml, task.yaml, frames.csv; or a "
            "ROS 2 bag)"
        )
    if (folder / "metadata.yaml").is_file():
        from cfplan.storage.rosbag import read_bag  # the [ros] extra, only for bags

        return read_bag(folder)
    for name in ("camera.yaml", "frames.csv"):
        if not (folder / name).is_file():
            raise CfplanError(f"--stream {folder} holds no {name}")
    camera = read_camera(folder / "camera.yaml")
    goal = None
    if (folder / "task.yaml").is_file():
        try:
            task = yaml.safe_load((folder / "task.yaml").read_text())
            goal = finite_vector(task["goal"], 3, "task.yaml goal")
        except (yaml.YAMLError, TypeError, KeyError, UnicodeDecodeError):
            raise CfplanError(f"{folder / 'task.yaml'} must hold 'goal: [x, y, z]'") from None
    t, names, q = _read_frames(folder / "frames.csv")
    return Stream(folder, camera, goal, t, names, q)


def _read_frames(path: Path) -> tuple[np.ndarray, list[str], np.ndarray]:
    try:
        with open(path, newline="") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError) as exc:
        raise CfplanError(f"cannot read {path}: {exc}") from None
    if not rows or rows[0] != FRAME_COLUMNS:
        raise CfplanError(f"{path} must start with the header {','.join(FRAME_COLUMNS)}")
    if len(rows) < 2:
        raise CfplanError(f"{path} holds no frame")
    try:
        t = np.array([float(r[0]) for r in rows[1:]])
        q = np.array([[float(v) for v in r[2:9]] for r in rows[1:]])
    except (ValueError, IndexError):
        raise CfplanError(f"{path}: every row needs t, a depth file and 7 joint angles") from None
    if not (np.isfinite(t).all() and np.isfinite(q).all()) or q.shape[1] != 7:
        raise CfplanError(f"{path} holds values that are not finite numbers")
    if np.any(np.diff(t) <= 0):
        raise CfplanError(f"{path}: the times in column t must increase")
    return t, [r[1] for r in rows[1:]], q


def write_stream(folder: Path, camera: CameraFile, goal, frames) -> None:
    """Write a stream: frames is a sequence of (t, depth (H, W) m, q (7,))."""
    folder.mkdir(parents=True, exist_ok=True)
    write_camera(folder / "camera.yaml", camera.width, camera.height, camera.K,
                 camera.depth_scale, camera.base_T_camera)  # fmt: skip
    atomic_write_text(folder / "task.yaml", yaml.safe_dump({"goal": [float(v) for v in goal]}))
    lines = [",".join(FRAME_COLUMNS)]
    for k, (t, depth, q) in enumerate(frames):
        name = f"depth_{k:04d}.png"
        write_depth_png(folder / name, depth, camera.depth_scale)
        lines.append(",".join([f"{t:.6f}", name, *(f"{v:.9f}" for v in q)]))
    atomic_write_text(folder / "frames.csv", "\n".join(lines) + "\n")
