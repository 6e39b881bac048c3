"""Re-timing the planner's paths for a real Panda (robot.timing) against toppra's optimum.

Plans every scene of a scenes file with the default gains against its voxels (as plan
--depth does: the arm is the kinematic model), then for each path: the planner's own
timing (50 Hz) measured as the robot would (finite differences, from rest), the re-timed
trajectory's compute time, duration and worst limit ratio at 1 kHz, and the time-optimal
duration under the same velocity and acceleration limits (toppra on 1,000 grid points, no
jerk limit: a lower bound); a percentile table of each, one core.

    python scripts/benchmarks/bench_timing.py [--scenes S.h5 | --n 20 --seed 7] [--scale 0.8]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _bench import percentile_table, pin_one_core

from cfplan.config import load_config
from cfplan.planner.gains import default_gains
from cfplan.robot.arm import KinematicArm
from cfplan.robot.timing import (
    JointLimits,
    _moving_waypoints,
    finite_difference_ratios,
    retime,
)
from cfplan.sim.rollout import run_rollout
from cfplan.sim.verify import spheres_as_primitives
from cfplan.stages.gen_scenes import run as generate_scenes
from cfplan.storage.scenes import ScenesFile


def toppra_optimum(q: np.ndarray, t: np.ndarray, limits: JointLimits) -> float:
    import toppra
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    toppra.setup_logging("WARNING")
    _, points = _moving_waypoints(q, t)
    knots = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    path = toppra.SplineInterpolator(knots, points, bc_type="natural")
    cons = [
        constraint.JointVelocityConstraint(limits.velocity),
        constraint.JointAccelerationConstraint(limits.acceleration),
    ]
    grid = np.linspace(0, knots[-1], 1000)
    return algo.TOPPRA(cons, path, gridpoints=grid).compute_trajectory(0, 0).duration


def ruckig_through_waypoints(q: np.ndarray, t: np.ndarray, limits: JointLimits) -> float:
    """Ruckig (jerk-limited, what the closed loop can use each control period) keeping the
    checked geometry: its open-source version plans to one target at a time, so the path's
    straight joint segments are each driven rest to rest, phase-synchronised."""
    from ruckig import InputParameter, Ruckig, Synchronization, Trajectory

    _, points = _moving_waypoints(q, t)
    otg, inp = Ruckig(7), InputParameter(7)
    inp.max_velocity = limits.velocity.tolist()
    inp.max_acceleration = limits.acceleration.tolist()
    inp.max_jerk = limits.jerk.tolist()
    inp.synchronization = Synchronization.Phase
    total = 0.0
    for a, b in zip(points[:-1], points[1:], strict=True):
        inp.current_position, inp.target_position = a.tolist(), b.tolist()
        out = Trajectory(7)
        otg.calculate(inp, out)
        total += out.duration
    return total


def import_seconds(module: str) -> float:
    """What importing `module` adds to a process that has plan --depth's modules loaded."""
    code = (
        "import cfplan.stages.plan_depth, time; t = time.perf_counter(); "
        f"import {module}; print(time.perf_counter() - t)"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return float(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", type=Path, default=None)
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--scale", type=float, default=0.8, help="robot.limit_scale")
    args = parser.parse_args()
    pin_one_core()
    cfg = load_config(None, ["scenes.family=mixed"])
    with tempfile.TemporaryDirectory() as tmp:
        scenes = args.scenes
        if scenes is None:
            scenes = Path(tmp) / "scenes.h5"
            generate_scenes(cfg, args.n, args.seed, scenes)
        rows = {k: [] for k in ("planner worst ratio", "re-timed worst ratio", "timing [ms]")}
        rows |= {"duration [s]": [], "optimum [s]": [], "duration / optimum": []}
        rows |= {"ruckig, rest per waypoint [s]": []}
        limits = JointLimits.datasheet(args.scale)
        arm, gains = KinematicArm(), default_gains(cfg.planner)
        with ScenesFile(scenes) as sf:
            for k in sf.indices[: args.n]:
                rec = sf.read(k)
                obstacles = spheres_as_primitives(rec.voxels)
                r = run_rollout(arm, obstacles, rec.voxels, rec.start_q, rec.goal, gains, cfg)
                own = finite_difference_ratios(r.t, r.q, JointLimits.datasheet())
                retime(r.q, r.t, limits, 1000.0)  # numba's compile stays out of the figures
                t0 = time.perf_counter()
                tr = retime(r.q, r.t, limits, 1000.0)
                seconds = time.perf_counter() - t0
                best = toppra_optimum(r.q, r.t, limits)
                rows["planner worst ratio"].append(own.max())
                rows["re-timed worst ratio"].append(tr.worst_ratio)
                rows["timing [ms]"].append(seconds * 1000)
                rows["duration [s]"].append(tr.duration)
                rows["optimum [s]"].append(best)
                rows["duration / optimum"].append(tr.duration / best)
                rows["ruckig, rest per waypoint [s]"].append(
                    ruckig_through_waypoints(r.q, r.t, limits)
                )
    print(f"{len(rows['duration [s]'])} paths of {scenes}; limits x {args.scale}")
    print(percentile_table(rows, "value"))
    over = sum(r > 1.0 for r in rows["planner worst ratio"])
    print(f"planner's own paths over a datasheet limit (50 Hz, from rest): {over}")
    print(f"re-timed over: {sum(r > 1.0 for r in rows['re-timed worst ratio'])}")
    ms = rows["timing [ms]"]
    print(f"slowest re-timing: {max(ms):.1f} ms; over 20 ms: {sum(m > 20 for m in ms)}")
    print(f"largest duration / optimum: {max(rows['duration / optimum']):.3f}")
    for module in ("toppra", "ruckig"):
        print(f"import {module} after plan --depth's modules: {import_seconds(module):.2f} s")


if __name__ == "__main__":
    main()
