"""`plan --scenes`: one rollout on a stored scene, written as CSV, JSON and pictures."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from cfplan.config import Config, config_to_yaml
from cfplan.errors import CfplanError
from cfplan.plots import plot_trajectory
from cfplan.sim.camera import Camera
from cfplan.sim.rollout import Rollout, run_rollout
from cfplan.sim.world import SimWorld
from cfplan.store import code_version
from cfplan.store_scenes import ScenesFile

TRAJECTORY_COLUMNS = ["t"] + [f"q{i}" for i in range(1, 8)] + ["x", "y", "z"]


def plan_stored_scene(
    scenes: str | Path,
    index: int,
    gains: np.ndarray,
    cfg: Config,
    out: str | Path,
    seed: int = 0,
    gif: bool = False,
) -> Rollout:
    """Roll out `gains` on scene `index` and write trajectory.csv, summary.json and
    trajectory.png (and trajectory.gif) into the folder `out`."""
    out = prepare_out(out)
    with ScenesFile(scenes) as f:
        rec = f.read(index)
        camera = Camera.from_config(f.config.camera)
    with SimWorld() as world:
        world.set_obstacles(rec.primitives)
        result = run_rollout(
            world, rec.primitives, rec.voxels, rec.start_q, rec.goal, gains, cfg, seed
        )
        if gif:
            write_gif(world, camera, result, out / "trajectory.gif")
    write_plan_outputs(
        out,
        result,
        gains,
        cfg,
        rec.voxels,
        rec.goal,
        f"scene {index}: {'success' if result.cost.success else 'failure'}",
        {"scenes": str(scenes), "index": index, "seed": seed},
    )
    return result


def write_plan_outputs(
    out: Path,
    result: Rollout,
    gains: np.ndarray,
    cfg: Config,
    voxels: np.ndarray,
    goal: np.ndarray,
    title: str,
    extra: dict,
) -> None:
    """trajectory.csv, summary.json (with `extra` merged in) and trajectory.png in `out`."""
    write_trajectory_csv(out / "trajectory.csv", result)
    summary = summarise(result, gains, cfg)
    summary.update(extra)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    plot_trajectory(out / "trajectory.png", result, voxels, goal, title)


def prepare_out(out: str | Path) -> Path:
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CfplanError(f"cannot create output folder {out}: {exc.strerror}") from None
    if not os.access(out, os.W_OK):
        raise CfplanError(f"output folder {out} is not writable")
    return out


def write_trajectory_csv(path: Path, r: Rollout) -> None:
    """t, q1..q7, x, y, z per control step, fixed-point text (byte-stable)."""
    table = np.column_stack([r.t, r.q, r.ee])
    np.savetxt(
        path, table, fmt="%.6f", delimiter=",", header=",".join(TRAJECTORY_COLUMNS), comments=""
    )


def summarise(r: Rollout, gains: np.ndarray, cfg: Config) -> dict:
    c = r.cost
    return {
        "success": c.success,
        "contact": c.contact,
        "reached": r.reached,
        "final_distance": c.goal_distance,
        "J": c.J,
        "cost_terms": {
            "C_cl": c.clearance,
            "C_pl": c.path_length,
            "C_sm": c.smoothness,
            "C_gd": c.goal_distance,
        },
        "path_length": c.path_length,
        "min_clearance": float(r.clearance.min()),
        "duration_s": float(r.t[-1]),
        "steps": int(len(r.t)),
        "planning_wall_time_s": r.wall_time,
        "leader_share": np.bincount(r.leader, minlength=7).tolist(),
        "gains": [float(g) for g in gains],
        "code_version": code_version(),
        "config": config_to_yaml(cfg),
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
    images[0].save(path, save_all=True, append_images=images[1:], duration=100, loop=0)
