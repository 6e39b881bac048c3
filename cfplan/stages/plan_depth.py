"""`plan --depth`: one depth image in, the robot masked out, perception, gains (learned or
given), a PMAF trajectory with the voxel spheres as the only obstacles."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.ndimage import binary_dilation

from cfplan.config import Config
from cfplan.core.geometry import SPHERE, Primitives
from cfplan.core.perception import perceive
from cfplan.core.validate import finite_vector, joint_configuration
from cfplan.errors import CfplanError
from cfplan.robot.panda import Q_LOWER, Q_UPPER
from cfplan.sim.camera import Camera
from cfplan.sim.rollout import Rollout, run_rollout
from cfplan.sim.world import SimWorld, arm_in_contact
from cfplan.storage.camera import CameraFile, read_camera, read_depth
from cfplan.storage.gains import load_gains
from cfplan.storage.guard import FOLDER, check_output
from cfplan.storage.run_outputs import prepare_out, provenance, write_run
from cfplan.viz.plots import plot_trajectory

ROBOT_MASK_MARGIN = 4  # pixels added round the rendered robot silhouette
GainsFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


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
        raise CfplanError(
            f"goal {goal.tolist()} lies outside the workspace {ws.lo}..{ws.hi} of the planner; "
            "widen planner.workspace if it is reachable"
        )
    if len(voxels):
        gap = np.linalg.norm(voxels[:, :3] - goal, axis=1) - voxels[:, 3]
        if gap.min() <= 0:
            raise CfplanError(f"goal {goal.tolist()} lies inside an obstacle voxel")


def check_start(world: SimWorld, start_q: np.ndarray) -> None:
    """CfplanError if the arm at start_q touches the obstacles loaded in `world`."""
    world.set_q(start_q)
    if arm_in_contact(world):
        raise CfplanError(
            "--start-q puts the arm in collision with the perceived scene; give the robot's "
            "real joint angles at the time of the image"
        )


def plan_from_depth(
    depth: np.ndarray,
    camera: CameraFile,
    goal: np.ndarray,
    start_q: np.ndarray,
    gains_fn: GainsFn,
    cfg: Config,
    seed: int = 0,
) -> tuple[Rollout, np.ndarray, np.ndarray, dict]:
    """Plan from one depth image (H, W) metres. gains_fn(points (2500, 3), task (6,)) ->
    gains (36,). Returns (rollout, gains, voxels (V, 4), timings); writes nothing."""
    goal = finite_vector(goal, 3, "--goal")
    start_q = joint_configuration(start_q, Q_LOWER, Q_UPPER)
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
        obstacles = spheres_as_primitives(seen.voxels)  # the only geometry known here
        world.set_obstacles(obstacles)
        check_start(world, start_q)
        t0 = time.perf_counter()
        gains = np.asarray(gains_fn(seen.points, np.concatenate([start_ee, goal])), float)
        timings["gains_s"] = time.perf_counter() - t0
        result = run_rollout(world, obstacles, seen.voxels, start_q, goal, gains, cfg, seed)
        timings["planning_s"] = result.wall_time
    return result, gains, seen.voxels, timings


def run(
    depth_path: Path,
    camera_path: Path,
    goal,
    start_q,
    cfg: Config,
    out: Path,
    model: Path | None = None,
    gains: str = "default",
    seed: int = 0,
) -> tuple[Rollout, dict]:
    """The `plan --depth` command: read and check the inputs, plan, write trajectory.csv,
    summary.json and trajectory.png into the folder `out`."""
    goal = finite_vector(goal, 3, "--goal")
    q0 = cfg.robot.home_q if start_q is None else start_q
    q0 = joint_configuration(q0, Q_LOWER, Q_UPPER)
    check_output(out, FOLDER, {"--depth": depth_path, "--camera": camera_path})
    cam = read_camera(camera_path)
    image = read_depth(depth_path, cam)
    gains_fn = _gains_source(model, gains, cfg)
    result, used, voxels, timings = plan_from_depth(image, cam, goal, q0, gains_fn, cfg, seed)
    out = prepare_out(out)
    note = "no true geometry: contact is not checked, clearance is to the voxel spheres"
    summary = result.summary() | provenance(used, cfg)
    summary.update({"source": "depth image", "timings": timings, "contact_note": note})
    write_run(out, result.t, result.q, result.ee, summary)
    title = f"from depth: {'reached' if result.reached else 'goal not reached'}"
    plot_trajectory(out / "trajectory.png", result, voxels, goal, title)
    return result, timings


def _gains_source(model: Path | None, gains: str, cfg: Config) -> GainsFn:
    if model is not None:
        if gains != "default":
            raise CfplanError("give either --model or --gains, not both")
        from cfplan.learn.checkpoint import load_model

        return load_model(model).predict
    if gains.endswith((".h5", ".hdf5")):
        raise CfplanError(
            "--gains: a labels file holds the gains of its own scenes, not of this image; "
            "give 'default', a gains YAML or --model"
        )
    return fixed_gains(load_gains(gains, cfg.planner))


def fixed_gains(gains: np.ndarray) -> GainsFn:
    """A gains source that gives the same vector (36,) for every image and task."""
    fixed = np.asarray(gains, float)

    def constant(points: np.ndarray, task: np.ndarray) -> np.ndarray:
        return fixed

    return constant
