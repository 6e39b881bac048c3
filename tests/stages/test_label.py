"""label: one record per scene, its best the cheapest success of the history it keeps."""

import numpy as np
import pytest

from cfplan.errors import CfplanError
from cfplan.label.run import LabelRequest
from cfplan.stages import label
from cfplan.storage.labels import LabelsFile
from cfplan.storage.scenes import ScenesFile

pytestmark = pytest.mark.slow  # labels or trains (HEBO, torch): seconds each


def test_every_scene_gets_its_label_with_the_whole_search(smoke_labelled):
    scenes, labels, cfg = smoke_labelled
    with ScenesFile(scenes) as sf, LabelsFile(labels) as lf:
        assert sorted(lf.indices) == sorted(sf.indices)
        for k in lf.indices:
            rec = lf.read(k)
            assert rec.history_gains.shape == (cfg.label.evals, 36)
            ok = rec.history_success
            pool = np.flatnonzero(ok) if ok.any() else np.arange(len(ok))
            assert np.isclose(rec.cost, rec.history_cost[pool].min())
            assert rec.success == bool(ok.any())


def test_labelling_onto_the_scenes_file_is_refused(smoke_labelled):
    scenes, _, cfg = smoke_labelled
    with pytest.raises(CfplanError, match="--scenes"):
        label.run(LabelRequest(scenes=scenes, out=scenes), cfg)
