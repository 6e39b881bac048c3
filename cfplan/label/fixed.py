"""tune-fixed: the best single gain vector for a whole set of scenes (HEBO on mean J), the
strongest baseline a learned predictor has to beat."""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

from cfplan.config import Config
from cfplan.gains_io import load_gains, save_gains_yaml
from cfplan.label.loop import optimise
from cfplan.planner.pmaf import default_gains
from cfplan.store_scenes import ScenesFile


def scene_costs(scenes: str, index: int, candidates: list[np.ndarray], cfg: Config):
    """(J, success) of every candidate gain vector on one scene (a worker task)."""
    from cfplan.sim.rollout import run_rollout
    from cfplan.sim.world import SimWorld

    with ScenesFile(scenes) as sf:
        rec = sf.read(index)
    out = []
    with SimWorld() as world:
        world.set_obstacles(rec.primitives)
        for p in candidates:
            r = run_rollout(world, rec.primitives, rec.voxels, rec.start_q, rec.goal, p, cfg)
            out.append((r.cost.J, r.cost.success))
    return out


def tune_fixed(
    scenes: str | Path, out: str | Path, cfg: Config, workers: int = 1
) -> tuple[np.ndarray, bool]:
    """Tune (or reuse, if `out` was tuned on the same scenes and settings) one 36-vector.
    A candidate's cost is its mean J over the scenes. Returns (gains, reused)."""
    out = Path(out)
    with ScenesFile(scenes) as sf:
        key = f"{sf.fingerprint}-{cfg.label.evals}-{cfg.label.batch}-{cfg.label.space}"
        indices = sf.indices
    if out.exists():
        meta = (yaml.safe_load(out.read_text()) or {}).get("meta", {})
        if meta.get("key") == key:
            return load_gains(str(out), cfg.planner), True
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:

        def evaluate_batch(candidates: list[np.ndarray]) -> list[tuple[float, bool]]:
            per_scene = list(
                pool.map(
                    scene_costs,
                    [str(scenes)] * len(indices),
                    indices,
                    [candidates] * len(indices),
                    [cfg] * len(indices),
                )
            )
            costs = np.array([[c for c, _ in row] for row in per_scene])  # (scenes, batch)
            ok = np.array([[s for _, s in row] for row in per_scene])
            return [
                (float(costs[:, i].mean()), bool(ok[:, i].mean() >= 0.5))
                for i in range(len(candidates))
            ]

        result = optimise(
            None,
            cfg.label,
            default_gains(cfg.planner),
            cfg.label.seed,
            evaluate_batch=evaluate_batch,
        )
    save_gains_yaml(
        out,
        result.gains,
        note=f"best fixed gains: mean J {result.cost:.4f} over "
        f"{len(indices)} scenes of {Path(scenes).name}",
        meta={"key": key},
    )
    return result.gains, False
