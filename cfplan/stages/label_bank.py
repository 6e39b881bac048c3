"""label-bank: the choice target's labels. Every vector of a model's bank is rolled out on
every scene and judged as evaluate judges a gain vector (sim.check.judged_rollout: the
planner on the true scene, densely re-checked); per scene the success and cost J of each
vector go into an outcomes file (resumable, one record per scene)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cfplan.config import Config, config_to_yaml, sections_yaml
from cfplan.errors import CfplanError
from cfplan.label.pool import open_pool
from cfplan.storage.guard import check_output
from cfplan.storage.outcomes import OUTCOME_SECTIONS, OUTCOMES_KIND, OUTCOMES_SCHEMA
from cfplan.storage.records import RecordWriter
from cfplan.storage.scenes import ScenesFile


@dataclass(frozen=True)
class BankSummary:
    """Scenes measured now and before; success (V,) share of each vector over all scenes."""

    measured: int
    already: int
    success: np.ndarray
    any_success: float
    wall_seconds: float


def bank_outcomes(scenes_path: str, index: int, bank: np.ndarray, cfg: Config):
    """Worker entry point: (index, success (V,), cost (V,)) of the bank on one scene."""
    from cfplan.sim.check import judged_rollout
    from cfplan.sim.world import SimWorld

    with ScenesFile(scenes_path) as f:
        rec = f.read(index).with_voxel_radius(cfg.perception.voxel_radius)
    success = np.zeros(len(bank), bool)
    cost = np.zeros(len(bank))
    with SimWorld() as world:
        world.set_obstacles(rec.primitives)
        for v, gains in enumerate(bank):
            judged = judged_rollout(world, rec, gains, cfg).cost
            success[v], cost[v] = judged.success, judged.J
    return index, success, cost


@dataclass(frozen=True, kw_only=True)
class LabelBankRequest:
    """The `label-bank` command: the scenes, the model whose bank is measured, the outcomes
    file it grows (out) and the local workers."""

    scenes: Path
    model: Path
    out: Path
    workers: int = 1
    progress: bool = False


def run(request: LabelBankRequest, cfg: Config) -> BankSummary:
    scenes, model, out = request.scenes, request.model, request.out
    workers, progress = request.workers, request.progress
    check_output(out, OUTCOMES_KIND, {"--scenes": scenes, "--model": model})
    from cfplan.learn.models import load_model

    bank = np.asarray(load_model(model).bank, float)
    if not len(bank):
        raise CfplanError(f"{model} has no bank of gain vectors to measure")
    with ScenesFile(scenes) as sf:
        indices = sf.indices
        if not indices:
            raise CfplanError(f"{scenes} holds no scenes to measure")
        header = {
            "outcome_config": sections_yaml(cfg, OUTCOME_SECTIONS),
            "scenes_fingerprint": sf.fingerprint,
            "scenes_file": Path(scenes).name,
            "bank": bank,
        }
    t0 = time.perf_counter()
    pool = open_pool("local", workers, None)
    try:
        stored = {"config": config_to_yaml(cfg), "bank_source": str(model)}
        writer = RecordWriter(out, OUTCOMES_KIND, OUTCOMES_SCHEMA, header, stored=stored)
    except BaseException:
        pool.close()
        raise
    with writer:
        todo = [k for k in indices if k not in writer.committed()]
        bar = tqdm(
            total=len(indices),
            initial=len(indices) - len(todo),
            desc="label-bank",
            unit="scene",
            disable=not progress,
        )
        try:
            tasks = [(str(scenes), k, bank, cfg) for k in todo]
            for index, success, cost in pool.run(bank_outcomes, tasks) if todo else ():
                writer.write(index, {"success": success, "cost": cost}, {"index": index})
                bar.update(1)
        finally:
            bar.close()
            pool.close()
    from cfplan.storage.outcomes import OutcomesFile

    with OutcomesFile(out) as f:
        got = f.read_all()
    return BankSummary(
        len(todo),
        len(indices) - len(todo),
        got.success.mean(axis=0),
        float(got.success.any(axis=1).mean()),
        time.perf_counter() - t0,
    )
