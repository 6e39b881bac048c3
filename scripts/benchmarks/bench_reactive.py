"""The closed loop's tick (ReactivePlanner.step) in the simulator, as a robot program calls
it: a frame rendered with the arm where it is, one step, the command executed. Prints the
breakdown (map: mask + fusion; plan: PMAF tick and tracking; check: the stretch and the
stopping distance against the map) per tick, one core (the whole-way re-plans' worker
process, verify.loop_replan worker, beside it).

    python scripts/benchmarks/bench_reactive.py [--width 640 --height 480] [--ticks 60]
        [--mover] [--slowest N] [--set verify.loop_movers=as-seen]

--mover: a box crosses the way at 0.3 m/s from 0.3 s on (the loop tracks it, checks where it
will be, waits for it). --slowest N: the N slowest ticks, each with its breakdown and status.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from _bench import percentile_table, pin_one_core

from cfplan.api import fixed_gains
from cfplan.config import load_config
from cfplan.control.reactive import ReactivePlanner
from cfplan.core.geometry import BOX, make_primitive
from cfplan.planner.gains import default_gains
from cfplan.sim.camera import Camera
from cfplan.sim.world import SimWorld
from cfplan.storage.camera import CameraFile

GOAL = np.array([0.45, 0.35, 0.35])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--ticks", type=int, default=60)
    parser.add_argument("--mover", action="store_true")
    parser.add_argument("--slowest", type=int, default=0)
    parser.add_argument("--set", action="append", default=[])
    args = parser.parse_args()
    size = [f"camera.width={args.width}", f"camera.height={args.height}"]
    cfg = load_config(None, size + args.set)
    camera = Camera.from_config(cfg.camera)
    cam = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    rows = {"map (mask + fuse)": [], "plan": [], "check": [], "step (total)": []}
    statuses, ticks = [], []
    with SimWorld() as world:
        # a box on the way and a slab under the workspace (a first frame that shows enough
        # of the workspace to plan the whole way on: verify.loop_commit)
        box = make_primitive(BOX, (0.55, 0.05, 0.30), (0.05, 0.12, 0.08))
        scene = box.concat(make_primitive(BOX, (0.6, 0.0, -0.03), (0.3, 0.5, 0.02)))
        world.set_obstacles(scene)
        loop = ReactivePlanner(fixed_gains(default_gains(cfg.planner)), cfg)
        # the loop on one core; its re-plan worker (verify.loop_replan worker), started
        # with the loop, is not pinned to it
        pin_one_core()
        for warm in (True, False):
            q = np.array(cfg.robot.home_q)
            loop.reset(GOAL, q)
            for k in range(3 if warm else args.ticks):
                if args.mover:
                    mover = crossing_box(q if k == 0 else None, k * cfg.planner.tick)
                    world.set_obstacles(scene.concat(mover))
                world.set_q(q)
                depth = camera.render(world).depth
                t0 = time.perf_counter()
                command = loop.step(depth, cam, q, k * cfg.planner.tick)
                total = time.perf_counter() - t0
                q = command.q
                if warm:
                    continue
                if k == 0:  # the whole-way plan (loop_commit), the arm at rest
                    first = (total, loop.commitment)
                    continue
                statuses.append(command.status)
                rows["step (total)"].append(total)
                rows["map (mask + fuse)"].append(command.timings["map_s"])
                rows["plan"].append(command.timings.get("plan_s", 0.0))
                rows["check"].append(command.timings.get("check_s", 0.0))
                ticks.append((total, k, command.status, dict(command.timings)))
                if command.status == "reached":
                    break
    print(
        f"{args.width} x {args.height}, {len(statuses)} ticks after the first, last status "
        f"{statuses[-1]}; first tick {first[0] * 1e3:.1f} ms (first plan: {first[1] or '-'})"
    )
    print(percentile_table(rows, "ms", 1e3))
    print(f"step p99 {np.percentile(rows['step (total)'], 99) * 1e3:.1f} ms "
          "(targets: median <= 30 ms, p99 <= 60 ms)")  # fmt: skip
    for total, k, status, timings in sorted(ticks, key=lambda row: row[0])[::-1][: args.slowest]:
        parts = ", ".join(f"{name[:-2]} {value * 1e3:.1f}" for name, value in timings.items())
        print(f"tick {k}: {total * 1e3:.1f} ms, {status} ({parts} ms)")


_WAY: list = []


def crossing_box(q, t: float):
    """A box crossing the straight way at 60 % of it at 0.3 m/s from 0.3 s on,
    gone 0.25 m past it, at time t (s); q: the start pose at the first tick of a run."""
    from cfplan.robot.kinematics import ee_position

    if q is not None:
        start = ee_position(q)
        side = np.cross(GOAL - start, (0.0, 0.0, 1.0))
        _WAY[:] = [start + 0.6 * (GOAL - start), side / np.linalg.norm(side)]
    crossing, side = _WAY
    along = 0.4 - 0.3 * max(t - 0.3, 0.0)
    at = crossing + along * side if along > -0.25 else np.array([3.0, 3.0, 3.0])
    return make_primitive(BOX, at, (0.04, 0.04, 0.04))


if __name__ == "__main__":
    main()
