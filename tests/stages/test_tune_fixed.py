"""tune-fixed: one gain vector for a scene set, reused when asked again with the same
scenes and settings."""

import numpy as np
import pytest

from cfplan.config import replace_section
from cfplan.stages import tune_fixed
from cfplan.storage.gains import load_gains

pytestmark = pytest.mark.slow  # labels or trains (HEBO, torch): seconds each


def test_the_tuned_vector_is_written_and_reused(smoke_scenes, smoke_cfg, tmp_path):
    cfg = replace_section(smoke_cfg, "label", evals=4, batch=4)
    out = tmp_path / "fixed.yaml"
    ask = tune_fixed.TuneFixedRequest(scenes=smoke_scenes, out=out, progress=False)
    gains, reused = tune_fixed.run(ask, cfg)
    assert not reused and gains.shape == (36,)
    np.testing.assert_allclose(load_gains(str(out), cfg.planner), gains)
    again, reused = tune_fixed.run(ask, cfg)
    assert reused and np.array_equal(again, gains)
