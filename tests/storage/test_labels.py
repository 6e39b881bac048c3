"""A labels file read back: the record as the search left it, checked on read."""

import numpy as np
import pytest

from cfplan.storage.labels import LabelsFile, label_datasets

pytestmark = pytest.mark.slow  # needs labelled scenes (HEBO)


def test_a_record_reads_back_as_written(smoke_labelled):
    _, labels, _ = smoke_labelled
    with LabelsFile(labels) as lf:
        rec = lf.read(lf.indices[0])
    datasets, attrs = label_datasets(rec)
    np.testing.assert_array_equal(datasets["gains"], rec.gains)
    assert attrs["index"] == rec.index and rec.gains.shape == (36,)
    assert np.isclose(rec.default_cost, rec.history_cost[0])  # evaluation 0: the defaults
