"""The simulator world: its Panda agrees with the numba model, obstacles come and go, and a
contact is found exactly where a box is put."""

import numpy as np

from cfplan.config import load_config
from cfplan.core.geometry import BOX, make_primitive
from cfplan.robot import kinematics as kin

HOME = np.array(load_config().robot.home_q)


def test_the_end_effector_agrees_with_the_kinematic_model(world):
    for q in (HOME, HOME + 0.3):
        world.set_q(q)
        np.testing.assert_allclose(world.ee_position(), kin.ee_position(q), atol=1e-6)


def test_a_box_on_the_hand_is_a_contact_and_gone_when_removed(world):
    ee = kin.ee_position(HOME)
    body = world.add_obstacle(make_primitive(BOX, ee, (0.05, 0.05, 0.05)))
    assert world.contact_at(HOME)
    world.remove_obstacle(body)
    assert not world.contact_at(HOME)


def test_obstacles_far_from_the_arm_are_no_contact(world):
    world.set_obstacles(make_primitive(BOX, (0.0, 0.9, 0.2), (0.05, 0.05, 0.05)))
    assert not world.contact_at(HOME) and world.arm_min_distance(0.5) > 0.1
    world.set_obstacles(make_primitive(BOX, (5.0, 5.0, 5.0), (0.01, 0.01, 0.01)))
