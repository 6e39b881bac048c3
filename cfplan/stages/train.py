"""train: PointNet++ from scenes and labels to a checkpoint."""

from __future__ import annotations

from pathlib import Path

from cfplan.config import Config
from cfplan.learn.train import TrainReport, last_path, train_model
from cfplan.storage.guard import MODEL, check_output


def run(
    scenes: Path,
    labels: Path,
    out: Path,
    cfg: Config,
    device: str = "auto",
    progress: bool = False,
) -> TrainReport:
    inputs = {"--scenes": scenes, "--labels": labels}
    check_output(out, MODEL, inputs)
    check_output(last_path(out), MODEL, inputs)
    shares = None
    if cfg.train.target == "leader":  # rolls the labels out again: pybullet, imported here
        from cfplan.label.leaders import leader_shares
        from cfplan.learn.dataset import training_indices

        kept = training_indices(labels, cfg.train.successful_only)
        shares = leader_shares(scenes, labels, kept, cfg, progress)
    return train_model(scenes, labels, out, cfg, device, progress, shares)
