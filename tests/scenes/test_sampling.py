"""Random draws of a scene: each scene's own generator, starts within limits, blocked lines."""

import numpy as np

from cfplan.config import load_config
from cfplan.core.geometry import BOX, make_primitive
from cfplan.robot.panda import PLAN_Q_LOWER, PLAN_Q_UPPER
from cfplan.scenes.sampling import sample_goal, sample_start_q, scene_rng, straight_line_blocked


def test_scene_k_draws_the_same_numbers_whoever_draws_it():
    a = scene_rng(7, 3).uniform(size=5)
    assert np.array_equal(a, scene_rng(7, 3).uniform(size=5))
    assert not np.array_equal(a, scene_rng(7, 4).uniform(size=5))
    assert not np.array_equal(a, scene_rng(8, 3).uniform(size=5))


def test_starts_and_goals_stay_where_the_config_puts_them():
    cfg = load_config()
    rng = np.random.default_rng(0)
    home = np.array(cfg.robot.home_q)
    for _ in range(50):
        q = sample_start_q(rng, cfg.scenes, cfg.robot.home_q, PLAN_Q_LOWER, PLAN_Q_UPPER)
        assert np.all(q >= PLAN_Q_LOWER) and np.all(q <= PLAN_Q_UPPER)
        assert np.abs(q - home).max() <= cfg.scenes.start_q_noise + 1e-12
        goal = sample_goal(rng, cfg.scenes)
        assert np.all(goal >= cfg.scenes.goal_region.lo) and np.all(
            goal <= cfg.scenes.goal_region.hi
        )


def test_a_box_across_the_straight_line_blocks_it():
    box = make_primitive(BOX, (0.5, 0.0, 0.4), (0.02, 0.2, 0.2))
    assert straight_line_blocked(np.array([0.3, 0.0, 0.4]), np.array([0.7, 0.0, 0.4]), box)
    assert not straight_line_blocked(np.array([0.3, 0.0, 0.8]), np.array([0.7, 0.0, 0.8]), box)
