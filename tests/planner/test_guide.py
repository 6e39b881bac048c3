"""The guide's follower: progress that never goes back, a sub-goal beyond the approach
distance, the real goal on the last stretch."""

import numpy as np
import pytest

from cfplan.planner.guide import LEAD_BEYOND_APPROACH, Guide, densified


def l_shaped_guide():
    """1 cm steps along x to (0.5, 0, 0), then along y to (0.5, 0.5, 0)."""
    leg = np.linspace(0.0, 0.5, 51)
    first = np.column_stack([leg, 0 * leg, 0 * leg])
    points = np.vstack([first, np.column_stack([0 * leg + 0.5, leg, 0 * leg])[1:]])
    q = np.zeros((len(points), 7))
    q[:, 0] = np.arange(len(points))  # a pose per point, told apart by joint 1
    return Guide(q, points)


def test_the_sub_goal_leads_by_the_approach_distance_and_then_is_the_goal():
    guide = l_shaped_guide()
    assert guide.length == pytest.approx(1.0)
    goal = np.array([0.5, 0.5, 0.0])
    follower = guide.follower(goal, approach_distance=0.3)
    sub, posture, to_go = follower.step(np.array([0.0, 0.02, 0.0]))
    assert np.allclose(sub, [0.35, 0.0, 0.0])  # 0.3 + LEAD_BEYOND_APPROACH along the guide
    assert LEAD_BEYOND_APPROACH == pytest.approx(0.05)
    assert posture[0] == 35 and to_go == pytest.approx(1.02)
    sub, posture, _ = follower.step(np.array([0.25, 0.01, 0.0]))  # round the corner
    assert np.allclose(sub, [0.5, 0.1, 0.0]) and posture[0] == 60
    for y in (0.1, 0.3, 0.5):
        follower.step(np.array([0.5, y, 0.0]))
    sub, posture, to_go = follower.step(np.array([0.5, 0.45, 0.0]))  # the last stretch
    assert np.array_equal(sub, goal) and posture[0] == len(guide.q) - 1
    assert to_go == pytest.approx(0.05)


def test_progress_never_goes_back_and_looks_only_a_little_ahead():
    follower = l_shaped_guide().follower(np.array([0.5, 0.5, 0.0]), approach_distance=0.1)
    follower.step(np.array([0.3, 0.0, 0.0]))
    assert follower.index == 30
    follower.step(np.array([0.0, 0.0, 0.0]))  # back at the start: progress stays
    assert follower.index == 30
    follower.step(np.array([0.5, 0.5, 0.0]))  # far ahead: found only within SEARCH_AHEAD
    assert 55 <= follower.index <= 60


def test_densified_paths_keep_every_joint_step_small_and_the_ends():
    q = np.array([np.zeros(7), np.full(7, 0.1), np.array([0.1] * 6 + [1.0])])
    dense = densified(q, 0.02)
    assert np.array_equal(dense[0], q[0]) and np.allclose(dense[-1], q[-1])
    assert np.abs(np.diff(dense, axis=0)).max() <= 0.02 + 1e-12
    assert any(np.allclose(row, q[1]) for row in dense)  # the corner is kept


def test_a_guide_needs_two_poses_with_a_point_each():
    with pytest.raises(ValueError):
        Guide(np.zeros((1, 7)), np.zeros((1, 3)))
    with pytest.raises(ValueError):
        Guide(np.zeros((3, 7)), np.zeros((2, 3)))
