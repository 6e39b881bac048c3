"""Are a scenes file's goals reachable at all? RRT-Connect on the true scene (PyBullet's link
meshes) from each scene's start to its goal pose, with growing budgets (iterations): the
first budget that solves it, or none.

    python scripts/studies/rrt_reachable.py --scenes S.h5 [--budgets 6000,30000,100000]

A scene family whose goals even this reference cannot reach within generous budgets measures
nothing about a planner (docs/reach_around.md: deep cubbies with the default cells).
"""

from __future__ import annotations

import argparse

import numpy as np

from cfplan.baselines.rrt import plan_rrt_connect
from cfplan.sim.world import SimWorld, world_validity
from cfplan.storage.scenes import ScenesFile


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", required=True)
    parser.add_argument("--budgets", default="6000,30000,100000")
    args = parser.parse_args()
    limits = [int(x) for x in args.budgets.split(",")]
    solved_within = dict.fromkeys(limits, 0)
    with ScenesFile(args.scenes) as scenes, SimWorld() as world:
        n = len(scenes.indices)
        for index in scenes.indices:
            rec = scenes.read(index)
            world.set_obstacles(rec.primitives)
            tries = []
            for limit in limits:
                res = plan_rrt_connect(world_validity(world), rec.start_q, rec.goal_q, limit)
                verdict = "solved" if res.solved else "no"
                tries.append(f"{limit} iterations: {verdict} ({res.wall_time:.1f} s)")
                if res.solved:
                    for larger in limits[limits.index(limit) :]:
                        solved_within[larger] += 1
                    break
            print(index, np.round(rec.goal, 2), "; ".join(tries), flush=True)
    print("solved within " + ", ".join(f"{k:g} s: {v} of {n}" for k, v in solved_within.items()))


if __name__ == "__main__":
    main()
