"""Greedy portfolios: the default first, then whoever rescues the most scenes left."""

import numpy as np

from cfplan.learn.portfolio import coverage_curve, greedy_portfolio


def test_the_portfolio_rescues_the_most_scenes_first_and_stops_when_none_are_left():
    safe = np.array(
        [
            [1, 1, 0, 0, 0, 0],  # the default gains
            [1, 1, 1, 0, 0, 0],  # adds one scene
            [0, 0, 1, 1, 1, 0],  # adds three: chosen second
            [0, 0, 0, 0, 0, 1],  # adds the last one
            [1, 1, 1, 1, 1, 0],  # adds three as well, but dearer
        ],
        bool,
    )
    cost = np.ones(safe.shape)
    cost[4] = 5.0
    order = greedy_portfolio(safe, cost, size=10)
    assert order == [0, 2, 3]  # then nothing is left to rescue
    np.testing.assert_allclose(coverage_curve(safe, order), [2 / 6, 5 / 6, 1.0])
    assert greedy_portfolio(safe, cost, size=2) == [0, 2]
