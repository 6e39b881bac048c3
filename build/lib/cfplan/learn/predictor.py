"""Gain predictors behind one interface, and the loader of both model files, without torch:
a torch checkpoint (.pt, what `cfplan train` writes; torch is imported to read it) or its
portable export (.npz, learn.portable: numpy and numba only, what `plan --depth` ships with).

A predictor gives real gains (36,) from points (P, 3) base frame and a task (6,) = start,
goal; proposes candidates to verify; knows its training labels' mean (mean_label) and a
bank of representative labels."""

from __future__ import annotations

import zipfile
from pathlib import Path

import numpy as np

from cfplan.config import Config
from cfplan.learn.targets import GainNormaliser

COST_WEIGHT = 0.1  # critic choice score = P(success) - COST_WEIGHT * standardised log J
PORTABLE_META = "meta.npy"  # the member of a portable model's .npz that names its kind


class Predictor:
    """What both model files share. Subclasses give `outputs`: the network's normalised
    log-gains (B, 36) for centred points (B, P, 3) and tasks (B, 6)."""

    def __init__(self, config: Config, normaliser: GainNormaliser, bank: np.ndarray):
        self.config = config
        self.normaliser = normaliser
        self.centre = np.asarray(config.train.centre, np.float32)
        # Representative training labels (learn.targets.gain_bank); none in older models.
        self.bank = np.asarray(bank, float).reshape(-1, 36)

    def outputs(self, points: np.ndarray, task: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def __call__(self, points: np.ndarray, task: np.ndarray) -> np.ndarray:
        return self.predict(points, task)

    def predict(self, points: np.ndarray, task: np.ndarray) -> np.ndarray:
        """points (P, 3) or (B, P, 3) base frame; task (6,) or (B, 6) = start, goal
        -> gains (36,) or (B, 36)."""
        single = np.ndim(points) == 2
        pts = np.asarray(points, np.float32).reshape(-1, np.shape(points)[-2], 3)
        tsk = np.asarray(task, np.float32).reshape(-1, 6)
        gains = self.normaliser.decode(self.outputs(*centred(pts, tsk, self.centre)))
        return gains[0] if single else gains

    def candidates(self, points: np.ndarray, task: np.ndarray, k: int) -> list[np.ndarray]:
        """Up to k gain vectors (36,) to verify: the prediction, then the bank's most
        typical labels, then the mean label if the bank runs short."""
        out = [self.predict(points, task), *self.bank[: max(k - 1, 0)]]
        if len(out) < k:
            out.append(self.mean_label())
        return out[:k]

    def mean_label(self) -> np.ndarray:
        """The mean training label (36,): the centre of the normalised (log) space, i.e. the
        geometric mean of the labels."""
        return self.normaliser.decode(np.zeros((1, len(self.normaliser.mean))))[0]


class CriticChoice:
    """A critic as a gains source, mixed into a Predictor: predict() is the best-scored
    vector of the pool, candidates() the k best-scored. Subclasses give `critic_outputs`:
    (N, 2) success logit and standardised log J for centred points (1, P, 3), task (1, 6)
    and normalised log-gains (1, N, 36)."""

    pool: np.ndarray
    normaliser: GainNormaliser
    centre: np.ndarray

    def critic_outputs(self, points: np.ndarray, task: np.ndarray, z: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def scores(self, points: np.ndarray, task: np.ndarray, gains: np.ndarray) -> np.ndarray:
        """points (P, 3), task (6,), gains (N, 36) -> (N,) choice scores (higher: better)."""
        pts, tsk = centred(
            np.asarray(points, np.float32)[None], np.asarray(task, np.float32)[None], self.centre
        )
        z = self.normaliser.encode(np.asarray(gains, float))[None].astype(np.float32)
        return choice_score(np.asarray(self.critic_outputs(pts, tsk, z), float))

    def candidates(self, points: np.ndarray, task: np.ndarray, k: int) -> list[np.ndarray]:
        """The k best-scored vectors of the pool, best first."""
        order = np.argsort(-self.scores(points, task, self.pool), kind="stable")
        return [self.pool[i].copy() for i in order[:k]]

    def predict(self, points: np.ndarray, task: np.ndarray) -> np.ndarray:
        """points (P, 3) or (B, P, 3), task (6,) or (B, 6) -> gains (36,) or (B, 36)."""
        if np.ndim(points) == 3:
            return np.stack([self.predict(p, t) for p, t in zip(points, task, strict=True)])
        return self.candidates(points, task, 1)[0]


def choice_score(out: np.ndarray) -> np.ndarray:
    """(..., 2) critic outputs -> (...,) the choice score: success first, then cost."""
    return 1.0 / (1.0 + np.exp(-out[..., 0])) - COST_WEIGHT * out[..., 1]


def centred(points: np.ndarray, task: np.ndarray, centre: np.ndarray):
    """Points (B, P, 3) and task (B, 6) relative to the workspace centre."""
    return points - centre, task - np.tile(centre, 2)


def is_portable(path: str | Path) -> bool:
    """Whether path is a portable model (.npz written by learn.checkpoint.export_portable)."""
    return zipfile.is_zipfile(path) and PORTABLE_META in zipfile.ZipFile(path).namelist()


