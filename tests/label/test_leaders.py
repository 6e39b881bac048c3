"""Who led a labelled rollout: per scene the share of steps each agent led."""

import numpy as np
import pytest

from cfplan.label.leaders import leader_shares

pytestmark = pytest.mark.slow  # needs labelled scenes (HEBO)


def test_shares_sum_to_one_per_scene(smoke_labelled):
    scenes, labels, cfg = smoke_labelled
    shares = leader_shares(scenes, labels, [0, 1], cfg)
    assert sorted(shares) == [0, 1]
    for share in shares.values():
        assert share.shape == (7,) and np.isclose(share.sum(), 1.0) and np.all(share >= 0)
