"""`plan --scenes`: one rollout on a stored scene, written as CSV, JSON and pictures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cfplan.config import Config
from cfplan.sim.camera import Camera
from cfplan.sim.check import arm_clearance_along, fine_checked
from cfplan.sim.rollout import Rollout, run_rollout
from cfplan.sim.world import SimWorld
from cfplan.storage.atomic import atomic_write
from cfplan.storage.gains import load_gains
from cfplan.storage.guard import FOLDER, check_output
from cfplan.storage.run_outputs import RUN_FILES, prepare_out, provenance, write_run
from cfplan.storage.scenes import ScenesFile
from cfplan.viz.raster import write_trajectory_picture


def run(
    scenes: str | Path,
    index: int,
    gains: str,
    cfg: Config,
    out: str | Path,
    seed: int = 0,
    gif: bool = False,
) -> Rollout:
    """Roll out the gains named by `gains` ('default', a gains YAML or a labels file of
    these scenes) on scene `index` and write trajectory.csv, summary.json and
    trajectory.png (and trajectory.gif) into the folder `out`."""
    inputs = {"--scenes": Path(scenes), "--gains": None if gains == "default" else Path(gains)}
    check_output(Path(out), FOLDER, inputs, RUN_FILES)
    with ScenesFile(scenes) as f:
        rec = f.read(index).with_voxel_radius(cfg.perception.voxel_radius)
        cc = f.config.camera
        fingerprint = f.fingerprint
    gains = load_gains(gains, cfg.planner, index, fingerprint)
    height, width = rec.depth.shape
    camera = Camera.from_record(width, height, rec.intrinsics, rec.base_T_camera, cc.near, cc.far)
    out = prepare_out(out)
    with SimWorld() as world:
        world.set_obstacles(rec.primitives)
        result = run_rollout(
            world, rec.primitives, rec.voxels, rec.start_q, rec.goal, gains, cfg, seed
        )
        result = fine_checked(world, result, rec.goal, cfg)  # success: no contact anywhere
        arm = arm_clearance_along(world, result.q)
        if gif:
            atomic_write(out / "trajectory.gif", lambda tmp: write_gif(world, camera, result, tmp))
    summary = result.summary() | provenance(gains, cfg)
    summary.update({"scenes": str(scenes), "index": index, "seed": seed})
    summary["arm_clearance_min"] = arm  # every link mesh to the true primitives (PyBullet)
    write_run(out, result.t, result.q, result.ee, summary)
    verdict = "success" if result.cost.success else "failure"
    write_trajectory_picture(
        out / "trajectory.png", result, rec.voxels, rec.goal, f"scene {index}: {verdict}"
    )
    return result


def write_gif(world: SimWorld, camera: Camera, r: Rollout, path: Path, frames: int = 40) -> None:
    """An animation of the arm along the rollout, rendered with PyBullet's CPU renderer."""
    from PIL import Image

    small = Camera(
        320,
        240,
        camera.K * np.array([[0.5], [0.5], [1.0]]),
        camera.base_T_camera,
        camera.near,
        camera.far,
    )
    images = []
    for k in np.linspace(0, len(r.q) - 1, min(frames, len(r.q))).astype(int):
        world.set_q(r.q[k])
        images.append(Image.fromarray(small.render(world).rgb))
    images[0].save(
        path, format="GIF", save_all=True, append_images=images[1:], duration=100, loop=0
    )
