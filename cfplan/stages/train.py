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
    return train_model(scenes, labels, out, cfg, device, progress)
