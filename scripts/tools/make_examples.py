"""Make cfplan/assets/examples/: depth images rendered from generated scenes (default config), with
their camera files and tasks, for `cfplan plan --depth`.

    python scripts/tools/make_examples.py [--seed 3] [--count 2]

Scenes come from `cfplan gen-scenes --seed SEED` (default config); the first COUNT scenes
on which the default gains succeed are written, each as depth_K.png (16-bit, millimetres),
camera_K.yaml and task_K.yaml (goal, start_q, the scene it came from).
"""

from __future__ import annotations

import argparse

import numpy as np
import yaml

from cfplan.api import EXAMPLES
from cfplan.config import load_config
from cfplan.planner.gains import default_gains
from cfplan.scenes.generate import generate_one
from cfplan.sim.camera import Camera
from cfplan.sim.rollout import run_rollout
from cfplan.sim.world import SimWorld
from cfplan.storage.camera import write_camera, write_depth_png

OUT = EXAMPLES  # inside the package: shipped as package data


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--count", type=int, default=2)
    args = parser.parse_args()
    cfg = load_config()
    camera = Camera.from_config(cfg.camera)
    OUT.mkdir(parents=True, exist_ok=True)
    written, k = 0, 0
    with SimWorld() as world:
        while written < args.count:
            g = generate_one(world, camera, cfg, args.seed, k)
            s = g.scene
            r = run_rollout(
                world,
                s.primitives,
                g.perception.voxels,
                s.start_q,
                s.goal,
                default_gains(cfg.planner),
                cfg,
            )
            if r.cost.success:
                write_depth_png(OUT / f"depth_{k}.png", g.image.depth, 0.001)
                write_camera(
                    OUT / f"camera_{k}.yaml",
                    camera.width,
                    camera.height,
                    camera.K,
                    0.001,
                    camera.base_T_camera,
                )
                task = {
                    "goal": s.goal.tolist(),
                    "start_q": s.start_q.tolist(),
                    "made_from": f"cfplan gen-scenes --seed {args.seed}, scene {k}",
                }
                (OUT / f"task_{k}.yaml").write_text(yaml.safe_dump(task, sort_keys=False))
                print(f"scene {k}: goal {np.round(s.goal, 3).tolist()} -> cfplan/assets/examples/")
                written += 1
            k += 1


if __name__ == "__main__":
    main()
