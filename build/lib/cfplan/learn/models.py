"""Any model file as a gains source: a portable export (numpy only) or a torch checkpoint.

torch is imported only for a checkpoint, so planning with a portable model never needs it.
"""

from __future__ import annotations

from pathlib import Path

from cfplan.learn.portable import read_portable
from cfplan.learn.predictor import Predictor, is_portable


def load_model(path: str | Path, device: str = "cpu") -> Predictor:
    """The model file's gains source: a portable export (numpy, no torch) or a torch
    checkpoint (a regressor's GainPredictor or the critic's CriticPredictor)."""
    path = Path(path)
    if path.is_file() and is_portable(path):
        return read_portable(path)
    return load_checkpoint(path, device)


def load_checkpoint(path: str | Path, device: str = "cpu") -> Predictor:
    """The torch checkpoint's gains source: a GainPredictor (regression targets) or a
    learn.critic.CriticPredictor (the critic target); learn.predictor.load_model reads
    portable exports too."""
    from cfplan.learn.checkpoint import GainPredictor, read_checkpoint  # torch: only here
    from cfplan.learn.critic import CriticPredictor

    state = read_checkpoint(path)
    if state.get("model_type") == "critic":
        return CriticPredictor(state, device)
    return GainPredictor(state, device)
