"""show-scene: re-render a stored scene and draw it."""

from __future__ import annotations

import os
from pathlib import Path

from cfplan.errors import CfplanError
from cfplan.plots import plot_scene
from cfplan.sim.camera import Camera
from cfplan.sim.world import SimWorld
from cfplan.store_scenes import ScenesFile


def show_scene(scenes: str | Path, index: int, out: str | Path) -> None:
    out = Path(out)
    if not out.parent.is_dir() or not os.access(out.parent, os.W_OK):
        raise CfplanError(f"cannot write {out}: folder {out.parent} is missing or not writable")
    with ScenesFile(scenes) as f:
        rec = f.read(index)
        camera = Camera.from_config(f.config.camera)
    with SimWorld() as world:
        world.set_obstacles(rec.primitives)
        world.set_q(rec.start_q)
        image = camera.render(world)
    title = f"{Path(scenes).name}  scene {index}  ({len(rec.primitives)} primitives)"
    plot_scene(out, image.rgb, rec.depth, rec.voxels, rec.start_ee, rec.goal, title)
