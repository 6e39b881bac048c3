"""The trajectory cost J: its terms, the contact penalty, success."""

import numpy as np

from cfplan.core.cost import trajectory_cost

W = (1.0, 2.0, 3.0, 4.0)


def test_terms_of_a_straight_path():
    path = np.linspace([0.0, 0.0, 0.0], [0.3, 0.0, 0.4], 11)
    cost = trajectory_cost(
        path, np.full(11, 0.1), np.array([0.3, 0.0, 0.4]), False, W, 100.0, 0.01, 0.5
    )
    assert np.isclose(cost.path_length, 0.5) and np.isclose(cost.clearance, 10.0)
    assert np.isclose(cost.smoothness, 0.0, atol=1e-20) and cost.goal_distance < 1e-12
    assert np.isclose(cost.J, 1.0 * 10.0 + 2.0 * 0.5) and cost.success


def test_contact_costs_the_penalty_and_is_never_a_success():
    path = np.linspace([0.0, 0.0, 0.0], [0.1, 0.0, 0.0], 5)
    free = trajectory_cost(path, np.full(5, 0.2), path[-1], False, W, 100.0, 0.01, 0.5)
    hit = trajectory_cost(path, np.full(5, 0.2), path[-1], True, W, 100.0, 0.01, 0.5)
    assert np.isclose(hit.J - free.J, 100.0) and free.success and not hit.success


def test_clearance_is_clipped_to_floor_and_cap():
    path = np.zeros((3, 3))
    low = trajectory_cost(path, np.zeros(3), path[-1], False, W, 0.0, 0.01, 0.5)
    high = trajectory_cost(path, np.full(3, 9.0), path[-1], False, W, 0.0, 0.01, 0.5)
    assert np.isclose(low.clearance, 1e3) and np.isclose(high.clearance, 2.0)
