"""Issue 13's target comparison: train the gain predictor once per target on the same split
of the committed dataset, then compare validation error per gain group and test success.

    python scripts/studies/compare_targets.py [--data data/mixed] [--out runs/targets]
        [--targets argmin,robust,leader,critic] [--set section.key=value ...]

Trains `OUT/<target>.pt` for each target, resuming a half-trained one: argmin (the label's
best gains), robust (the log-mean of the 5 cheapest successes), leader (the argmin, each
agent's gains weighted by its share of the labelled rollout), critic (a network scoring
gains for a scene, trained on every evaluation, choosing among the training labels). Then
evaluates default gains, the mean label and each model (K = 1) on the test scenes with the
true geometry (the evaluate stage: results.h5, report.md with paired bootstrap intervals
against the default, plots) in OUT/eval, and writes OUT/TARGETS.md with both tables. The
test scenes regenerate like make_dataset's (seed 2000) if missing.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from cfplan.config import load_config
from cfplan.learn.models import load_model
from cfplan.learn.report import GROUP_ORDER, format_metrics
from cfplan.planner.gains import default_gains
from cfplan.stages.evaluate import evaluate
from cfplan.stages.gen_scenes import run as generate_scenes
from cfplan.stages.train import TrainRequest
from cfplan.stages.train import run as train
from cfplan.storage.atomic import atomic_write_text
from cfplan.storage.labels import LabelsFile

TEST_SEED = 2000  # scripts/tools/make_dataset.py's


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", type=Path, default=Path("data/mixed"))
    parser.add_argument("--out", type=Path, default=Path("runs/targets"))
    parser.add_argument("--targets", default="argmin,robust,leader,critic")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--set", action="append", default=[], help="config override")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    targets = args.targets.split(",")
    train_scenes, train_labels = args.data / "train_scenes.h5", args.data / "train_labels.h5"
    test_scenes, test_labels = args.data / "test_scenes.h5", args.data / "test_labels.h5"
    base = load_config(None, ["scenes.family=mixed", *args.set])
    ensure_test_scenes(test_scenes, test_labels, base)
    reports, seconds = {}, {}
    for target in targets:
        cfg = load_config(None, ["scenes.family=mixed", f"train.target={target}", *args.set])
        t0 = time.perf_counter()
        ask = TrainRequest(
            scenes=train_scenes, labels=train_labels, out=args.out / f"{target}.pt",
            device=args.device, progress=True,
        )  # fmt: skip
        reports[target] = train(ask, cfg)
        seconds[target] = time.perf_counter() - t0
        print(f"{target}: trained in {seconds[target]:.0f} s")
    models = {t: load_model(args.out / f"{t}.pt") for t in targets}
    sources: dict = {
        "default": default_gains(base.planner),
        "mean label": models[targets[0]].mean_label(),
    }
    for target, model in models.items():
        sources[f"learned ({target})"] = predictor_source(model)
    command = "python scripts/studies/compare_targets.py " + " ".join(sys.argv[1:])
    arrays = evaluate(test_scenes, sources, base, args.out / "eval", None, command, True)
    text = summary(targets, reports, seconds, arrays, command, train_labels)
    atomic_write_text(args.out / "TARGETS.md", text)
    print(text)


def ensure_test_scenes(scenes: Path, labels: Path, cfg) -> None:
    """Regenerate as many test scenes as are labelled (make_dataset's seed), if missing."""
    with LabelsFile(labels) as lf:
        n = max(lf.indices) + 1
    if not scenes.exists():
        generate_scenes(cfg, n, TEST_SEED, scenes)


def predictor_source(model):
    def predict(rec) -> np.ndarray:
        return model.predict(rec.points, np.concatenate([rec.start_ee, rec.goal]))

    return predict


def summary(targets, reports, seconds, arrays, command, train_labels) -> str:
    with LabelsFile(train_labels) as lf:
        n_train = len(lf.indices)
    lines = [
        "# Targets compared",
        "",
        f"`{command}`; {n_train} labelled training scenes (successful ones kept, 20 % held "
        "out for validation, the same split for every target).",
        "",
        "## Validation: R^2 per gain group (r2 / r2 weighted by the leader shares)",
        "",
        "| target | method | " + " | ".join(GROUP_ORDER) + " | best epoch | train s |",
        "| --- | --- | " + " | ".join("---" for _ in GROUP_ORDER) + " | --- | --- |",
    ]
    for target in targets:
        r = reports[target]
        if "pick_success" in r.metrics:  # the critic: no regression of the gains
            continue
        for method in ("model", "mean label", "default gains"):
            cells = [
                f"{r.metrics[method][g]['r2']:.2f} / {r.metrics[method][g]['r2_acting']:.2f}"
                for g in GROUP_ORDER
            ]
            tail = f"{r.best_epoch + 1} | {seconds[target]:.0f}" if method == "model" else " | "
            lines.append(f"| {target} | {method} | " + " | ".join(cells) + f" | {tail} |")
    for target in targets:
        if "pick_success" in reports[target].metrics:
            lines += ["", f"{target}: " + format_metrics(reports[target].metrics)]
    lines += ["", "## Test success (true geometry, K = 1)", ""]
    lines += ["| method | success | contact | J p50 |", "| --- | --- | --- | --- |"]
    for name, m in arrays.items():
        lines.append(
            f"| {name} | {m['success'].mean():.0%} | {m['contact'].mean():.0%} | "
            f"{np.median(m['J']):.3f} |"
        )
    lines += ["", "Per family and with paired bootstrap intervals: eval/report.md.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
