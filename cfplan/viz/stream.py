"""The closed loop's animation (`run --stream --gif`): per tick, the living map's occupied
voxels, the arm's sphere model where it was commanded, the end effector's path so far and
the goal, in the orthographic view of the trajectory picture; drawn with Pillow (no
simulator, no matplotlib), one frame per tick.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw, ImageFont

from cfplan.storage.atomic import atomic_write
from cfplan.viz.raster import BLUE, DARK, GREY, RED, _dot, _polyline, _star, view_axes

SIZE = (520, 440)  # pixels
STATUS_COLOURS = {"moving": (44, 160, 44), "reached": (31, 119, 180)}  # stops: red


@dataclass(frozen=True)
class Snapshot:
    """One tick: time t (s), status, the map's voxel spheres (V, 4), the arm's spheres
    (S, 4) and the end effector (3,) at the command's end."""

    t: float
    status: str
    voxels: np.ndarray
    arm: np.ndarray
    ee: np.ndarray


def stream_frames(snapshots: list[Snapshot], goal: np.ndarray) -> list[Image.Image]:
    """One picture per snapshot, all framed alike (the arm, the path, the goal and the map's
    voxels near them)."""
    right, up = view_axes()
    keep = np.vstack([s.arm[:, :3] for s in snapshots] + [np.asarray(goal, float)[None]])
    lo, hi = keep.min(0) - 0.25, keep.max(0) + 0.25  # voxels beyond this box are left out
    screen = np.column_stack([keep @ right, keep @ up])
    (x0, y0), (x1, y1) = screen.min(0) - 0.08, screen.max(0) + 0.08
    scale = min((SIZE[0] - 20) / (x1 - x0), (SIZE[1] - 50) / (y1 - y0))

    def px(points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, float).reshape(-1, 3)
        flat = np.column_stack([p @ right - (x0 + x1) / 2, p @ up - (y0 + y1) / 2])
        return np.array([SIZE[0] / 2, 30 + (SIZE[1] - 30) / 2]) + scale * flat * [1.0, -1.0]

    font = ImageFont.load_default(13)
    path = np.array([s.ee for s in snapshots])
    frames = []
    for k, s in enumerate(snapshots):
        image = Image.new("RGB", SIZE, "white")
        draw = ImageDraw.Draw(image)
        near = np.all((s.voxels[:, :3] >= lo) & (s.voxels[:, :3] <= hi), axis=1)
        for xy in px(s.voxels[near, :3]):
            _dot(draw, xy, 2.0, GREY)
        for (x, y), r in zip(px(s.arm[:, :3]), s.arm[:, 3] * scale, strict=True):
            draw.ellipse([x - r, y - r, x + r, y + r], outline=BLUE, width=1)
        _polyline(draw, px(path[: k + 1]), DARK, 2)
        _star(draw, px(goal)[0], 9, RED)
        colour = STATUS_COLOURS.get(s.status, RED)
        draw.text((10, 8), f"t {s.t:5.2f} s   {s.status}", font=font, fill=colour)
        frames.append(image)
    return frames


def write_stream_gif(path: Path, snapshots: list[Snapshot], goal: np.ndarray, tick: float):
    """The animation at the loop's own pace (tick s per frame), written whole or not at all."""
    frames = stream_frames(snapshots, goal)

    def write(tmp: Path) -> None:
        frames[0].save(
            tmp, format="GIF", save_all=True, append_images=frames[1:],
            duration=int(round(1000 * tick)), loop=0,
        )  # fmt: skip

    atomic_write(path, write)
