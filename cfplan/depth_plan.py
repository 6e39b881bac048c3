"""`plan --depth`: one depth image in, the robot masked out, perception, gains (learned or
given), a PMAF trajectory with the voxel spheres as the only obstacles."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from scipy.ndimage import binary_dilation

from cfplan.camera_io import CameraFile
from cfplan.config import Config
from cfplan.errors import CfplanError
from cfplan.geometry import SPHERE, Primitives
from cfplan.perception import perceive
from cfplan.plan import prepare_out, write_plan_outputs
from cfplan.sim.camera import Camera
from cfplan.sim.rollout import Rollout, run_rollout
from cfplan.sim.world import SimWorld

ROBOT_MASK_MARGIN = 4  # pixels added round the rendered robot silhouette


def robot_mask(
    world: SimWorld, camera: CameraFile, start_q: np.ndarray, near: float, far: float
) -> np.ndarray:
    """(H, W) True where the Panda at start_q covers the image (plus a margin)."""
    world.set_q(start_q)
    cam = Camera(camera.width, camera.height, camera.K, camera.base_T_camera, near, far)
    body = cam.render(world).body
    return binary_dilation(body == world.robot, iterations=ROBOT_MASK_MARGIN)


def spheres_as_primitives(voxels: np.ndarray) -> Primitives:
    n = len(voxels)
    size = np.zeros((n, 3))
    size[:, 0] = voxels[:, 3]
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    return Primitives(np.full(n, SPHERE, np.int64), voxels[:, :3].copy(), quat, size)


def check_goal(goal: np.ndarray, voxels: np.ndarray, cfg: Config) -> None:
    ws = cfg.planner.workspace
    if np.any(goal < np.asarray(ws.lo)) or np.any(goal > np.asarray(ws.hi)):
        raise CfplanError(f"goal {goal.tolist()} lies outside the workspace {ws.lo}..{ws.hi}")
    if len(voxels):
        gap = np.linalg.norm(voxels[:, :3] - goal, axis=1) - voxels[:, 3]
        if gap.min() <= 0:
            raise CfplanError(f"goal {goal.tolist()} lies inside an obstacle voxel")


def plan_from_depth(
    depth: np.ndarray,
    camera: CameraFile,
    goal: np.ndarray,
    start_q: np.ndarray,
    gains_fn,
    cfg: Config,
    out: str | Path,
    seed: int = 0,
) -> tuple[Rollout, dict]:
    """gains_fn(points (2500, 3), task (6,)) -> gains (36,). Writes trajectory.csv,
    summary.json and trajectory.png into `out`."""
    out = prepare_out(out)
    timings = {}
    with SimWorld() as world:
        t0 = time.perf_counter()
        keep = ~robot_mask(world, camera, start_q, cfg.camera.near, cfg.camera.far)
        world.set_q(start_q)
        start_ee = world.ee_position()
        try:
            seen = perceive(
                depth,
                camera.K,
                camera.base_T_camera,
                cfg.perception,
                np.random.default_rng(seed),
                keep,
            )
        except ValueError as exc:
            raise CfplanError(f"perception failed: {exc}") from None
        timings["perception_s"] = time.perf_counter() - t0
        check_goal(goal, seen.voxels, cfg)
        t0 = time.perf_counter()
        gains = gains_fn(seen.points, np.concatenate([start_ee, goal]))
        timings["gains_s"] = time.perf_counter() - t0
        obstacles = spheres_as_primitives(seen.voxels)  # the only geometry known here
        result = run_rollout(world, obstacles, seen.voxels, start_q, goal, gains, cfg, seed)
        timings["planning_s"] = result.wall_time
    note = "no true geometry: contact is not checked, clearance is to the voxel spheres"
    write_plan_outputs(
        out,
        result,
        gains,
        cfg,
        seen.voxels,
        goal,
        f"from depth: {'reached' if result.reached else 'goal not reached'}",
        {"source": "depth image", "timings": timings, "contact_note": note},
    )
    return result, timings
