"""How well does the robot mask remove the robot, and only the robot? Re-renders each scene
of a scenes file with PyBullet (which knows the body behind every pixel), masks the arm as
plan --depth does, and counts, over all scenes:

- obstacle pixels lost: pixels showing an obstacle inside the region the mask may touch
  (the arm's sphere silhouette plus its margin) that the mask removes;
- arm pixels kept: pixels showing the robot that the mask leaves in the scene;

for the mask now (depth between the arm model's nearest front and farthest back) and the
mask before 2026-12-17 (the whole silhouette, except what lies in front of the arm).

    python scripts/benchmarks/bench_robot_mask.py --scenes S.h5 [--n 100]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from cfplan.perception.depth import minimum_filter_square
from cfplan.perception.robot_mask import DEPTH_NOISE, ROBOT_MASK_MARGIN, robot_mask
from cfplan.robot.arm import sphere_silhouette
from cfplan.sim.camera import Camera
from cfplan.sim.world import SimWorld
from cfplan.storage.camera import CameraFile
from cfplan.storage.scenes import ScenesFile


def mask_before(camera: CameraFile, q: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """The rule before: every pixel of the dilated silhouette unless measured in front."""
    front = sphere_silhouette(q, camera.K, camera.base_T_camera, camera.width, camera.height)
    region = robot_mask(camera, q)
    nearest = minimum_filter_square(front, 2 * ROBOT_MASK_MARGIN + 1)
    return region & ~((depth > 0) & (depth < nearest - DEPTH_NOISE))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", type=Path, required=True)
    parser.add_argument("--n", type=int, default=0)
    args = parser.parse_args()
    counts = {"now": np.zeros(4), "before": np.zeros(4)}  # lost, near, kept, arm
    seconds = []
    with ScenesFile(args.scenes) as sf, SimWorld() as world:
        cc = sf.config.camera
        for k in sf.indices[: args.n or None]:
            rec = sf.read(k)
            h, w = rec.depth.shape
            cam = Camera.from_record(w, h, rec.intrinsics, rec.base_T_camera, cc.near, cc.far)
            world.set_obstacles(rec.primitives)
            world.set_q(rec.start_q)
            image = cam.render(world)
            camera = CameraFile(w, h, rec.intrinsics, 0.001, rec.base_T_camera)
            arm = image.body == world.robot
            obstacle = (image.body >= 0) & ~arm
            near = obstacle & robot_mask(camera, rec.start_q)
            t0 = time.perf_counter()
            now = robot_mask(camera, rec.start_q, image.depth)
            seconds.append(time.perf_counter() - t0)
            for name, mask in (
                ("now", now),
                ("before", mask_before(camera, rec.start_q, image.depth)),
            ):
                counts[name] += [(mask & near).sum(), near.sum(), (~mask & arm).sum(), arm.sum()]
    n = len(seconds)
    print(
        f"{n} scenes of {args.scenes}; the mask now takes {np.median(seconds) * 1000:.1f} ms (p50)"
    )
    print("| mask | obstacle pixels near the arm lost | arm pixels kept |")
    print("| --- | --- | --- |")
    for name, (lost, near, kept, arm) in counts.items():
        print(
            f"| {name} | {int(lost):,} of {int(near):,} ({lost / max(near, 1):.2%}) "
            f"| {int(kept):,} of {int(arm):,} ({kept / max(arm, 1):.2%}) |"
        )


if __name__ == "__main__":
    main()
