"""tune-fixed: the best single gain vector over a set of scenes (the fixed baseline)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cfplan.config import Config
from cfplan.label.fixed import tune_fixed
from cfplan.storage.guard import GAINS_YAML, check_output


def run(
    scenes: Path, out: Path, cfg: Config, workers: int = 1, progress: bool = True
) -> tuple[np.ndarray, bool]:
    """(gains, reused): `out` is reused when it was tuned on the same scenes and settings."""
    check_output(out, GAINS_YAML, {"--scenes": scenes})
    return tune_fixed(scenes, out, cfg, workers, progress)
