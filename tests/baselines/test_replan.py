"""The monitor-and-replan baseline: RRT-Connect on the living map, followed through the same
limiter and check as the reactive planner, re-planned when its way is blocked."""

import numpy as np
import pytest

from cfplan.baselines.replan import PATH_STEP, ReplanningRRT, _resampled
from cfplan.config import load_config, replace_section
from cfplan.core.geometry import BOX, make_primitive
from cfplan.robot.kinematics import ee_position
from tests.conftest import drive_loop

CFG = load_config(None, ["camera.width=320", "camera.height=240"])
HOME = np.array(CFG.robot.home_q)
GOAL = np.array([0.45, 0.35, 0.35])


def run(world, ticks: int, on_tick=None, cfg=CFG):
    """(the loop, its statuses, whether a command touched the true scene, the last q)."""
    loop = ReplanningRRT(cfg, iterations=6_000)
    loop.reset(GOAL, HOME)
    commands, touched = drive_loop(world, loop, CFG, ticks, on_tick)
    return loop, [c.status for c in commands], touched, commands[-1].q


@pytest.mark.parametrize("mover_margin", [0.0, 0.05])
def test_it_reaches_the_goal_round_a_box_it_sees_planning_once(world, mover_margin):
    """Round one static box it plans once, or a few times where the box's faces it had not
    seen block the path (each query in its own seeded process: the same count on any
    machine, whatever the process planned before). With perception.mover_margin
    the box is no mover: it re-planned 13 times when its corner's flickering cell and the
    cells rays carried past the arm saw free counted as one."""
    world.set_obstacles(make_primitive(BOX, (0.55, 0.05, 0.30), (0.05, 0.12, 0.08)))
    cfg = replace_section(CFG, "perception", mover_margin=mover_margin)
    loop, statuses, touched, q = run(world, 80, cfg=cfg)
    assert statuses[-1] == "reached" and not touched
    assert np.linalg.norm(ee_position(q) - GOAL) <= CFG.rollout.stop_distance + 1e-9
    assert loop.replans <= 2


def test_a_box_dropped_onto_its_way_makes_it_plan_again_and_is_not_touched(world):
    world.set_obstacles(make_primitive(BOX, (3.0, 3.0, 3.0), (0.01, 0.01, 0.01)))

    def drop(k):  # after two frames a box lands on the way to the goal, 15 cm ahead
        if k == 2:
            ahead = ee_position(HOME) + 0.7 * (GOAL - ee_position(HOME))
            world.set_obstacles(make_primitive(BOX, ahead, (0.05, 0.05, 0.05)))

    loop, statuses, touched, _ = run(world, 60, drop)
    assert not touched and loop.replans >= 2


def test_the_followed_path_keeps_the_corners_and_the_step():
    q = np.array([[0.0] * 7, [0.1] + [0.0] * 6, [0.1, 0.05] + [0.0] * 5])
    path = _resampled(q, PATH_STEP)
    np.testing.assert_allclose(path[0], q[0]) and np.testing.assert_allclose(path[-1], q[-1])
    assert np.any(np.all(np.isclose(path, q[1]), axis=1))  # the corner is a sample
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).max() <= PATH_STEP + 1e-12
