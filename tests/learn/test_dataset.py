"""The training split: by scene, seeded, disjoint, never empty on either side."""

import numpy as np

from cfplan.learn.dataset import split


def test_the_split_is_seeded_disjoint_and_complete():
    train, val = split(20, 0.25, seed=3)
    assert len(val) == 5 and len(train) == 15
    assert sorted(np.r_[train, val].tolist()) == list(range(20))
    again_train, again_val = split(20, 0.25, seed=3)
    assert np.array_equal(train, again_train) and np.array_equal(val, again_val)
    assert not np.array_equal(val, split(20, 0.25, seed=4)[1])


def test_two_scenes_give_one_of_each():
    train, val = split(2, 0.01, seed=0)
    assert len(train) == 1 and len(val) == 1
    assert split(1, 0.5, seed=0)[1].size == 0
