"""tune-fixed: the best single gain vector for a whole set of scenes (HEBO on mean J), the
strongest baseline a learned predictor has to beat."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

from cfplan.config import Config
from cfplan.errors import CfplanError
from cfplan.label.loop import optimise
from cfplan.label.pool import LocalPool
from cfplan.planner.gains import default_gains
from cfplan.storage.atomic import atomic_write
from cfplan.storage.gains import load_gains, load_gains_meta, save_gains_yaml
from cfplan.storage.scenes import ScenesFile


def cache_path(out: Path) -> Path:
    """Where tune-fixed keeps the evaluations of an unfinished run of `out`."""
    return out.with_name(out.name + ".partial.npz")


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


class EvaluationCache:
    """Finished batches of a tuning run, kept on disk so that a killed run resumes: the
    search is deterministic, so a rerun proposes the same candidates and finds their
    results here instead of rolling them out again."""

    def __init__(self, path: Path, key: str):
        self.path, self.key = path, key
        self.results: dict[bytes, tuple[float, bool]] = {}
        if path.exists():
            try:
                with np.load(path) as data:
                    if str(data["key"]) == key:
                        for x, c, ok in zip(data["gains"], data["cost"], data["ok"], strict=True):
                            self.results[x.tobytes()] = (float(c), bool(ok))
            except (OSError, ValueError, KeyError):
                self.results = {}  # unreadable leftovers: start over

    def lookup(self, candidates: list[np.ndarray]) -> list[tuple[float, bool]] | None:
        found = [self.results.get(np.asarray(p, float).tobytes()) for p in candidates]
        return None if any(r is None for r in found) else found

    def add(self, candidates: list[np.ndarray], results: list[tuple[float, bool]]) -> None:
        for p, r in zip(candidates, results, strict=True):
            self.results[np.asarray(p, float).tobytes()] = r
        gains = np.array([np.frombuffer(b) for b in self.results])
        cost = np.array([c for c, _ in self.results.values()])
        ok = np.array([s for _, s in self.results.values()])
        # atomic: a kill leaves the old or the new cache
        atomic_write(
            self.path, lambda tmp: _savez(tmp, key=self.key, gains=gains, cost=cost, ok=ok)
        )

    def remove(self) -> None:
        self.path.unlink(missing_ok=True)


def _savez(path: Path, **arrays) -> None:
    with open(path, "wb") as f:  # a file object: np.savez would append .npz to a name
        np.savez(f, **arrays)


def scenes_of_family(sf: ScenesFile, family: str | None) -> list[int]:
    """The scene indices of one family (all, for None)."""
    if family is None:
        return list(sf.indices)
    return [k for k in sf.indices if sf.read(k).family == family]


def tune_fixed(
    scenes: str | Path,
    out: str | Path,
    cfg: Config,
    workers: int = 1,
    progress: bool = True,
    family: str | None = None,
    max_scenes: int | None = None,
) -> tuple[np.ndarray, bool]:
    """Tune (or reuse, if `out` was tuned on the same scenes and settings) one 36-vector.
    A candidate's cost is its mean J over the scenes (those of `family` only, if given;
    the first max_scenes of them, if given); a killed run resumes from OUT.partial.npz.
    Returns (gains, reused)."""
    out = Path(out)
    with ScenesFile(scenes) as sf:
        sf.require_voxel_radius(cfg, "tuned gains")
        key = f"{sf.fingerprint}-{cfg.label.evals}-{cfg.label.batch}-{cfg.label.space}"
        key += f"-{cfg.label.seed}-{cfg.label.optimizer}-{cfg.label.fit_cap}"
        key += f"-{family}-{max_scenes}"
        indices = scenes_of_family(sf, family)[:max_scenes]
    if not indices:
        raise CfplanError(f"{scenes} holds no scenes of family '{family}'")
    if out.exists():
        meta = load_gains_meta(out)
        if meta.get("key") == key:
            return load_gains(str(out), cfg.planner), True
    cache = EvaluationCache(cache_path(out), key)
    bar = tqdm(total=cfg.label.evals, desc="tuning", unit="eval", disable=not progress, leave=False)
    with bar, LocalPool(workers) as pool:

        def evaluate_batch(candidates: list[np.ndarray]) -> list[tuple[float, bool]]:
            results = cache.lookup(candidates)
            if results is None:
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
                results = [
                    (float(costs[:, i].mean()), bool(ok[:, i].mean() >= 0.5))
                    for i in range(len(candidates))
                ]
                cache.add(candidates, results)
            bar.update(len(candidates))
            return results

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
        f"{len(indices)} {family + ' ' if family else ''}scenes of {Path(scenes).name}",
        meta={"key": key},
    )
    cache.remove()
    return result.gains, False
