"""tune-fixed: the best single gain vector for a whole set of scenes (HEBO on mean J), the
strongest baseline a learned predictor has to beat."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml

from cfplan.config import Config
from cfplan.gains_io import load_gains, save_gains_yaml
from cfplan.label.loop import optimise
from cfplan.planner.pmaf import default_gains
from cfplan.sim.rollout import run_rollout
from cfplan.sim.world import SimWorld
from cfplan.store_scenes import ScenesFile


def tune_fixed(scenes: str | Path, out: str | Path, cfg: Config) -> tuple[np.ndarray, bool]:
    """Tune (or reuse, if `out` was tuned on the same scenes and settings) one 36-vector.
    Returns (gains, reused)."""
    out = Path(out)
    with ScenesFile(scenes) as sf:
        key = f"{sf.fingerprint}-{cfg.label.evals}-{cfg.label.batch}-{cfg.label.space}"
        records = [sf.read(k) for k in sf.indices]
    if out.exists():
        meta = (yaml.safe_load(out.read_text()) or {}).get("meta", {})
        if meta.get("key") == key:
            return load_gains(str(out), cfg.planner), True
    with SimWorld() as world:

        def mean_cost(p: np.ndarray) -> tuple[float, bool]:
            results = []
            for rec in records:
                world.set_obstacles(rec.primitives)
                r = run_rollout(world, rec.primitives, rec.voxels, rec.start_q, rec.goal, p, cfg)
                results.append((r.cost.J, r.cost.success))
            costs, ok = zip(*results, strict=True)
            return float(np.mean(costs)), bool(np.mean(ok) >= 0.5)

        result = optimise(mean_cost, cfg.label, default_gains(cfg.planner), cfg.label.seed)
    save_gains_yaml(
        out,
        result.gains,
        note=f"best fixed gains: mean J {result.cost:.4f} over "
        f"{len(records)} scenes of {Path(scenes).name}",
        meta={"key": key},
    )
    return result.gains, False
