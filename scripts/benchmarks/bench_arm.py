"""Speed of the arm's sphere model against voxel spheres (one core).

    python scripts/benchmarks/bench_arm.py [--n 10] [--seed 7] [--configs 2000] [--voxels 1000]

On generated scenes (their voxels subsampled to --voxels, to compare with the target of
20 us per configuration against ~1,000 voxels), random joint configurations around the
scene's start: the time per configuration of forward kinematics plus the arm's clearance
(grid-culled, horizon = the controller's influence distance), of the velocity-damper rows,
and of the dense check of a planned path. Prints a percentile table.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from _bench import percentile_table, pin_one_core

pin_one_core()

import numba  # noqa: E402
import numpy as np  # noqa: E402

from cfplan.config import load_config  # noqa: E402
from cfplan.planner.gains import default_gains  # noqa: E402
from cfplan.robot import kinematics as kin  # noqa: E402
from cfplan.robot.clearance import sphere_clearances  # noqa: E402
from cfplan.robot.distance import VoxelGrid, check_path  # noqa: E402
from cfplan.robot.tracking import damper_rows  # noqa: E402
from cfplan.sim.rollout import run_rollout  # noqa: E402
from cfplan.sim.world import SimWorld  # noqa: E402
from cfplan.stages.gen_scenes import run as generate_scenes  # noqa: E402
from cfplan.storage.scenes import ScenesFile  # noqa: E402

ARGS = (kin.JOINT_ORIGINS, kin.LINK7_TO_HAND, kin.SPHERE_BODY, kin.SPHERE_LOCAL, kin.SPHERE_RADIUS)


@numba.njit(cache=True)
def clearance_loop(qs, grid, horizon, joint_origins, link7_to_hand, body, local, radius):
    total = 0.0
    for i in range(qs.shape[0]):
        F = kin.body_frames(qs[i], joint_origins, link7_to_hand)
        arm = kin.spheres_in_world(F, body, local, radius)
        clear = sphere_clearances(arm, grid, horizon)
        total += clear.min()
    return total


@numba.njit(cache=True)
def damper_loop(
    qs, grid, influence, stop, speed, joint_origins, link7_to_hand, body, local, radius
):
    total = 0.0
    for i in range(qs.shape[0]):
        _, _, _, clear = damper_rows(
            qs[i], grid, influence, stop, speed, joint_origins, link7_to_hand, body, local, radius
        )
        total += clear
    return total


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=10)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--configs", type=int, default=2000)
    parser.add_argument("--voxels", type=int, default=1000)
    args = parser.parse_args()
    cfg = load_config()
    rc = cfg.rollout
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scenes.h5"
        generate_scenes(cfg, args.n, args.seed, path)
        with ScenesFile(path) as f:
            records = [f.read(k) for k in f.indices]
    rows = {"FK + clearance [us]": [], "FK + damper rows [us]": [], "path check [ms]": []}
    counts = []
    with SimWorld() as world:
        for rec in records:
            keep = rng.permutation(len(rec.voxels))[: args.voxels]
            grid = VoxelGrid.build(rec.voxels[keep])
            counts.append(len(keep))
            qs = rec.start_q + rng.uniform(-0.4, 0.4, size=(args.configs, 7))
            for loop, extra in (
                (clearance_loop, (rc.avoid_influence,)),
                (damper_loop, (rc.avoid_influence, rc.avoid_stop, rc.avoid_speed)),
            ):
                loop(qs[:2], grid.args(), *extra, *ARGS)  # compile or load the cache
                t0 = time.perf_counter()
                loop(qs, grid.args(), *extra, *ARGS)
                per = (time.perf_counter() - t0) / len(qs) * 1e6
                name = "FK + clearance [us]" if loop is clearance_loop else "FK + damper rows [us]"
                rows[name].append(per)
            world.set_obstacles(rec.primitives)
            r = run_rollout(
                world, rec.primitives, rec.voxels, rec.start_q, rec.goal,
                default_gains(cfg.planner), cfg,
            )  # fmt: skip
            full = VoxelGrid.build(rec.voxels)
            check_path(r.q[:2], full)
            t0 = time.perf_counter()
            check_path(r.q, full)
            rows["path check [ms]"].append((time.perf_counter() - t0) * 1e3)
    print(
        f"arm sphere model ({kin.N_SPHERES} spheres) vs voxel spheres, {len(records)} generated "
        f"scenes (seed {args.seed}), {args.configs} configurations each, one core; "
        f"{int(np.median(counts))} voxels per scene for the per-configuration rows, all of "
        "them (default config) for the path check of a default-gain rollout"
    )
    print(percentile_table(rows, "value"))


if __name__ == "__main__":
    main()
