"""Where plans called safe touch the true scene: for each scene an evaluate results file marks
as a false success of learned + verify + guide, the plan is made again (as evaluate made
it) and its first contact with the true scene found; printed: the link, where along the
path, how far the end effector is from the goal, the contact point's distance to the
nearest voxel sphere's surface and to the nearest point of the depth image's cloud, the
deepest penetration along the path, and how deep in unseen space the point lies on the
map (0: a cell the camera saw).

    python scripts/studies/false_success_contacts.py --scenes S.h5 --results E/results.h5 \\
        [--family mixed]
"""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

import h5py
import numpy as np
from check_occlusion import seen_cloud

from cfplan.api import SHIPPED_MODEL
from cfplan.config import load_config
from cfplan.evaluation.methods import gain_sources, scene_visibility
from cfplan.robot.kinematics import ee_position
from cfplan.sim.check import recheck_contact
from cfplan.sim.world import SimWorld
from cfplan.storage.scenes import ScenesFile


def false_successes(results: Path) -> list[int]:
    with h5py.File(results, "r") as f:
        groups = [f[name] for name in sorted(f) if name.startswith("scene")]
        return [int(g.attrs["index"]) for g in groups if any(
            g[m]["false_success"][()] > 0 for m in g if m.startswith("learned+verify")
        )]  # fmt: skip


def robot_contacts(world):
    """The contact points (PyBullet tuples) of the arm with the scene's obstacles now."""
    world.client.performCollisionDetection()
    obstacles = set(world.obstacles)
    points = world.client.getContactPoints(bodyA=world.robot)
    return [p for p in points if p[2] in obstacles and p[8] <= 0.0]


def describe(world, rec, q_path, cfg) -> str:
    _, dense, _ = recheck_contact(world, q_path)
    deepest, first = 0.0, None
    for i, q in enumerate(dense):
        world.set_q(q)
        points = robot_contacts(world)
        if points:
            deepest = min(deepest, min(p[8] for p in points))
            if first is None:
                first = (i, q, min(points, key=lambda p: p[8]))
    if first is None:
        return "no contact on the plan made again"
    i, q, point = first
    x = np.asarray(point[6])
    voxels = rec.voxels
    to_voxel = (np.linalg.norm(voxels[:, :3] - x, axis=1) - voxels[:, 3]).min()
    to_cloud = np.linalg.norm(seen_cloud(rec, cfg) - x, axis=1).min()
    unseen = float(scene_visibility(rec, cfg).unseen_depth_at(x[None])[0])
    goal = np.linalg.norm(ee_position(q) - rec.goal)
    return (
        f"link {point[3]} at {i}/{len(dense)} of the path, {goal * 100:.1f} cm from the goal; "
        f"{to_voxel * 100:.1f} cm from a voxel sphere, {to_cloud * 100:.1f} cm from the cloud; "
        f"deepest {-deepest * 100:.1f} cm; unseen depth {unseen * 100:.1f} cm"
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", type=Path, required=True)
    parser.add_argument("--results", type=Path, required=True)
    parser.add_argument("--family", default="mixed")
    args = parser.parse_args()
    cfg = load_config(None, ["perception.voxel_radius=0.02", f"scenes.family={args.family}"])
    bad = false_successes(args.results)
    print(f"false successes of learned + verify + guide: {bad}")
    with contextlib.ExitStack() as stack, SimWorld() as world, ScenesFile(args.scenes) as sf:
        sources = gain_sources(
            ["learned+verify+guide"], cfg, args.scenes, SHIPPED_MODEL, None, None, stack, 8, "first"
        )
        (verified,) = sources.values()
        for k in bad:
            rec = sf.read(k).with_voxel_radius(cfg.perception.voxel_radius)
            world.set_obstacles(rec.primitives)
            planned, _, _ = verified(rec)
            print(f"scene {k} ({rec.family}): {describe(world, rec, planned.q, cfg)}", flush=True)


if __name__ == "__main__":
    main()
