"""An outcomes file (label-bank): what is written is read back per scene and bank vector,
and it refuses the scenes of another file."""

import numpy as np
import pytest

from cfplan.config import config_to_yaml, load_config, sections_yaml
from cfplan.errors import StoreError
from cfplan.storage.outcomes import OUTCOME_SECTIONS, OUTCOMES_KIND, OUTCOMES_SCHEMA, OutcomesFile
from cfplan.storage.records import RecordWriter


def test_outcomes_round_trip_and_name_their_scenes(tmp_path):
    cfg = load_config()
    bank = np.random.default_rng(0).uniform(0.1, 5.0, (3, 36))
    header = {
        "outcome_config": sections_yaml(cfg, OUTCOME_SECTIONS),
        "scenes_fingerprint": "abc",
        "scenes_file": "scenes.h5",
        "bank": bank,
    }
    path = tmp_path / "bank.h5"
    writer = RecordWriter(
        path, OUTCOMES_KIND, OUTCOMES_SCHEMA, header, stored={"config": config_to_yaml(cfg)}
    )
    success = {4: np.array([True, False, True]), 9: np.array([False, False, True])}
    for index, ok in success.items():
        writer.write(index, {"success": ok, "cost": np.arange(3.0) + index}, {"index": index})
    writer.close()
    with OutcomesFile(path) as f:
        got = f.read_all()
        f.check_scenes("abc", "scenes.h5")
        with pytest.raises(StoreError):
            f.check_scenes("another", "other.h5")
    assert got.indices.tolist() == [4, 9]
    np.testing.assert_array_equal(got.success, np.array([success[4], success[9]]))
    np.testing.assert_array_equal(got.cost[1], [9.0, 10.0, 11.0])
    np.testing.assert_allclose(got.bank, bank)
