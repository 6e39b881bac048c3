"""robust_gains: the log-mean of the k cheapest successful evaluations."""

import numpy as np

from cfplan.core.labels import robust_gains


def test_the_k_cheapest_successes_are_averaged_in_log_space():
    gains = np.array([[1.0] * 36, [4.0] * 36, [16.0] * 36, [64.0] * 36])
    cost = np.array([0.1, 0.3, 0.2, 0.05])
    success = np.array([True, True, True, False])
    got = robust_gains(gains, cost, success, k=2)  # rows 0 and 2; row 3 failed
    np.testing.assert_allclose(got, np.full(36, 4.0))


def test_no_success_gives_none():
    assert robust_gains(np.ones((3, 36)), np.ones(3), np.zeros(3, bool), k=2) is None
