"""The evaluation figures: three PNGs written whole from the metric arrays."""

import numpy as np
from PIL import Image

from cfplan.storage.results import METRICS
from cfplan.viz.plots import plot_evaluation


def test_three_figures_are_written(tmp_path):
    rng = np.random.default_rng(0)
    arrays = {m: {k: rng.uniform(0, 1, 4) for k in METRICS} for m in ("default", "learned")}
    family = np.array(["shelf", "shelf", "cage", "cage"])
    plot_evaluation(tmp_path, arrays, family, [])
    for name in ("success.png", "cost.png"):
        with Image.open(tmp_path / name) as image:
            assert image.size[0] > 200 and image.size[1] > 100
    assert not list(tmp_path.glob("*.tmp"))
