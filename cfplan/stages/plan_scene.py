"""`plan --scenes`: one rollout on a stored scene, written as CSV, JSON and pictures."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfplan.config import Config
from cfplan.robot.timing import (
    JointLimits,
    Trajectory,
    ee_path,
    limit_problem,
    output_rate,
    retime,
)
from cfplan.sim.camera import Camera
from cfplan.sim.check import arm_clearance_along, fine_checked, recheck_contact
from cfplan.sim.rollout import Rollout, run_rollout
from cfplan.sim.world import SimWorld
from cfplan.storage.atomic import atomic_write
from cfplan.storage.gains import load_gains
from cfplan.storage.guard import FOLDER, check_output
from cfplan.storage.run_outputs import RUN_FILES, prepare_out, provenance, write_run
from cfplan.storage.scenes import ScenesFile
from cfplan.viz.raster import write_trajectory_picture


@dataclass(frozen=True, kw_only=True)
class PlanSceneRequest:
    """The `plan --scenes` command: scene `index` of the scenes file, the gains ('default',
    a gains YAML or a labels file of these scenes), the output folder, the agents' seed,
    an animation too (gif), the trajectory's samples per second (rate; None: the
    planner's own)."""

    scenes: Path
    out: Path
    index: int = 0
    gains: str = "default"
    seed: int = 0
    gif: bool = False
    rate: float | None = None


def run(request: PlanSceneRequest, cfg: Config) -> ScenePlan:
    """Roll out the gains named by `gains` ('default', a gains YAML or a labels file of
    these scenes) on scene `index`, re-time it for the robot (sampled at `rate` Hz, None:
    the planner's own) and write trajectory.csv, summary.json and trajectory.png (and
    trajectory.gif) into the folder `out`."""
    r = request
    scenes, index, gains, out, seed, gif = r.scenes, r.index, r.gains, r.out, r.seed, r.gif
    rate = output_rate(r.rate, cfg.rollout.control_dt)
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
        limits = JointLimits.datasheet(cfg.robot.limit_scale)
        trajectory = retime(result.q, result.t, limits, rate)
        step = max(1, int(rate / 100))  # every 10 ms: recheck_contact densifies between
        again, _, _ = recheck_contact(world, np.vstack([trajectory.q[::step], trajectory.q[-1:]]))
        if gif:
            atomic_write(out / "trajectory.gif", lambda tmp: write_gif(world, camera, result, tmp))
    summary = result.summary() | provenance(gains, cfg)
    summary.update({"scenes": str(scenes), "index": index, "seed": seed})
    summary["arm_clearance_min"] = arm  # every link mesh to the true primitives (PyBullet)
    plan = ScenePlan(result, trajectory, limit_problem(trajectory), again)
    summary.update(plan.summary())
    write_run(out, trajectory, ee_path(trajectory.q), summary)
    verdict = "success" if plan.success else "failure"
    write_trajectory_picture(
        out / "trajectory.png", result, rec.voxels, rec.goal, f"scene {index}: {verdict}"
    )
    return plan


@dataclass(frozen=True)
class ScenePlan:
    """A rollout on a stored scene and what the robot is sent: its path re-timed."""

    rollout: Rollout
    trajectory: Trajectory
    not_executable: str  # '' if the robot can run it
    retimed_contact: bool  # the re-timed path touches the true scene

    @property
    def success(self) -> bool:
        return self.rollout.cost.success and not self.not_executable and not self.retimed_contact

    def summary(self) -> dict:
        return {
            "success": self.success,
            "executable": not self.not_executable,
            "not_executable": self.not_executable or None,
            "retimed_contact": self.retimed_contact,
            "trajectory": self.trajectory.summary(),
        }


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
