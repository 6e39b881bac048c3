"""Make the labelled dataset of issue 13: mixed-family training and test scenes, labelled
with HEBO at the paper's budget, in steps, so that a kill or the end of a machine loses at
most one step and the labels can be committed as they grow.

    python scripts/tools/make_dataset.py [--out data/mixed] [--train 1000] [--test 200]
        [--step 100] [--workers 2] [--set section.key=value ...]

Scenes are not kept in git (about 1 MB each): they regenerate from (config, family, seed)
with `cfplan gen-scenes --family mixed` (train seed 1000, test seed 2000), and the labels
file checks them by fingerprint. Every step grows the scenes file by --step scenes and
labels them (`cfplan label` resumes where the file stops); the labels files and CARD.md,
with the commands, the config, the code version and the counts so far, are what to commit.
Run it again after a kill, or on a new machine after a checkout: it carries on.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from cfplan.config import config_to_yaml, load_config
from cfplan.label.run import LabelRequest, label_scenes
from cfplan.stages.gen_scenes import run as generate_scenes
from cfplan.storage.atomic import atomic_write_text
from cfplan.storage.labels import LabelsFile
from cfplan.storage.records import partial_path
from cfplan.storage.scenes import ScenesFile
from cfplan.storage.version import code_version

SEEDS = {"train": 1000, "test": 2000}
# The dataset's own settings: data/mixed was generated and labelled with 3 cm voxel spheres
# (the default before plan-time perception went to 2 cm), so its scenes and labels resume
# unchanged; evaluate plans its test scenes with the config's radius.
DATASET_SETTINGS = ("scenes.family=mixed", "perception.voxel_radius=0.03")


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--out", type=Path, default=Path("data/mixed"))
    parser.add_argument("--train", type=int, default=1000)
    parser.add_argument("--test", type=int, default=200)
    parser.add_argument("--step", type=int, default=100)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--set", action="append", default=[], help="config override")
    args = parser.parse_args()
    overrides = merged_overrides(DATASET_SETTINGS, args.set)
    cfg = load_config(None, overrides)
    args.out.mkdir(parents=True, exist_ok=True)
    # Test scenes first, in small steps too: a held-out set is needed before anything else.
    for split, total in (("test", args.test), ("train", args.train)):
        if total <= 0:  # e.g. --train 0: the test split alone
            continue
        scenes = args.out / f"{split}_scenes.h5"
        labels = args.out / f"{split}_labels.h5"
        # A step's scenes must cover what is already labelled (a new machine starts from
        # the committed labels and no scenes), so the first step starts there.
        first = max(args.step, -(-labelled_count(labels) // args.step) * args.step)
        for n in range(min(first, total), total + args.step, args.step):
            n = min(n, total)
            t0 = time.perf_counter()
            generate_scenes(cfg, n, SEEDS[split], scenes)
            ask = LabelRequest(scenes=scenes, out=labels, workers=args.workers, first=n)
            label_scenes(ask, cfg)
            write_card(args.out, cfg, overrides, args)
            done = labelled_count(labels)  # a scenes file grown further earlier counts too
            print(f"{split}: {done}/{total} scenes labelled ({time.perf_counter() - t0:.0f} s)")
            if n == total:
                break


def merged_overrides(pinned: tuple[str, ...], given: list[str]) -> list[str]:
    """The dataset's pinned settings, less those the command line sets again, then those."""
    keys = {item.split("=", 1)[0] for item in given}
    return [item for item in pinned if item.split("=", 1)[0] not in keys] + list(given)


def labelled_count(labels: Path) -> int:
    """1 + the highest scene index labelled, in the finished file or its partial folder."""
    count = 0
    for path in (labels, partial_path(labels)):
        if path.exists():
            with LabelsFile(path) as lf:
                count = max(count, max(lf.indices, default=-1) + 1)
    return count


def label_summary(scenes: Path, labels: Path) -> str:
    if not labels.exists():
        return "none yet"
    with LabelsFile(labels) as lf, ScenesFile(scenes) as sf:
        recs = [lf.read(k) for k in lf.indices]
        families = [sf.read(k).family for k in lf.indices]
    success = np.array([r.success for r in recs])
    default = np.array([r.default_success for r in recs])
    seconds = np.array([r.search_seconds + r.rollout_seconds for r in recs])
    lines = [
        f"{len(recs)} scenes; best gains succeed on {success.mean():.0%}, default gains on "
        f"{default.mean():.0%}; labelling {np.median(seconds):.1f} s per scene and worker "
        "(median)",
        "",
        "| family | scenes | best gains succeed | default gains succeed | J p50 |",
        "| --- | --- | --- | --- | --- |",
    ]
    for family in sorted(set(families)):
        mask = np.array(families) == family
        costs = np.array([r.cost for r in recs])[mask]
        lines.append(
            f"| {family} | {mask.sum()} | {success[mask].mean():.0%} | "
            f"{default[mask].mean():.0%} | {np.median(costs):.3f} |"
        )
    return "\n".join(lines)


def write_card(out: Path, cfg, overrides: list[str], args) -> None:
    sets = " ".join(f"--set {o}" for o in args.set)
    lines = [
        "# Labelled mixed-family dataset",
        "",
        f"Made by `python scripts/tools/make_dataset.py --out {out} --train {args.train} --test "
        f"{args.test} --step {args.step} --workers {args.workers}{' ' + sets if sets else ''}`"
        f" (code version {code_version()}).",
        "",
        "Scenes are regenerated, not stored: `cfplan gen-scenes --family mixed --seed 1000 "
        f"--n N --out {out}/train_scenes.h5 --set perception.voxel_radius="
        f"{cfg.perception.voxel_radius:g}` and `--seed 2000` for the test scenes (the labels "
        "files refuse scenes with another config or seed). Config overrides: "
        f"`{' '.join(overrides)}`; the full config is stored in every labels file.",
        "",
    ]
    for split in ("test", "train"):
        scenes, labels = out / f"{split}_scenes.h5", out / f"{split}_labels.h5"
        lines += [f"## {split}", "", label_summary(scenes, labels), ""]
    lines += ["## Config", "", "```yaml", config_to_yaml(cfg).rstrip(), "```", ""]
    atomic_write_text(out / "CARD.md", "\n".join(lines))


if __name__ == "__main__":
    sys.exit(main())
