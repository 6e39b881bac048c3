"""The Python API on the shipped example: load a planner once, plan several goals.

    python examples/plan_from_depth.py [--model model.pt]

Prints, per goal, whether the plan is safe and reaches it, the arm's clearance, and the time
of each plan after loading."""

from __future__ import annotations

import argparse
import time

import numpy as np
import yaml

import cfplan
from cfplan.api import EXAMPLES  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", default=None, help="checkpoint (default: the shipped model)")
    args = parser.parse_args()
    camera = cfplan.read_camera(EXAMPLES / "camera_0.yaml")
    depth = cfplan.read_depth(EXAMPLES / "depth_0.png", camera)
    task = yaml.safe_load((EXAMPLES / "task_0.yaml").read_text())
    goal, start_q = np.array(task["goal"]), np.array(task["start_q"])
    with cfplan.DepthPlanner.load(model=args.model) as planner:
        planner.plan(depth, camera, goal, start_q)  # the first plan loads the compiled kernels
        for dz in (0.0, 0.05, 0.10):
            t0 = time.perf_counter()
            plan = planner.plan(depth, camera, goal + np.array([0.0, 0.0, dz]), start_q)
            wall = time.perf_counter() - t0
            print(
                f"goal {np.round(goal + [0, 0, dz], 3).tolist()}: {plan.verdict()}; arm "
                f"clearance {plan.check.clearance_min:.3f} m; {len(plan.rollout.t)} steps; "
                f"{wall:.3f} s"
            )


if __name__ == "__main__":
    main()
