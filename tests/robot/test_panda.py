"""The Panda's data: the planner's joint limits lie inside the datasheet's, which lie inside
the URDF's; the joint origins are rigid transforms."""

import numpy as np

from cfplan.robot import panda


def test_limits_are_nested_planner_in_datasheet_in_urdf():
    assert np.all(panda.Q_LOWER <= panda.DATASHEET_Q_LOWER)
    assert np.all(panda.DATASHEET_Q_UPPER <= panda.Q_UPPER)
    assert np.all(panda.DATASHEET_Q_LOWER < panda.PLAN_Q_LOWER)
    assert np.all(panda.PLAN_Q_UPPER < panda.DATASHEET_Q_UPPER)
    assert np.all(panda.PLAN_Q_LOWER < panda.PLAN_Q_UPPER)


def test_the_datasheet_rates_per_joint():
    assert panda.MAX_VELOCITY.shape == panda.MAX_ACCELERATION.shape == panda.MAX_JERK.shape == (7,)
    assert np.all(panda.MAX_JERK == 500 * panda.MAX_ACCELERATION)  # Franka's datasheet ratio


def test_origin_transform_is_rigid_and_puts_the_offset_last():
    T = panda.origin_transform((0.1, -0.2, 0.3), (0.4, -0.5, 0.6))
    R = T[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0) and np.allclose(T[:3, 3], (0.1, -0.2, 0.3))
    assert np.allclose(T[3], (0, 0, 0, 1))
