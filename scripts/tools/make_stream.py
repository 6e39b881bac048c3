"""Record a depth stream in the simulator (examples/stream/): the closed loop with the
shipped model drives the arm among a few boxes, and every frame is written with its time
and the joint angles it was seen at, as a robot's recorder would write them. `cfplan run
--stream examples/stream --out OUT` replays it.

    python scripts/tools/make_stream.py [--out examples/stream] [--width 320 --height 240]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from cfplan.config import load_config
from cfplan.control.reactive import ReactivePlanner
from cfplan.core.geometry import BOX, make_primitive
from cfplan.sim.camera import Camera
from cfplan.sim.world import SimWorld
from cfplan.storage.camera import CameraFile
from cfplan.storage.stream import write_stream

GOAL = np.array([0.45, 0.35, 0.35])
BOXES = [((0.55, 0.05, 0.30), (0.05, 0.12, 0.08)), ((0.30, 0.45, 0.15), (0.10, 0.08, 0.15))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("examples/stream"))
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    parser.add_argument("--frames", type=int, default=80)
    args = parser.parse_args()
    cfg = load_config(None, [f"camera.width={args.width}", f"camera.height={args.height}"])
    camera = Camera.from_config(cfg.camera)
    frames_camera = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    loop = ReactivePlanner.load(config=cfg)
    q = np.array(cfg.robot.home_q)
    loop.reset(GOAL, q)
    frames = []
    with SimWorld() as world:
        prims = make_primitive(BOX, *BOXES[0])
        for centre, half in BOXES[1:]:
            prims = prims.concat(make_primitive(BOX, centre, half))
        world.set_obstacles(prims)
        for k in range(args.frames):
            world.set_q(q)
            depth = camera.render(world).depth
            t = k * cfg.planner.tick
            frames.append((t, depth, q.copy()))
            command = loop.step(depth, frames_camera, q, t)
            q = command.q
            if command.status == "reached":
                break
    write_stream(args.out, frames_camera, GOAL, frames)
    print(f"wrote {len(frames)} frames to {args.out} (last status {command.status})")


if __name__ == "__main__":
    main()
