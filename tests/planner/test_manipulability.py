"""The manipulability force: the numba kernel against the numpy form on PyBullet Jacobians,
and what it does to the arm near a singularity."""

from __future__ import annotations

import numpy as np

from cfplan.config import load_config, replace_section
from cfplan.planner.manipulability import (
    joint_step_along,
    manipulability_direction,
    smallest_singular,
)
from cfplan.robot import kinematics as kin
from cfplan.sim.rollout import ARM, MANIP_PROBE, Controller

CFG = load_config()
Q_READY = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])


def test_manipulability_force_raises_the_smallest_singular_value(world):
    q = np.array([0.0, 0.5, 0.0, -0.07, 0.0, 0.0, 0.0])  # arm stretched: near singular
    sigma0 = smallest_singular(world.jacobian(q))[0]
    direction = kin.manipulability_force(q, CFG.planner.manip_sigma, MANIP_PROBE, ARM)
    assert np.linalg.norm(direction) > 0.3  # active this close to the singularity
    controller = Controller(None, replace_section(CFG, "rollout", null_space_gain=0.0).rollout)
    ee = kin.ee_position(q)
    for sign, rises in ((1.0, True), (-1.0, False)):
        target = ee + sign * 0.02 * direction / np.linalg.norm(direction)
        sigma = smallest_singular(world.jacobian(controller.step(q, target, q)))[0]
        assert (sigma > sigma0) == rises


def test_manipulability_force_equals_the_numpy_form_on_pybullet_jacobians(world):
    rng = np.random.default_rng(3)
    threshold = CFG.planner.manip_sigma
    for _ in range(30):
        q = rng.uniform(-1.0, 1.0, 7) * np.array([2.5, 0.1, 2.5, 0.1, 2.5, 0.1, 2.5])
        q[3] -= 0.1  # near the stretched, singular pose and round it
        J = world.jacobian(q)
        dq = joint_step_along(J, smallest_singular(J)[1], MANIP_PROBE)
        plus = smallest_singular(world.jacobian(q + dq))[0]
        minus = smallest_singular(world.jacobian(q - dq))[0]
        expected = manipulability_direction(J, plus, minus, threshold)
        got = kin.manipulability_force(q, threshold, MANIP_PROBE, ARM)
        np.testing.assert_allclose(got, expected, atol=1e-5)


def test_manipulability_force_is_off_far_from_singularities():
    assert np.all(kin.manipulability_force(Q_READY, 0.05, MANIP_PROBE, ARM) == 0.0)
