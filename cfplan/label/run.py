"""The label stage: every scene's ask/tell loop as one task, on a local process pool or on
Dask distributed; results stream back to the one writer of labels.h5 (resumable)."""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cfplan.config import Config, config_to_yaml
from cfplan.errors import CfplanError
from cfplan.label import space as S  # noqa: N812
from cfplan.label.loop import optimise
from cfplan.planner.pmaf import default_gains
from cfplan.store import LABELS_KIND, LABELS_SCHEMA, RecordWriter
from cfplan.store_labels import LabelRecord
from cfplan.store_scenes import ScenesFile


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


def label_scenes(
    scenes: str | Path,
    out: str | Path,
    cfg: Config,
    workers: int = 1,
    backend: str = "local",
    scheduler: str | None = None,
    progress: bool = False,
) -> LabelSummary:
    """Label every scene of `scenes` not yet in `out`."""
    lc = cfg.label
    if lc.batch < 1 or lc.evals < lc.batch:
        raise CfplanError(f"--evals ({lc.evals}) must be at least --batch ({lc.batch})")
    if lc.space not in S.SPACES:
        raise CfplanError(f"label.space must be one of {', '.join(S.SPACES)}, got '{lc.space}'")
    if lc.optimizer not in ("hebo", "random"):
        raise CfplanError(f"label.optimizer must be hebo or random, got '{lc.optimizer}'")
    if workers < 1:
        raise CfplanError(f"--workers must be at least 1, got {workers}")
    try:
        S.check_inside(lc, default_gains(cfg.planner))
    except ValueError as exc:
        raise CfplanError(f"the default gains must lie inside the search space: {exc}") from None
    with ScenesFile(scenes) as sf:
        indices = sf.indices
        header = {
            "config": config_to_yaml(cfg),
            "scenes_fingerprint": sf.fingerprint,
            "scenes_file": Path(scenes).name,
        }
    t0 = time.perf_counter()
    pool = open_pool(backend, workers, scheduler)  # first: a bad address writes nothing
    try:
        writer = RecordWriter(out, LABELS_KIND, LABELS_SCHEMA, header)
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
            for result in pool.run(str(scenes), todo, cfg) if todo else ():
                writer.write(result.index, *result.to_h5())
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


class LocalPool:
    """A process pool over this machine's cores (spawn: each worker its own interpreter)."""

    def __init__(self, workers: int):
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))

    def run(self, scenes: str, todo: list[int], cfg: Config) -> Iterator[LabelRecord]:
        from concurrent.futures import as_completed
        from concurrent.futures.process import BrokenProcessPool

        futures = [self.pool.submit(label_one, scenes, k, cfg) for k in todo]
        try:
            for fut in as_completed(futures):
                try:
                    yield fut.result()
                except BrokenProcessPool:
                    raise CfplanError(
                        "a labelling worker died (out of memory or killed); every scene "
                        "written so far is kept: rerun the same command to resume"
                    ) from None
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class DaskPool:
    """Dask distributed: an existing scheduler (SSH, SLURM via dask-jobqueue, Kubernetes...)
    or a local cluster. One task per scene, retried if its worker dies."""

    def __init__(self, workers: int, scheduler: str | None):
        from distributed import Client, LocalCluster

        self.cluster = None
        if scheduler:
            try:
                self.client = Client(scheduler, timeout="5s")
            except (OSError, TimeoutError) as exc:
                raise CfplanError(
                    f"cannot reach the Dask scheduler at {scheduler}: {exc}"
                ) from None
        else:
            self.cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            self.client = Client(self.cluster)

    def run(self, scenes: str, todo: list[int], cfg: Config) -> Iterator[LabelRecord]:
        from distributed import as_completed

        futures = [
            self.client.submit(label_one, scenes, k, cfg, retries=2, pure=False) for k in todo
        ]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            self.client.cancel(futures)

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def open_pool(backend: str, workers: int, scheduler: str | None) -> LocalPool | DaskPool:
    if backend == "local":
        if scheduler:
            raise CfplanError("--scheduler needs --backend dask")
        return LocalPool(workers)
    if backend == "dask":
        return DaskPool(workers, scheduler)
    raise CfplanError(f"--backend must be local or dask, got '{backend}'")
