"""A scenes file read back: every record checked, the voxel radius replaced without moving
a centre, a damaged record refused."""

from dataclasses import replace

import numpy as np
import pytest

from cfplan.errors import StoreError
from cfplan.storage.scenes import ScenesFile, check_record


def test_records_hold_what_a_scene_needs(smoke_scenes):
    with ScenesFile(smoke_scenes) as sf:
        assert len(sf) == 4
        rec = sf.read(sf.indices[0])
    assert rec.start_q.shape == (7,) and rec.goal.shape == (3,) and rec.voxels.shape[1] == 4
    wider = rec.with_voxel_radius(0.05)
    np.testing.assert_array_equal(wider.voxels[:, :3], rec.voxels[:, :3])
    assert np.all(wider.voxels[:, 3] == 0.05) and not np.all(rec.voxels[:, 3] == 0.05)


@pytest.mark.parametrize(
    "damage",
    [
        lambda r: replace(r, goal=np.array([np.nan, 0.0, 0.0])),
        lambda r: replace(r, start_q=r.start_q + 10.0),
        lambda r: replace(r, voxels=r.voxels[:, :3]),
    ],
)
def test_a_damaged_record_is_refused(smoke_scenes, damage):
    with ScenesFile(smoke_scenes) as sf:
        rec = sf.read(sf.indices[0])
    check_record(rec, "scene 0")
    with pytest.raises(StoreError, match="regenerate"):
        check_record(damage(rec), "scene 0")
