"""Scenes + labels -> arrays for training: points (S, 2500, 3), task (S, 6), gains (S, 36)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfplan.core.labels import robust_gains
from cfplan.errors import CfplanError
from cfplan.learn.targets import leader_weights
from cfplan.storage.labels import LabelsFile
from cfplan.storage.scenes import ScenesFile


@dataclass(frozen=True)
class GainDataset:
    """Scene indices (S,), base-frame points (S, P, 3), task (S, 6) = start_ee, goal,
    gains (S, 36) labels, weights (S, 36) of each gain in the loss (ones but for the leader
    target)."""

    indices: np.ndarray
    points: np.ndarray
    task: np.ndarray
    gains: np.ndarray
    weights: np.ndarray

    def __len__(self) -> int:
        return len(self.indices)

    def subset(self, rows: np.ndarray) -> GainDataset:
        return GainDataset(
            self.indices[rows],
            self.points[rows],
            self.task[rows],
            self.gains[rows],
            self.weights[rows],
        )


def load_dataset(
    scenes: str | Path,
    labels: str | Path,
    successful_only: bool = True,
    target: str = "argmin",
    robust_k: int = 5,
    shares: dict[int, np.ndarray] | None = None,
) -> GainDataset:
    """Pair each labelled scene with its target; refuse labels made from other scenes.
    target: argmin (the label's best gains), robust (core.labels.robust_gains of its
    search history: the log-mean of the robust_k cheapest successes) or leader (the argmin,
    each agent's gains weighted by its leader share: shares, scene index -> (7,), from
    label.leaders)."""
    if target == "leader" and shares is None:
        raise ValueError("the leader target needs the labelled rollouts' leader shares")
    with ScenesFile(scenes) as sf, LabelsFile(labels) as lf:
        lf.check_scenes(sf.fingerprint, scenes)
        rows = []
        for k in lf.indices:
            lab = lf.read(k)
            if successful_only and not lab.success:
                continue
            gains = lab.gains
            if target == "robust":
                centre = robust_gains(
                    lab.history_gains, lab.history_cost, lab.history_success, robust_k
                )
                gains = lab.gains if centre is None else centre
            rec = sf.read(k)
            weights = leader_weights(shares[k][None])[0] if target == "leader" else np.ones(36)
            task = np.concatenate([rec.start_ee, rec.goal])
            rows.append((k, rec.points, task, gains, weights))
    if not rows:
        what = "successful labels" if successful_only else "labels"
        raise CfplanError(f"{labels} holds no {what} to train on")
    idx, pts, task, gains, weights = zip(*rows, strict=True)
    return GainDataset(
        np.array(idx),
        np.stack(pts).astype(np.float32),
        np.stack(task).astype(np.float32),
        np.stack(gains),
        np.stack(weights).astype(np.float32),
    )


def training_indices(labels: str | Path, successful_only: bool = True) -> list[int]:
    """The scene indices load_dataset keeps: every labelled one, or the successful ones."""
    with LabelsFile(labels) as lf:
        return [k for k in lf.indices if not successful_only or lf.read(k).success]


def split(n: int, val_fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Train and validation row indices, by scene, seeded (at least one of each if n >= 2)."""
    order = np.random.default_rng(seed).permutation(n)
    n_val = min(max(1, int(round(n * val_fraction))), n - 1) if n >= 2 else 0
    return np.sort(order[n_val:]), np.sort(order[:n_val])


def augment(
    points: np.ndarray, task: np.ndarray, rng: np.random.Generator, rotate: bool, jitter: float
) -> tuple[np.ndarray, np.ndarray]:
    """Random rotation about the base z axis (scene and task together; the Panda's first
    joint makes such a scene equivalent) and Gaussian point jitter. (B, P, 3), (B, 6)."""
    B = points.shape[0]
    if rotate:
        angle = rng.uniform(-np.pi, np.pi, B)
        c, s = np.cos(angle), np.sin(angle)
        R = np.zeros((B, 3, 3), np.float32)
        R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1
        points = np.einsum("bij,bpj->bpi", R, points)
        t = task.reshape(B, 2, 3)
        task = np.einsum("bij,bpj->bpi", R, t).reshape(B, 6)
    if jitter > 0:
        points = points + rng.normal(0, jitter, points.shape).astype(np.float32)
    return points.astype(np.float32), task.astype(np.float32)
