"""label: per-scene HEBO labels over whole-scene rollouts (the training targets)."""

from __future__ import annotations

from pathlib import Path

from cfplan.config import Config
from cfplan.label.run import LabelSummary, label_scenes
from cfplan.storage.guard import check_output
from cfplan.storage.records import LABELS_KIND


def run(
    scenes: Path,
    out: Path,
    cfg: Config,
    workers: int = 1,
    backend: str = "local",
    scheduler: str | None = None,
    progress: bool = False,
) -> LabelSummary:
    check_output(out, LABELS_KIND, {"--scenes": scenes})
    return label_scenes(scenes, out, cfg, workers, backend, scheduler, progress)
