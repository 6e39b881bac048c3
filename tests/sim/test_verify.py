"""Verified candidates: the cheapest safe plan wins, whatever the order of the candidates."""

import numpy as np

from cfplan.config import load_config
from cfplan.planner.gains import default_gains
from cfplan.sim.verify import verify_candidates

CFG = load_config(None)
START = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])


def test_the_safe_success_is_chosen_over_a_cheap_failure():
    voxels = np.array([[0.2, 0.45, 0.9, 0.03], [0.25, 0.45, 0.9, 0.03]])  # out of the way
    goal = np.array([0.45, 0.25, 0.4])
    good = default_gains(CFG.planner)
    lazy = good.copy()
    lazy[:7] = 0.02  # k_p: the attractor barely pulls, the goal is never reached in time
    for options in ([lazy, good], [good, lazy]):
        best, tried = verify_candidates(options, voxels, START, goal, CFG)
        assert [v.safe_success for v in tried].count(True) == 1
        assert tried[best].safe_success
        np.testing.assert_array_equal(tried[best].gains, good)


def test_without_a_safe_candidate_the_cheapest_is_returned_unsafe():
    voxels = np.zeros((0, 4))
    goal = np.array([1.5, 0.0, 0.4])  # beyond reach: nothing succeeds
    g = default_gains(CFG.planner)
    slow = g.copy()
    slow[:7] = 0.5
    best, tried = verify_candidates([g, slow], voxels, START, goal, CFG)
    assert not any(v.safe_success for v in tried)
    assert tried[best].rollout.cost.J == min(v.rollout.cost.J for v in tried)


def test_pick_first_stops_at_the_first_safe_success_in_the_given_order():
    voxels = np.array([[0.2, 0.45, 0.9, 0.03], [0.25, 0.45, 0.9, 0.03]])
    goal = np.array([0.45, 0.25, 0.4])
    good = default_gains(CFG.planner)
    lazy = good.copy()
    lazy[:7] = 0.02
    brisk = good.copy()
    brisk[:7] *= 1.5
    best, tried = verify_candidates([lazy, good, brisk], voxels, START, goal, CFG, pick="first")
    assert len(tried) == 2  # the third is never planned
    assert best == 1 and tried[best].safe_success
    _, everything = verify_candidates([lazy, good, brisk], voxels, START, goal, CFG)
    assert len(everything) == 3
    np.testing.assert_array_equal(tried[1].rollout.q, everything[1].rollout.q)


def test_an_unknown_pick_is_refused():
    import pytest

    with pytest.raises(ValueError, match="pick"):
        verify_candidates(
            [default_gains(CFG.planner)],
            np.zeros((0, 4)),
            START,
            np.array([0.4, 0.0, 0.4]),
            CFG,
            pick="best",
        )
