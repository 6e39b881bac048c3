"""train: PointNet++ from scenes and labels to a checkpoint."""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from pathlib import Path

from cfplan.config import Config
from cfplan.errors import CfplanError
from cfplan.learn.report import TrainReport
from cfplan.learn.train import last_path, train_model
from cfplan.storage.atomic import output_lock
from cfplan.storage.guard import MODEL, check_output, file_kind
from cfplan.storage.outcomes import OUTCOMES_KIND


@dataclass(frozen=True, kw_only=True)
class TrainRequest:
    """The `train` command: the scenes, their labels (or a bank's outcomes for the choice
    target), the checkpoint it writes (out; the last epoch beside it) and the device."""

    scenes: Path
    labels: Path
    out: Path
    device: str = "auto"
    progress: bool = False


def run(request: TrainRequest, cfg: Config) -> TrainReport:
    scenes, labels, out, progress = request.scenes, request.labels, request.out, request.progress
    inputs = {"--scenes": scenes, "--labels": labels}
    check_output(out, MODEL, inputs)
    check_output(last_path(out), MODEL, inputs)
    _check_labels_kind(labels, cfg.train.target)
    shares = None
    if cfg.train.target == "leader":  # rolls the labels out again: pybullet, imported here
        from cfplan.label.leaders import leader_shares
        from cfplan.learn.dataset import training_indices

        kept = training_indices(labels, cfg.train.successful_only)
        shares = leader_shares(scenes, labels, kept, cfg, progress)
    # Under torchrun every rank runs this command on the same --out: rank 0 writes, and
    # holds the lock for all of them.
    first = int(os.environ.get("RANK", "0")) == 0
    with output_lock(out) if first else contextlib.nullcontext():
        return train_model(scenes, labels, out, cfg, request.device, progress, shares)


def _check_labels_kind(labels: Path, target: str) -> None:
    """The choice target learns from a bank's outcomes, every other from labels."""
    if not Path(labels).is_file():
        return  # the readers say what is missing
    outcomes = file_kind(Path(labels)) == OUTCOMES_KIND
    if target == "choice" and not outcomes:
        raise CfplanError(
            f"train.target=choice learns from a bank's outcomes: --labels {labels} is not an "
            "outcomes file (make one with cfplan label-bank)"
        )
    if target != "choice" and outcomes:
        raise CfplanError(
            f"--labels {labels} is an outcomes file (cfplan label-bank): it trains "
            f"train.target=choice, not {target}"
        )
