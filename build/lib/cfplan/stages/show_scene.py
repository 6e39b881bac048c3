"""show-scene: re-render a stored scene and draw it."""

from __future__ import annotations

from pathlib import Path

from cfplan.errors import CfplanError
from cfplan.sim.camera import Camera
from cfplan.sim.world import SimWorld
from cfplan.storage.guard import PNG, check_output
from cfplan.storage.scenes import ScenesFile
from cfplan.viz.plots import plot_scene


def run(scenes: str | Path, index: int, out: str | Path) -> Path:
    """Draw scene `index` of `scenes` into the PNG `out`; returns the path written."""
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise CfplanError(f"--out {out}: show-scene writes a PNG picture; name a .png file")
    check_output(out, PNG, {"scenes": Path(scenes)})
    with ScenesFile(scenes) as f:
        rec = f.read(index)
        cc = f.config.camera
    height, width = rec.depth.shape
    camera = Camera.from_record(width, height, rec.intrinsics, rec.base_T_camera, cc.near, cc.far)
    with SimWorld() as world:
        world.set_obstacles(rec.primitives)
        world.set_q(rec.start_q)
        image = camera.render(world)
    title = (
        f"{Path(scenes).name}  scene {index}: {rec.family}, {len(rec.primitives)} primitives, "
        f"goal {rec.goal_clearance * 100:.1f} cm from a surface"
    )
    plot_scene(out, image.rgb, rec.depth, rec.voxels, rec.start_ee, rec.goal, title)
    return out
