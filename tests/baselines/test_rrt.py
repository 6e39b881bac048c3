"""RRT-Connect (OMPL) in joint space: a collision-free path between the two poses."""

import numpy as np

from cfplan.baselines.rrt import plan_rrt_connect
from cfplan.config import load_config
from cfplan.core.geometry import BOX, make_primitive
from cfplan.robot import kinematics as kin
from cfplan.sim.check import recheck_contact

HOME = np.array(load_config().robot.home_q)


def test_a_path_round_a_box_between_the_poses(world):
    a, b = HOME.copy(), HOME.copy()
    a[0], b[0] = -0.7, 0.7
    world.set_obstacles(make_primitive(BOX, kin.ee_position(HOME), (0.04, 0.04, 0.04)))
    result = plan_rrt_connect(world, a, b, time_limit=5.0, seed=1)
    assert result.solved
    np.testing.assert_allclose(result.q[0], a) and np.testing.assert_allclose(result.q[-1], b)
    contact, _, _ = recheck_contact(world, result.q)
    assert not contact
