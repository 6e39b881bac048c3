"""Model checkpoints: weights, normalisation, config and schema version in one file; and the
inference API used by evaluate and plan."""

from __future__ import annotations

import contextlib
from pathlib import Path

import numpy as np
import torch

from cfplan.config import Config, config_to_yaml
from cfplan.errors import StoreError
from cfplan.learn.pointnet import PointNet2Regressor
from cfplan.learn.targets import GainNormaliser
from cfplan.storage.atomic import atomic_write
from cfplan.storage.records import code_version, stored_config

MODEL_KIND = "cfplan.model"
MODEL_SCHEMA = 1


def save_checkpoint(
    path: str | Path, model: torch.nn.Module, normaliser: GainNormaliser, cfg: Config, **extra
) -> None:
    """Write atomically (temporary file, then rename): a crash never leaves half a file."""
    path = Path(path)
    state = {
        "kind": MODEL_KIND,
        "schema_version": MODEL_SCHEMA,
        "code_version": code_version(),
        "config": config_to_yaml(cfg),
        "model": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "normaliser": normaliser.state(),
        **extra,
    }
    atomic_write(path, lambda tmp: torch.save(state, tmp))


def read_checkpoint(path: str | Path) -> dict:
    path = Path(path)
    if not path.exists():
        raise StoreError(f"checkpoint not found: {path}")
    try:
        state = torch.load(path, map_location="cpu", weights_only=False)
    except Exception as exc:  # torch raises many types for a foreign or corrupt file
        raise StoreError(
            f"{path} is not a readable cfplan checkpoint ({type(exc).__name__})"
        ) from None
    if not isinstance(state, dict) or state.get("kind") != MODEL_KIND:
        raise StoreError(f"{path} is not a cfplan model checkpoint")
    version = state.get("schema_version")
    if version != MODEL_SCHEMA:
        raise StoreError(
            f"{path} has model schema version {version}; this cfplan reads version "
            f"{MODEL_SCHEMA}: retrain with this version"
        )
    return state


class GainPredictor:
    """A trained network with its normalisation: real gains from points and a task."""

    def __init__(self, state: dict, device: str = "cpu"):
        self.config: Config = stored_config(state["config"], "the checkpoint")
        self.model = self.network(self.config)
        self.model.load_state_dict(state["model"])
        self.model.to(device).eval()
        self.device = device
        self.normaliser = GainNormaliser.from_state(state["normaliser"])
        self.centre = np.asarray(self.config.train.centre, np.float32)
        # Representative training labels (learn.targets.gain_bank); none in older checkpoints.
        self.bank = np.asarray(state.get("bank", []), float).reshape(-1, 36)

    @staticmethod
    def network(cfg: Config) -> torch.nn.Module:
        """The untrained network of this kind of checkpoint."""
        return PointNet2Regressor(cfg.train.network)

    def __call__(self, points: np.ndarray, task: np.ndarray) -> np.ndarray:
        return self.predict(points, task)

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

    def predict(self, points: np.ndarray, task: np.ndarray) -> np.ndarray:
        """points (P, 3) or (B, P, 3) base frame; task (6,) or (B, 6) = start, goal
        -> gains (36,) or (B, 36)."""
        single = np.ndim(points) == 2
        pts = np.asarray(points, np.float32).reshape(-1, np.shape(points)[-2], 3)
        tsk = np.asarray(task, np.float32).reshape(-1, 6)
        pts, tsk = centred(pts, tsk, self.centre)
        with torch.no_grad(), one_thread():
            z = (
                self.model(
                    torch.from_numpy(pts).to(self.device), torch.from_numpy(tsk).to(self.device)
                )
                .cpu()
                .numpy()
            )
        gains = self.normaliser.decode(z)
        return gains[0] if single else gains


@contextlib.contextmanager
def one_thread():
    """Run torch on one intra-op thread, then restore the count: a plan-time forward pass
    is small, and with a busy second core two threads made it 20x slower (438 ms against
    21.5 ms, scripts/bench_plan.py beside a labelling worker)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def centred(points: np.ndarray, task: np.ndarray, centre: np.ndarray):
    """Points (B, P, 3) and task (B, 6) relative to the workspace centre."""
    return points - centre, task - np.tile(centre, 2)


def load_model(path: str | Path, device: str = "cpu"):
    """The checkpoint's gains source: a GainPredictor (regression targets) or a
    learn.critic.CriticPredictor (the critic target); both predict, propose candidates and
    know their mean label."""
    state = read_checkpoint(path)
    if state.get("model_type") == "critic":
        from cfplan.learn.critic import CriticPredictor

        return CriticPredictor(state, device)
    return GainPredictor(state, device)
