"""A portfolio bank for verified candidates: which gain vectors, tried in order until one is
safe, rescue the training scenes where the default gains are not safe.

    python scripts/studies/portfolio.py [--data data/mixed] [--model models/cfplan_mixed.pt]
        [--out runs/portfolio] [--pool 48] [--size 16] [--scenes N]

1. Every labelled training scene (the first N with --scenes) is planned with the default
   gains against its perceived voxels and checked for the whole arm (sim.verify, what
   `plan --depth` does): the scenes where that plan is not safe are the hard ones.
2. The pool: the default gains, the model's mean label, then the best labels of the
   training scenes whose label succeeded where the default gains failed (specialists).
   Each is planned on every hard scene the same way: a (pool x hard scenes) matrix of safe
   successes and J, kept in OUT/matrix_rXXmm.npz (per voxel radius) after every vector (a
   rerun resumes).
3. learn.portfolio.greedy_portfolio orders --size vectors (the default first, then the one
   that rescues the most hard scenes not yet rescued); OUT/model.pt is --model with that
   portfolio as its bank, so `evaluate --methods learned+verify,bank+verify --pick first`
   and `plan --depth --candidates K --pick first` try them. Prints the coverage curve.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

from cfplan.config import load_config
from cfplan.learn.checkpoint import read_checkpoint
from cfplan.learn.models import load_model
from cfplan.learn.portfolio import coverage_curve, greedy_portfolio
from cfplan.planner.gains import default_gains
from cfplan.sim.verify import verify_candidates
from cfplan.storage.atomic import atomic_write
from cfplan.storage.labels import LabelsFile
from cfplan.storage.scenes import ScenesFile


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", type=Path, default=Path("data/mixed"))
    parser.add_argument("--model", type=Path, default=Path("models/cfplan_mixed.pt"))
    parser.add_argument("--out", type=Path, default=Path("runs/portfolio"))
    parser.add_argument("--pool", type=int, default=48)
    parser.add_argument("--size", type=int, default=16)
    parser.add_argument("--scenes", type=int, default=None, help="the first N labelled")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    cfg = load_config(None, ["scenes.family=mixed"])
    with (
        ScenesFile(args.data / "train_scenes.h5") as sf,
        LabelsFile(args.data / "train_labels.h5") as lf,
    ):
        lf.check_scenes(sf.fingerprint, args.data / "train_scenes.h5")
        indices = lf.indices[: args.scenes]
        radius = cfg.perception.voxel_radius  # as plan --depth perceives
        scenes = [sf.read(k).with_voxel_radius(radius) for k in indices]
        labels = [lf.read(k) for k in indices]
    default = default_gains(cfg.planner)
    failing = [lab for lab in labels if not lab.default_success]
    print(
        f"labelling evaluations that succeeded: {share(labels):.0%} over the "
        f"{len(labels)} scenes, {share(failing):.0%} over the {len(failing)} where the default "
        "gains failed"
    )
    start = t0 = time.perf_counter()
    screen = [plan(default, rec, cfg) for rec in scenes]
    hard = [i for i, (ok, _) in enumerate(screen) if not ok]
    print(
        f"default gains safe on {len(scenes) - len(hard)}/{len(scenes)} training scenes "
        f"({time.perf_counter() - t0:.0f} s); {len(hard)} hard"
    )
    specialists = [lab.gains for lab in labels if lab.success and not lab.default_success]
    pool = np.array([default, load_model(args.model).mean_label(), *specialists])[: args.pool]
    matrix = args.out / f"matrix_r{radius * 1000:.0f}mm.npz"  # one per voxel radius
    safe, cost = cross_matrix(pool, [scenes[i] for i in hard], cfg, matrix)
    order = greedy_portfolio(safe, cost, args.size)
    curve = coverage_curve(safe, order)
    rescued = [f"K={k + 1}: {c:.0%}" for k, c in enumerate(curve)]
    print(f"pool {len(pool)}; hard scenes rescued by the first K: " + ", ".join(rescued))
    print(f"any pool vector safe on {safe.any(axis=0).mean():.0%} of the hard scenes")
    write_model(args.model, args.out / "model.pt", pool[order], indices, len(hard))
    print(f"({time.perf_counter() - start:.0f} s in all)")


def share(labels: list) -> float:
    """The share of the labelling search's evaluations that succeeded, over these labels."""
    runs = [np.asarray(lab.history_success, bool) for lab in labels]
    return float(np.concatenate(runs).mean()) if runs else 0.0


def plan(gains: np.ndarray, rec, cfg) -> tuple[bool, float]:
    """(safe success, J) of one plan against the scene's voxels, checked for the whole arm."""
    _, tried = verify_candidates([gains], rec.voxels, rec.start_q, rec.goal, cfg)
    return tried[0].safe_success, tried[0].rollout.cost.J


def cross_matrix(pool: np.ndarray, scenes: list, cfg, path: Path):
    """safe (V, S), cost (V, S) of every pool vector on every scene; resumes from path."""
    safe = np.zeros((len(pool), len(scenes)), bool)
    cost = np.full((len(pool), len(scenes)), np.inf)
    done = 0
    if path.exists():
        kept = np.load(path)
        if np.array_equal(kept["pool"], pool) and kept["safe"].shape[1] == len(scenes):
            done = int(kept["done"])
            safe[:done], cost[:done] = kept["safe"][:done], kept["cost"][:done]
    for v in range(done, len(pool)):
        t0 = time.perf_counter()
        for s, rec in enumerate(scenes):
            safe[v, s], cost[v, s] = plan(pool[v], rec, cfg)
        save_matrix(path, pool=pool, safe=safe, cost=cost, done=v + 1)
        print(
            f"vector {v + 1}/{len(pool)}: safe on {safe[v].sum()}/{len(scenes)} hard scenes "
            f"({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    return safe, cost


def save_matrix(path: Path, **arrays) -> None:
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)

    atomic_write(path, write)


def write_model(source: Path, out: Path, bank: np.ndarray, indices: list[int], hard: int):
    state = read_checkpoint(source)
    state["bank"] = bank.tolist()
    state["bank_kind"] = (
        f"portfolio of {len(bank)} (scripts/studies/portfolio.py over {len(indices)} training "
        "scenes, "
        f"{hard} hard)"
    )
    atomic_write(out, lambda tmp: torch.save(state, tmp))
    print(f"wrote {out}")


if __name__ == "__main__":
    sys.exit(main())
