"""export-model: a torch checkpoint to a portable model (.npz) that plans without torch."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cfplan.errors import CfplanError
from cfplan.storage.guard import PORTABLE_MODEL, check_output

AGREEMENT = 1e-4  # largest |log-gain| difference allowed between the two forward passes


def run(model: Path, out: Path) -> float:
    """Export `model` to `out` and return the largest |difference| of the log-gains the two
    predict on a check cloud; CfplanError (nothing written) if they disagree."""
    check_output(out, PORTABLE_MODEL, {"--model": model})
    from cfplan.learn.checkpoint import export_portable
    from cfplan.learn.models import load_checkpoint
    from cfplan.learn.portable import read_portable
    from cfplan.storage.atomic import atomic_target

    source = load_checkpoint(model)
    with atomic_target(out) as tmp:  # renamed onto out only once it agrees
        export_portable(source, tmp, source=str(model))
        gap = agreement(source, read_portable(tmp))
        if gap > AGREEMENT:
            raise CfplanError(
                f"the export of {model} predicts log-gains {gap:.2g} away from the checkpoint "
                f"(allowed {AGREEMENT:g}); it is not written"
            )
    return gap


def agreement(a, b, clouds: int = 3, seed: int = 0) -> float:
    """Largest |log-gain| difference of predictors a and b over random clouds (2,500 points
    in the workspace box around the training centre) and tasks."""
    rng = np.random.default_rng(seed)
    centre = np.asarray(a.config.train.centre, float)
    gap = 0.0
    for _ in range(clouds):
        points = centre + rng.uniform(-0.5, 0.5, (2500, 3))
        task = np.tile(centre, 2) + rng.uniform(-0.4, 0.4, 6)
        diff = np.log(a.predict(points, task)) - np.log(b.predict(points, task))
        gap = max(gap, float(np.abs(diff).max()))
    return gap
