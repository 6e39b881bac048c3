"""Any model file as a gains source; the shipped portable model plans without torch."""

import numpy as np
import yaml

from cfplan.api import EXAMPLES, SHIPPED_MODEL
from cfplan.learn.models import load_model
from cfplan.learn.predictor import is_portable
from tests.conftest import run_python


def test_the_shipped_model_is_portable_and_proposes_positive_gains():
    assert is_portable(SHIPPED_MODEL)
    model = load_model(SHIPPED_MODEL)
    task = yaml.safe_load((EXAMPLES / "task_0.yaml").read_text())
    points = np.random.default_rng(0).uniform(-0.5, 0.8, (2500, 3))
    proposed = model.candidates(points, np.concatenate([[0.4, 0.0, 0.5], task["goal"]]), 8)
    assert len(proposed) == 8
    for gains in proposed:
        assert gains.shape == (36,) and np.all(np.isfinite(gains)) and np.all(gains > 0)


def test_loading_a_portable_model_never_imports_torch():
    run_python(
        "import sys\n"
        "from cfplan.api import SHIPPED_MODEL\n"
        "from cfplan.learn.models import load_model\n"
        "load_model(SHIPPED_MODEL)\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
