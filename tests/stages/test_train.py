"""train: a best and a last checkpoint that load and predict 36 positive gains."""

import numpy as np
import pytest

from cfplan.errors import CfplanError
from cfplan.learn.models import load_model
from cfplan.learn.train import last_path
from cfplan.stages import train
from cfplan.storage.scenes import ScenesFile

pytestmark = pytest.mark.slow  # labels or trains (HEBO, torch): seconds each


def test_the_checkpoints_predict_gains_for_a_scene(smoke_model, smoke_labelled):
    model, report, _ = smoke_model
    scenes, _, _ = smoke_labelled
    assert model.is_file() and last_path(model).is_file() and report.epochs_run == 2
    with ScenesFile(scenes) as sf:
        rec = sf.read(sf.indices[0])
    gains = load_model(model).predict(rec.points, np.concatenate([rec.start_ee, rec.goal]))
    assert gains.shape == (36,) and np.all(gains > 0) and np.all(np.isfinite(gains))


def test_training_onto_the_labels_file_is_refused(smoke_labelled):
    scenes, labels, cfg = smoke_labelled
    with pytest.raises(CfplanError, match="--labels"):
        train.run(train.TrainRequest(scenes=scenes, labels=labels, out=labels, device="cpu"), cfg)
