"""export-model: the portable model predicts what the checkpoint predicts, without torch."""

import numpy as np
import pytest

from cfplan.errors import CfplanError
from cfplan.learn.models import load_model
from cfplan.learn.predictor import is_portable
from cfplan.stages import export_model

pytestmark = pytest.mark.slow  # labels or trains (HEBO, torch): seconds each


def test_the_export_agrees_with_the_checkpoint(smoke_model, tmp_path):
    model, _, _ = smoke_model
    out = tmp_path / "model.npz"
    gap = export_model.run(model, out)
    assert gap <= export_model.AGREEMENT and is_portable(out)
    points = np.random.default_rng(1).uniform(-0.5, 0.8, (500, 3))
    task = np.array([0.4, 0.0, 0.5, 0.5, 0.2, 0.3])
    a, b = load_model(model).predict(points, task), load_model(out).predict(points, task)
    np.testing.assert_allclose(np.log(a), np.log(b), atol=1e-4)


def test_exporting_onto_the_checkpoint_is_refused(smoke_model):
    model, _, _ = smoke_model
    before = model.read_bytes()
    with pytest.raises(CfplanError):
        export_model.run(model, model)
    assert model.read_bytes() == before
