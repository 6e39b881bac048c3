"""Targets: the robust label and the bank of typical labels."""

import numpy as np

from cfplan.core.labels import robust_gains
from cfplan.learn.targets import GainNormaliser, gain_bank


def test_robust_gains_is_the_log_mean_of_the_cheapest_successes():
    gains = np.array([[1.0] * 36, [4.0] * 36, [100.0] * 36, [2.0] * 36])
    cost = np.array([0.5, 0.4, 0.1, 0.9])
    success = np.array([True, True, False, True])
    np.testing.assert_allclose(robust_gains(gains, cost, success, 2), [2.0] * 36)
    assert robust_gains(gains, cost, np.zeros(4, bool), 2) is None


def test_bank_leads_with_the_densest_label_and_keeps_others_apart():
    rng = np.random.default_rng(0)
    cluster = np.exp(rng.normal(0.0, 0.05, (20, 36)))  # many similar labels near 1
    outliers = np.exp(rng.normal(0.0, 1.5, (5, 36)))
    gains = np.concatenate([outliers, cluster])
    norm = GainNormaliser.fit(gains)
    bank = gain_bank(gains, norm, size=4)
    assert len(bank) == 4
    assert np.abs(np.log(bank[0])).max() < 0.3  # from the cluster
    assert len({tuple(b) for b in bank}) == 4
    np.testing.assert_array_equal(bank, gain_bank(gains, norm, size=4))


def test_leader_weights_follow_the_agents_and_keep_r_d():
    from cfplan.learn.targets import leader_weights
    from cfplan.planner import gains as G  # noqa: N812

    shares = np.array([[0.75, 0.25, 0, 0, 0, 0, 0]])
    w = leader_weights(shares)[0]
    for name in G.GROUPS:
        np.testing.assert_array_equal(w[G.group_slice(name)], shares[0])
    assert w[G.R_D] == 1.0
