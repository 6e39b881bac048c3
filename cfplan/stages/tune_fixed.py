"""tune-fixed: the best single gain vector over a set of scenes (the fixed baseline)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfplan.config import FAMILIES, Config
from cfplan.errors import CfplanError
from cfplan.label.fixed import cache_path, tune_fixed
from cfplan.storage.atomic import output_lock
from cfplan.storage.guard import GAINS_YAML, check_output


@dataclass(frozen=True, kw_only=True)
class TuneFixedRequest:
    """The `tune-fixed` command: the training scenes, the gains YAML it writes (out), the
    workers, a family to tune on alone and at most max_scenes of its scenes."""

    scenes: Path
    out: Path
    workers: int = 1
    progress: bool = True
    family: str | None = None
    max_scenes: int | None = None


def run(request: TuneFixedRequest, cfg: Config) -> tuple[np.ndarray, bool]:
    """(gains, reused): `out` is reused when it was tuned on the same scenes and settings.
    family: tune on that family's scenes only (the class-level baseline); max_scenes: on
    the first that many of them."""
    r = request
    scenes, out, family, max_scenes = r.scenes, r.out, r.family, r.max_scenes
    if family is not None and family not in FAMILIES:
        raise CfplanError(f"--family must be one of {', '.join(FAMILIES)}, got '{family}'")
    if max_scenes is not None and max_scenes < 1:
        raise CfplanError(f"--max-scenes must be at least 1, got {max_scenes}")
    check_output(out, GAINS_YAML, {"--scenes": scenes}, [cache_path(Path(out)).name])
    with output_lock(out):
        return tune_fixed(scenes, out, cfg, r.workers, r.progress, family, max_scenes)
