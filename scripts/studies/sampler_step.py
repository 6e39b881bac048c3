"""How RRT-Connect on the perceived map fares with OMPL's state-by-state motion check or the
whole-motion check (robot.distance.motion_checker), and with a given longest edge.

Per scene: the start must be valid on the map and a goal pose found (as plan_on_map does,
with --far-seeds seeds anywhere in the joint limits after those near the start);
then RRT-Connect runs within --iterations, and a solved path is re-checked densely
(check_path) against the map. Prints, per variant, the scenes solved, the wall times and
the iterations used (a scene with no path spends the whole budget: its ms per iteration
says what a budget costs in seconds).

    python scripts/studies/sampler_step.py --scenes S.h5 [--iterations 6000] \\
        [--variants state,motion] [--max-step default,0.5,1.0] [--far-seeds 0,16]

The study of 2026-12-18 (docs/reach_around.md) ran it on validation scenes: boards
(gen-scenes --family boards --seed 7910 --n 20), wide deep cubbies (seed 8310, n 12, the
options in docs/scenes.md) and mixed (seed 7950, n 50).
"""

from __future__ import annotations

import argparse

from cfplan.baselines import rrt
from cfplan.config import load_config
from cfplan.evaluation.judge import scene_visibility
from cfplan.robot.distance import VoxelGrid, check_path
from cfplan.storage.scenes import ScenesFile


def run(recs, cfg, variant: str, max_step, iterations: int, far_seeds: int) -> None:
    solved, failed_check, walls = 0, 0, []
    tolerance = cfg.verify.unseen_tolerance
    for rec in recs:
        grid = VoxelGrid.build(rec.voxels)
        seen = scene_visibility(rec, cfg) if cfg.verify.unseen == "refuse" else None
        valid = rrt.perceived_validity(grid, seen, tolerance)
        motion = rrt.perceived_motion(grid, seen, tolerance) if variant == "motion" else None
        goal_q = None
        if valid(rec.start_q):
            goal_q = rrt.map_goal_pose(rec.goal, rec.start_q, valid, grid, cfg, far_seeds)
        if goal_q is None:
            walls.append("-")
            continue
        res = rrt.plan_rrt_connect(
            valid, rec.start_q, goal_q, iterations, valid_motion=motion, max_step=max_step
        )
        if res.solved:
            solved += 1
            failed_check += check_path(res.q, grid).contact
        # per scene: wall [s] / iterations used, and the wall time per iteration [ms]
        per = 1e3 * res.wall_time / max(res.iterations, 1)
        walls.append(f"{res.wall_time:.2f}/{res.iterations}({per:.2f})")
    posed = sum(w != "-" for w in walls)
    print(
        f"{variant:6s} max step {max_step or 'default'}, far seeds {far_seeds}: "
        f"solved {solved} of {len(recs)} "
        f"({posed} with a goal pose), {failed_check} failing the dense check; "
        f"wall [s]/iterations(ms each): {' '.join(walls)}",
        flush=True,
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", required=True)
    parser.add_argument("--iterations", type=int, default=6000)
    parser.add_argument("--variants", default="state,motion")
    parser.add_argument("--max-step", default="default,0.5")
    parser.add_argument("--far-seeds", default=str(rrt.IK_FAR_SEEDS), help="e.g. 0,16")
    args = parser.parse_args()
    cfg = load_config()
    with ScenesFile(args.scenes) as scenes:
        recs = [scenes.read(i) for i in scenes.indices]
    for far in (int(k) for k in args.far_seeds.split(",")):
        for step in args.max_step.split(","):
            max_step = None if step == "default" else float(step)
            for variant in args.variants.split(","):
                run(recs, cfg, variant, max_step, args.iterations, far)


if __name__ == "__main__":
    main()
