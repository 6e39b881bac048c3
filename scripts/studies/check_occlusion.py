"""Which whole-arm check keeps verified plans off geometry the camera never saw? Plans each
test scene's candidates (a model's, K of them, in its order) against the perceived voxels,
as `plan --depth` does, and judges every plan under several checks: the voxels themselves,
the voxels plus assumed-occupied space behind each seen voxel (perception.fill_behind, at
several depths), the voxels of sparsely seen cells, and the cloud itself (its 1 cm cell
centroids, each a sphere of a margin's radius: a thin skin where the voxels are 3 cm
spheres). For each check it reports what
"first safe candidate" would hand the robot: how many scenes get a plan, how many of those
reach the goal on the true scene without contact, and the contacts.

The planner sees the plain voxels in every case (a check changes what is accepted, not
what is planned), so each candidate is planned once and the true scene judges its path
by PyBullet's dense contact re-check.

    python scripts/studies/check_occlusion.py [--data data/mixed] [--model shipped] [--k 8]
        [--depths 0.04,0.08,0.12] [--margins 0,0.005,0.01] [--voxel-radius R] [--scenes N]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from cfplan.api import SHIPPED_MODEL
from cfplan.config import load_config, replace_section
from cfplan.learn.models import load_model
from cfplan.perception.depth import cell_centroids, depth_to_points, fill_behind
from cfplan.perception.robot_mask import robot_mask
from cfplan.planner.gains import default_gains
from cfplan.robot.distance import VoxelGrid, check_path
from cfplan.sim.check import recheck_contact
from cfplan.sim.verify import verify_candidates
from cfplan.sim.world import SimWorld
from cfplan.storage.camera import CameraFile
from cfplan.storage.scenes import ScenesFile


def seen_cloud(rec, cfg) -> np.ndarray:
    """The depth image as base-frame points (N, 3), the robot masked as in plan --depth."""
    height, width = rec.depth.shape
    cam = CameraFile(width, height, rec.intrinsics, 0.001, rec.base_T_camera)
    keep = ~robot_mask(cam, rec.start_q, rec.depth)
    return depth_to_points(rec.depth, rec.intrinsics, rec.base_T_camera, cfg.perception, keep)


CLOUD_PITCH = 0.01  # m: the cloud's cell centroids a "cloud" check uses


def check_grids(rec, cfg, depths: list[float], margins: list[float]) -> dict:
    """name -> (the obstacle spheres a candidate's path is checked against, whether the
    check consults the arm's fine sphere model where the coarse one touches)."""
    pc = cfg.perception
    r = pc.voxel_radius
    voxels = VoxelGrid.build(rec.voxels)
    grids = {"voxels, coarse arm": (voxels, False), "voxels": (voxels, True)}
    camera = rec.base_T_camera[:3, 3]
    for d in depths:
        centres = fill_behind(rec.voxels[:, :3], camera, replace(pc, occlusion_depth=d))
        grids[f"behind {d:.2f} m"] = (
            VoxelGrid.build(np.hstack([centres, np.full((len(centres), 1), r)])),
            True,
        )
    cloud = seen_cloud(rec, cfg)
    sparse = cell_centroids(cloud, pc.workspace.lo, pc.workspace.hi, pc.voxel_pitch, 1)
    spheres = np.vstack([rec.voxels, np.hstack([sparse, np.full((len(sparse), 1), r)])])
    grids["sparse cells too"] = (VoxelGrid.build(spheres), True)
    fine = cell_centroids(cloud, pc.workspace.lo, pc.workspace.hi, CLOUD_PITCH, 1)
    for m in margins:
        points = np.hstack([fine, np.full((len(fine), 1), m)])
        grids[f"cloud + {m * 1000:.0f} mm"] = (VoxelGrid.build(points, cell_size=0.05), True)
    return grids


def first_contact(world: SimWorld, q_path: np.ndarray, cloud: np.ndarray) -> str:
    """Where a path (T, 7) first touches the true scene: the link, and how far the contact
    point lies from the nearest point of the camera's cloud (N, 3): far means unseen."""
    _, dense_q, _ = recheck_contact(world, q_path)
    obstacles = set(world.obstacles)
    for q in dense_q:
        world.set_q(q)
        world.client.performCollisionDetection()
        for pt in world.client.getContactPoints(bodyA=world.robot):
            if pt[2] in obstacles and pt[8] <= 0.0:
                gap = np.linalg.norm(cloud - np.asarray(pt[6]), axis=1).min()
                return (
                    f"link {pt[3]}, contact point {gap * 100:.1f} cm from the nearest cloud point"
                )
    return "no contact found"


def depth_behind_seen(q_path: np.ndarray, rec, stride: int = 5) -> float:
    """The deepest (m) any arm sphere's front goes behind the surface the camera saw in its
    pixel, along every stride-th waypoint of the path (T, 7); 0 if never. Spheres out of
    the image, over pixels without a return or over the robot's own (masked as plan
    --depth does) are not counted."""
    from cfplan.robot import kinematics as kin

    height, width = rec.depth.shape
    cam = CameraFile(width, height, rec.intrinsics, 0.001, rec.base_T_camera)
    depth = np.where(robot_mask(cam, rec.start_q, rec.depth), 0.0, rec.depth)
    K, T = rec.intrinsics, np.linalg.inv(rec.base_T_camera)
    deepest = 0.0
    for q in q_path[::stride]:
        spheres = kin.arm_spheres(q)
        p = spheres[:, :3] @ T[:3, :3].T + T[:3, 3]
        front = p[:, 2] - spheres[:, 3]
        ok = p[:, 2] > 1e-3
        u = np.round(K[0, 0] * p[ok, 0] / p[ok, 2] + K[0, 2]).astype(int)
        v = np.round(K[1, 1] * p[ok, 1] / p[ok, 2] + K[1, 2]).astype(int)
        inside = (u >= 0) & (u < width) & (v >= 0) & (v < height)
        seen = depth[v[inside], u[inside]]
        behind = front[ok][inside] - seen
        behind = behind[(seen > 0) & np.isfinite(seen)]
        if len(behind):
            deepest = max(deepest, float(behind.max()))
    return deepest


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", type=Path, default=Path("data/mixed"))
    parser.add_argument("--model", default="shipped", help="shipped, default (gains) or a file")
    parser.add_argument("--k", type=int, default=8)
    parser.add_argument("--depths", default="0.04,0.08,0.12")
    parser.add_argument("--margins", default="0,0.005,0.01", help="of the cloud checks")
    parser.add_argument(
        "--voxel-radius", type=float, default=None, help="voxel spheres (default: the config's)"
    )
    parser.add_argument("--scenes", type=int, default=0, help="first N test scenes (0: all)")
    args = parser.parse_args()
    cfg = load_config(None, ["scenes.family=mixed"])
    if args.voxel_radius is not None:
        cfg = replace_section(cfg, "perception", voxel_radius=args.voxel_radius)
    if args.model == "default":  # the config's default gains alone
        fixed = default_gains(cfg.planner)
        model = None
    else:
        model = load_model(SHIPPED_MODEL if args.model == "shipped" else args.model)
    depths = [float(d) for d in args.depths.split(",") if d]
    margins = [float(m) for m in args.margins.split(",") if m]
    t0 = time.perf_counter()
    contacts: list[str] = []
    hidden: dict[bool, list[float]] = {False: [], True: []}  # contact -> depth behind seen
    tally: dict[str, np.ndarray] = {}  # name -> (planned, true success, contact, refused at start)
    with ScenesFile(args.data / "test_scenes.h5") as sf, SimWorld() as world:
        indices = list(sf.indices)[: args.scenes or None]
        for k in indices:
            rec = sf.read(k).with_voxel_radius(cfg.perception.voxel_radius)
            grids = check_grids(rec, cfg, depths, margins)
            task = np.concatenate([rec.start_ee, rec.goal])
            options = [fixed] if model is None else model.candidates(rec.points, task, args.k)
            world.set_obstacles(rec.primitives)
            judged: dict[int, tuple[bool, bool]] = {}  # candidate -> (true success, contact)
            planned: dict = {}  # candidate -> its plan against the voxels (sim.verify)
            for name, (grid, fine) in grids.items():
                row = tally.setdefault(name, np.zeros(4, int))
                if check_path(rec.start_q[None], grid, fine=fine).contact:
                    row[3] += 1
                    continue
                for i, gains in enumerate(options):
                    if i not in planned:
                        planned[i] = verify_candidates(
                            [gains], rec.voxels, rec.start_q, rec.goal, cfg
                        )[1][0]
                    v = planned[i]
                    reached = v.rollout.cost.goal_distance <= cfg.cost.success_distance
                    unsafe = v.rollout.contact or check_path(v.rollout.q, grid, fine=fine).contact
                    if not reached or unsafe:
                        continue
                    if i not in judged:
                        contact, _, dense_ee = recheck_contact(world, v.rollout.q)
                        judged[i] = (not contact, contact)
                    row[0] += 1
                    row[1] += judged[i][0]
                    row[2] += judged[i][1]
                    if name == "voxels":
                        hidden[judged[i][1]].append(depth_behind_seen(v.rollout.q, rec))
                    if judged[i][1] and name == "voxels":
                        where = first_contact(world, v.rollout.q, seen_cloud(rec, cfg))
                        contacts.append(f"scene {k}, candidate {i}: {where}")
                    break
    n = len(indices)
    print(
        f"{n} test scenes, {args.k} candidates of {args.model}, first safe "
        f"({time.perf_counter() - t0:.0f} s)"
    )
    print(
        f"{'check':>18} {'plan handed':>12} {'true success':>13} {'contacts':>9} "
        f"{'start refused':>14}"
    )
    for name, (planned, ok, contact, start) in tally.items():
        print(f"{name:>18} {planned:>12} {ok / n:>13.1%} {contact:>9} {start:>14}")
    print("contacts of plans the voxel check called safe:")
    for line in contacts:
        print("  " + line)
    print("how far the arm goes behind what the camera saw (voxel-safe plans; cm):")
    for touched, name in ((False, "no contact"), (True, "contact")):
        d = np.array(hidden[touched]) * 100
        if len(d):
            p50, p90 = np.percentile(d, [50, 90])
            print(
                f"  {name:>10}: {len(d)} plans, median {p50:.1f}, p90 {p90:.1f}, max {d.max():.1f}"
            )


if __name__ == "__main__":
    main()
