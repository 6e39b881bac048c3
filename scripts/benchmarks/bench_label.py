"""Labelling: time per scene at the paper's budget, HEBO against random search in both search
spaces, and label repeatability.

    python scripts/benchmarks/bench_label.py [--n 10] [--evals 56] [--batch 8] [--workers 2]
        [--repeat 3] [--only OPTIMIZER:SPACE ...] [--set section.key=value ...]

All runs use the same generated scenes (default config) and budget. Prints, per optimizer and
space: median best J, successes of the best gains (and of the default gains), seconds per
scene and the share spent inside the searcher (HEBO's GP fit and acquisition). Then, for the
first `--repeat` scenes labelled with `--repeat` seeds: the spread of the best log-gains
across seeds of one scene against their spread across scenes.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from cfplan.config import load_config
from cfplan.label.run import LabelRequest, label_scenes
from cfplan.stages.gen_scenes import run as generate_scenes
from cfplan.storage.labels import LabelsFile


def run(scenes: Path, out: Path, args, space: str, optimizer: str, seed: int = 0):
    cfg = load_config(
        args.config,
        [
            f"label.evals={args.evals}",
            f"label.batch={args.batch}",
            f"label.space={space}",
            f"label.optimizer={optimizer}",
            f"label.seed={seed}",
            *args.set,
        ],
    )
    t0 = time.perf_counter()
    label_scenes(LabelRequest(scenes=scenes, out=out, workers=args.workers), cfg)
    wall = time.perf_counter() - t0
    with LabelsFile(out) as f:
        recs = [f.read(k) for k in f.indices]
    search = np.array([r.search_seconds for r in recs])
    rollout = np.array([r.rollout_seconds for r in recs])
    return recs, wall, search, rollout


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=10)
    parser.add_argument("--seed", type=int, default=11)
    parser.add_argument("--evals", type=int, default=56)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--config", default=None)
    parser.add_argument("--set", action="append", default=[], help="config override")
    parser.add_argument(
        "--only", action="append", default=[], help="OPTIMIZER:SPACE to run (default: all four)"
    )
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        scenes = tmp / "scenes.h5"
        generate_scenes(load_config(args.config), args.n, args.seed, scenes)
        print(
            f"labelling {args.n} generated scenes (seed {args.seed}), {args.evals} evaluations "
            f"in batches of {args.batch}, {args.workers} workers"
        )
        head = (
            f"{'optimizer':<8} {'space':<10} {'J p50':>8} {'J p25':>8} {'best ok':>8} "
            f"{'default ok':>10} {'s/scene':>8} {'search %':>9} {'GP fallbacks':>12}"
        )
        print(head)
        print("-" * len(head))
        labels = {}
        runs = [(o, s) for o in ("hebo", "random") for s in ("per_agent", "shared")]
        if args.only:
            runs = [tuple(item.split(":", 1)) for item in args.only]
        for optimizer, space in runs:
            recs, _, search, rollout = run(
                scenes, tmp / f"{optimizer}_{space}.h5", args, space, optimizer
            )
            labels[(optimizer, space)] = recs
            J = np.array([r.cost for r in recs])
            per_scene = search + rollout
            print(
                f"{optimizer:<8} {space:<10} {np.median(J):>8.4f} "
                f"{np.percentile(J, 25):>8.4f} "
                f"{sum(r.success for r in recs):>4}/{len(recs):<3} "
                f"{sum(r.default_success for r in recs):>6}/{len(recs):<3} "
                f"{np.median(per_scene):>8.1f} "
                f"{100 * search.sum() / per_scene.sum():>8.0f}% "
                f"{sum(r.gp_fallbacks for r in recs):>12}"
            )
        first = next(iter(labels.values()))
        print(
            f"(median default-gains J on these scenes: "
            f"{np.median([r.default_cost for r in first]):.4f})"
        )
        hebo_spaces = [s for o, s in runs if o == "hebo"]
        if args.repeat > 1 and hebo_spaces:
            print()
            repeatability(scenes, tmp, args, labels, hebo_spaces)


def repeatability(scenes: Path, tmp: Path, args, labels: dict, spaces: list[str]) -> None:
    """Spread of the best gains between seeds of one scene against across scenes."""
    print(f"label repeatability: the first {args.repeat} scenes, HEBO, seeds 0..{args.repeat - 1}")
    head = (
        f"{'space':<10} {'log-gain sd, same scene':>24} {'across scenes':>14} "
        f"{'J sd same scene':>16} {'J sd across':>12}"
    )
    print(head)
    print("-" * len(head))
    for space in spaces:
        by_seed = [labels[("hebo", space)][: args.repeat]]
        for seed in range(1, args.repeat):
            sub = tmp / f"sub_{space}_{seed}.h5"
            if not sub.exists():
                _subset(scenes, tmp / "subset.h5", args.repeat, args.seed, args.config)
            recs, *_ = run(tmp / "subset.h5", sub, args, space, "hebo", seed)
            by_seed.append(recs)
        G = np.log(np.array([[r.gains for r in recs] for recs in by_seed]))  # (seeds, k, 36)
        J = np.array([[r.cost for r in recs] for recs in by_seed])
        all_scenes = np.log(np.array([r.gains for r in labels[("hebo", space)]]))
        within = G.std(axis=0).mean()
        across = all_scenes.std(axis=0).mean()
        j_within = J.std(axis=0).mean()
        j_across = np.array([r.cost for r in labels[("hebo", space)]]).std()
        print(f"{space:<10} {within:>24.3f} {across:>14.3f} {j_within:>16.4f} {j_across:>12.4f}")


def _subset(scenes: Path, out: Path, k: int, seed: int, config) -> None:
    """The first k scenes again (same seed: identical scenes), for the repeatability runs."""
    if not out.exists():
        generate_scenes(load_config(config), k, seed, out)


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"(whole benchmark {time.perf_counter() - t0:.0f} s)")
