"""Time of `plan --depth` on a shipped example: after loading (perception incl. the robot
mask, gain inference, planning, the whole-arm check: what `DepthPlanner.plan` does) and the
whole process, with and without the picture.

    python scripts/benchmarks/bench_plan.py [--model model.pt|shipped] [--repeats 5]
        [--candidates K] [--pick cheapest|first]

Without --model: the config's default gains; `--model shipped`: cfplan/assets/cfplan_mixed.npz
(the portable export: no torch).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

from cfplan.api import (
    EXAMPLES,  # noqa: E402
    SHIPPED_MODEL,
    PlanRequest,
    plan_from_depth,
)
from cfplan.config import load_config
from cfplan.planner.gains import default_gains
from cfplan.storage.camera import read_camera, read_depth


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--model", default=None)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--candidates", type=int, default=1, help="K verified (with --model)")
    parser.add_argument("--pick", default="cheapest", help="cheapest or first (of K)")
    args = parser.parse_args()
    if args.model == "shipped":
        args.model = str(SHIPPED_MODEL)
    cfg = load_config()
    cam = read_camera(EXAMPLES / "camera_0.yaml")
    depth = read_depth(EXAMPLES / "depth_0.png", cam)
    task = yaml.safe_load((EXAMPLES / "task_0.yaml").read_text())
    goal, q0 = np.array(task["goal"]), np.array(task["start_q"])
    if args.model:
        from cfplan.learn.models import load_model

        gains_fn = load_model(args.model)
    else:
        fixed = default_gains(cfg.planner)

        def gains_fn(points, task_vec):
            return fixed

    rows = {"perception (incl. robot mask)": [], "gains": [], "planning": [], "total": []}
    with tempfile.TemporaryDirectory() as tmp:
        ask = PlanRequest(goal=goal, start_q=q0, candidates=args.candidates, pick=args.pick)
        plan_from_depth(depth, cam, ask, gains_fn, cfg)  # warm-up
        tried = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            plan = plan_from_depth(depth, cam, ask, gains_fn, cfg)
            t = plan.timings
            tried.append(max(len(plan.candidates), 1))
            rows["total"].append(time.perf_counter() - t0)
            rows["perception (incl. robot mask)"].append(t["perception_s"])
            rows["gains"].append(t["gains_s"])
            rows["planning"].append(t["planning_s"])
        cmd = [
            sys.executable,
            "-c",
            "from cfplan.cli import main; main()",
            "plan",
            "--depth",
            str(EXAMPLES / "depth_0.png"),
            "--camera",
            str(EXAMPLES / "camera_0.yaml"),
            "--goal",
            *map(str, goal),
            "--start-q",
            *map(str, q0),
        ]
        if args.model:
            k = str(args.candidates)
            cmd += ["--model", args.model, "--candidates", k, "--pick", args.pick]
        else:
            cmd += ["--gains", "default"]
        whole = {}
        for name, extra in (("", []), (" --no-picture", ["--no-picture"])):
            out = Path(tmp) / f"run{len(whole)}"
            t0 = time.perf_counter()
            run = [*cmd, "--out", str(out), *extra]
            done = subprocess.run(run, capture_output=True, text=True)
            whole[name] = time.perf_counter() - t0
            if done.returncode not in (0, 1):  # 1: planned, but not a safe success
                raise SystemExit(done.stderr)
    print(
        f"plan --depth on the shipped depth_0.png ({'learned' if args.model else 'default'} "
        f"gains, {args.candidates} candidate(s), pick {args.pick}: {np.median(tried):.0f} "
        "planned)"
    )
    for name, v in rows.items():
        print(f"  {name:<30} median {np.median(v) * 1e3:8.1f} ms")
    print(
        f"  {'after loading (API plan)':<30} median {np.median(rows['total']):8.2f} s "
        f"(target <= {0.2 if args.candidates == 1 else 1.0} s)"
    )
    for name, seconds in whole.items():
        print(f"  {'whole process (cfplan plan' + name + ')':<30} {seconds:8.2f} s")


if __name__ == "__main__":
    main()
