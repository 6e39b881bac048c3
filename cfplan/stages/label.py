"""label: per-scene HEBO labels over whole-scene rollouts (the training targets)."""

from __future__ import annotations

from cfplan.config import Config
from cfplan.label.run import LabelRequest, LabelSummary, label_scenes
from cfplan.storage.guard import check_output
from cfplan.storage.records import LABELS_KIND


def run(request: LabelRequest, cfg: Config) -> LabelSummary:
    check_output(request.out, LABELS_KIND, {"--scenes": request.scenes})
    return label_scenes(request, cfg)
