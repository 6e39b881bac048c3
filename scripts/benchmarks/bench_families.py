"""Per scene family: generation rate, rejected candidates, blocked straight lines, and
default-gain PMAF against RRT-Connect on the generated scenes.

    python scripts/benchmarks/bench_families.py [--n 30] [--seed 2027] [--out data/families]

For each family F this runs `cfplan gen-scenes --family F --n N --seed SEED` into
OUT/F.h5 (timed; resumed files are not re-timed) and `cfplan evaluate --methods default,rrt`
into OUT/F_eval/, then prints one Markdown table. Rejected: the share of candidate scenes
drawn and thrown away (no collision-free start, or no reachable pre-grasp goal with the arm
clear) before a scene passed.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from cfplan.config import FAMILIES, load_config
from cfplan.stages import evaluate, gen_scenes
from cfplan.storage.scenes import ScenesFile


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=30)
    parser.add_argument("--seed", type=int, default=2027)
    parser.add_argument("--out", type=Path, default=Path("data/families"))
    parser.add_argument("--families", default=",".join(FAMILIES))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for family in args.families.split(","):
        cfg = load_config(None, [f"scenes.family={family}"])
        scenes = args.out / f"{family}.h5"
        t0 = time.perf_counter()
        made, _ = gen_scenes.run(cfg, args.n, args.seed, scenes)
        rate = made / (time.perf_counter() - t0) if made else float("nan")
        with ScenesFile(scenes) as sf:
            recs = [sf.read(k) for k in sf.indices]
        attempts = np.array([r.attempts for r in recs])
        blocked = np.mean([r.straight_blocked for r in recs])
        gap = np.median([r.goal_clearance for r in recs])
        report = args.out / f"{family}_eval"
        ask = evaluate.EvaluateRequest(scenes=scenes, out=report, methods="default,rrt")
        res = evaluate.run(ask, cfg)
        pmaf, rrt = res["default"], res["rrt-connect"]
        rows.append(
            f"| {family} | {len(recs)} | {rate:.2f} | {1 - len(recs) / attempts.sum():.0%} "
            f"| {blocked:.0%} | {gap * 100:.1f} | {pmaf['success'].mean():.0%} "
            f"| {int(pmaf['contact'].sum())} | {np.median(pmaf['arm_clearance']) * 100:.1f} "
            f"| {rrt['success'].mean():.0%} |"
        )
        print(rows[-1], flush=True)
    print(
        "\n| family | scenes | generated [scenes/s] | rejected | straight line blocked "
        "| goal clearance p50 [cm] | default PMAF success | PMAF contacts "
        "| PMAF arm clearance p50 [cm] | RRT-Connect success |"
    )
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
