"""Median time of the perception chain on one 640 x 480 depth image, one core.

python scripts/benchmarks/bench_perception.py [--repeats 50]
"""

from __future__ import annotations

import argparse
import time

from _bench import percentile_table, pin_one_core

pin_one_core()

import numpy as np  # noqa: E402

from cfplan.api import EXAMPLES  # noqa: E402
from cfplan.config import load_config  # noqa: E402
from cfplan.perception.depth import cell_centroids, depth_to_points, perceive, sample_points  # noqa: E402
from cfplan.scenes.generate import generate_one  # noqa: E402
from cfplan.sim.camera import Camera  # noqa: E402
from cfplan.sim.world import SimWorld  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeats", type=int, default=50)
    args = parser.parse_args()
    cfg = load_config()
    pc = cfg.perception
    camera = Camera.from_config(cfg.camera)
    with SimWorld() as world:
        g = generate_one(world, camera, cfg, seed=0, index=0)
    depth, keep = g.image.depth, g.image.body != world.robot
    K, T = camera.K, camera.base_T_camera
    perceive(depth, K, T, pc, np.random.default_rng(0), keep)  # compile
    stages: dict[str, list[float]] = {
        k: [] for k in ("backproject", "downsample", "sample 2500", "voxelise", "perceive (total)")
    }
    for r in range(args.repeats):
        t0 = time.perf_counter()
        cloud = depth_to_points(depth, K, T, pc, keep)
        t1 = time.perf_counter()
        fine = cell_centroids(cloud, pc.workspace.lo, pc.workspace.hi, pc.downsample_pitch, 1)
        t2 = time.perf_counter()
        sample_points(fine, pc.n_points, np.random.default_rng(r))
        t3 = time.perf_counter()
        cell_centroids(cloud, pc.workspace.lo, pc.workspace.hi, pc.voxel_pitch, 3)
        t4 = time.perf_counter()
        perceive(depth, K, T, pc, np.random.default_rng(r), keep)
        t5 = time.perf_counter()
        for name, dt in zip(stages, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4), strict=True):
            stages[name].append(dt)
    print(
        f"perception on a {depth.shape[1]} x {depth.shape[0]} depth image, one core: "
        f"{len(cloud)} valid points -> {len(fine)} after {pc.downsample_pitch} m downsample"
    )
    print(percentile_table(stages, "ms", 1e3))
    median = np.median(stages["perceive (total)"]) * 1e3
    print(f"median perceive: {median:.1f} ms (target <= 10 ms)")
    example_map(cfg, args.repeats)


def example_map(cfg, repeats: int) -> None:
    """The robot mask and the seen/free/unseen map (perception.robot_mask) on the shipped
    example image, as plan --depth builds them, at ray strides 2 and 3 (the default)."""
    import dataclasses

    import yaml

    from cfplan.perception.robot_mask import robot_mask, see
    from cfplan.storage.camera import read_camera, read_depth

    examples = EXAMPLES
    camera = read_camera(examples / "camera_0.yaml")
    depth = read_depth(examples / "depth_0.png", camera)
    q = np.asarray(yaml.safe_load((examples / "task_0.yaml").read_text())["start_q"], float)
    rows: dict[str, list[float]] = {"robot mask": []}
    arm = robot_mask(camera, q, depth)
    for stride in (2, 3):
        pc = dataclasses.replace(cfg.perception, ray_stride=stride)
        c = dataclasses.replace(cfg, perception=pc)
        see(depth, arm, camera, q, c)  # compile
        rows[f"seen/unseen map, stride {stride}"] = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            vis = see(depth, arm, camera, q, c)
            rows[f"seen/unseen map, stride {stride}"].append(time.perf_counter() - t0)
    for _ in range(repeats):
        t0 = time.perf_counter()
        robot_mask(camera, q, depth)
        rows["robot mask"].append(time.perf_counter() - t0)
    from cfplan.perception.fusion import LiveMap
    from cfplan.robot.kinematics import arm_spheres

    pc = cfg.perception
    live = LiveMap(pc.workspace.lo, pc.workspace.hi, pc.voxel_pitch, pc.voxel_radius,
                   pc.max_depth, pc.ray_stride)  # fmt: skip
    spheres = arm_spheres(q)
    live.update(depth, arm, camera.K, camera.base_T_camera, spheres)  # compile
    rows["live map: fuse one frame"], rows["live map: mask + fuse"] = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        live.update(depth, arm, camera.K, camera.base_T_camera, spheres)
        rows["live map: fuse one frame"].append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        mask = robot_mask(camera, q, depth)
        live.update(depth, mask, camera.K, camera.base_T_camera, spheres)
        rows["live map: mask + fuse"].append(time.perf_counter() - t0)
    print(f"on the shipped depth_0.png ({camera.width} x {camera.height}): "
          f"{vis.unseen_share():.0%} of the workspace unseen")  # fmt: skip
    print(percentile_table(rows, "ms", 1e3))


if __name__ == "__main__":
    main()
