"""The label stage: every scene's ask/tell loop as one task, on a local process pool or on
Dask distributed; results stream back to the one writer of labels.h5 (resumable)."""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cfplan.config import LABEL_SECTIONS, Config, config_to_yaml, sections_yaml
from cfplan.core.labels import LabelRecord
from cfplan.errors import CfplanError
from cfplan.label import space as S  # noqa: N812
from cfplan.label.loop import optimise
from cfplan.label.pool import open_pool
from cfplan.planner.gains import default_gains
from cfplan.storage.labels import label_datasets
from cfplan.storage.records import LABELS_KIND, LABELS_SCHEMA, RecordWriter
from cfplan.storage.scenes import ScenesFile


@dataclass(frozen=True)
class LabelSummary:
    labelled: int
    already: int
    success: int
    default_success: int
    wall_seconds: float


def label_seed(cfg: Config, index: int) -> int:
    seq = np.random.SeedSequence(cfg.label.seed, spawn_key=(index,))
    return int(seq.generate_state(1)[0])


def label_one(scenes_path: str, index: int, cfg: Config) -> LabelRecord:
    """Worker entry point: the whole loop for one scene (a function of its inputs alone)."""
    import torch

    from cfplan.label.objective import RolloutObjective
    from cfplan.sim.world import SimWorld

    torch.set_num_threads(1)
    with ScenesFile(scenes_path) as f:
        rec = f.read(index)
    with SimWorld() as world:
        objective = RolloutObjective(world, rec, cfg)
        return optimise(
            objective, cfg.label, default_gains(cfg.planner), label_seed(cfg, index), index
        )


@dataclass(frozen=True, kw_only=True)
class LabelRequest:
    """What `label` is asked: the scenes file and the labels file it grows (out); workers
    on the local pool or Dask (backend; scheduler: a running Dask scheduler's address);
    first: label only the first that many scenes (a dataset labelled in steps)."""

    scenes: Path
    out: Path
    workers: int = 1
    backend: str = "local"
    scheduler: str | None = None
    progress: bool = False
    first: int | None = None


def label_scenes(request: LabelRequest, cfg: Config) -> LabelSummary:
    """Label every scene of request.scenes not yet in request.out (with `first`, of its
    first `first` scenes only: a dataset labelled in steps stays in steps when its scenes
    file holds more)."""
    scenes, out, first = Path(request.scenes), Path(request.out), request.first
    workers, backend, scheduler = request.workers, request.backend, request.scheduler
    progress = request.progress
    lc = cfg.label
    try:
        S.check_inside(lc, default_gains(cfg.planner))
    except ValueError as exc:
        raise CfplanError(f"the default gains must lie inside the search space: {exc}") from None
    with ScenesFile(scenes) as sf:
        indices = sf.indices[:first]
        if not indices:
            raise CfplanError(f"{scenes} holds no scenes to label")
        sf.require_voxel_radius(cfg, "labels")
        header = {
            "label_config": sections_yaml(cfg, LABEL_SECTIONS),
            "scenes_fingerprint": sf.fingerprint,
            "scenes_file": Path(scenes).name,
        }
    t0 = time.perf_counter()
    pool = open_pool(backend, workers, scheduler)  # first: a bad address writes nothing
    try:
        stored = {"config": config_to_yaml(cfg)}
        writer = RecordWriter(out, LABELS_KIND, LABELS_SCHEMA, header, stored=stored)
    except BaseException:
        pool.close()
        raise
    counts = {"success": 0, "default": 0, "n": 0}
    with writer:
        done = writer.committed()
        todo = [k for k in indices if k not in done]
        bar = tqdm(
            total=len(indices),
            initial=len(indices) - len(todo),
            desc="labelling",
            unit="scene",
            disable=not progress,
        )
        try:
            tasks = [(str(scenes), k, cfg) for k in todo]
            for result in pool.run(label_one, tasks) if todo else ():
                writer.write(result.index, *label_datasets(result))
                counts["n"] += 1
                counts["success"] += result.success
                counts["default"] += result.default_success
                bar.set_postfix(success=f"{counts['success'] / counts['n']:.0%}")
                bar.update(1)
        finally:
            bar.close()
            pool.close()
    return LabelSummary(
        counts["n"],
        len(indices) - len(todo),
        counts["success"],
        counts["default"],
        time.perf_counter() - t0,
    )
