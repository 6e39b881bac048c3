"""The dense re-check: a box between two waypoints is caught, the dense path keeps the end
effector within the step, and the arm's clearance to the truth is measured along the path."""

import numpy as np

from cfplan.config import load_config
from cfplan.core.geometry import BOX, make_primitive
from cfplan.robot import kinematics as kin
from cfplan.sim.check import RECHECK_STEP, arm_clearance_along, recheck_contact

HOME = np.array(load_config().robot.home_q)


def test_a_box_crossed_between_two_waypoints_is_a_contact(world):
    a, b = HOME.copy(), HOME.copy()
    a[0], b[0] = -0.6, 0.6  # the arm sweeps round joint 1
    middle = kin.ee_position(HOME)
    world.set_obstacles(make_primitive(BOX, middle, (0.03, 0.03, 0.03)))
    assert not world.contact_at(a) and not world.contact_at(b)
    contact, dense_q, dense_ee = recheck_contact(world, np.array([a, b]))
    assert contact and len(dense_q) > 10
    assert np.linalg.norm(np.diff(dense_ee, axis=0), axis=1).max() <= RECHECK_STEP * 1.5
    assert arm_clearance_along(world, dense_q) < 0


def test_a_clear_path_is_no_contact_and_keeps_its_distance(world):
    world.set_obstacles(make_primitive(BOX, (0.0, -0.8, 0.2), (0.05, 0.05, 0.05)))
    path = np.array([HOME, HOME + 0.1])
    contact, _, _ = recheck_contact(world, path)
    assert not contact and arm_clearance_along(world, path) > 0.2
