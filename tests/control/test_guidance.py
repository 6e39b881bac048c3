"""The closed loop's guide: asked for where the arm stalls, planned in a worker process
without holding up the tick, taken up a fixed number of ticks later."""

import time

import numpy as np
import pytest

from cfplan.config import load_config, replace_section
from cfplan.control import guidance
from cfplan.control.guidance import STALL_TIME, LoopGuide
from cfplan.robot.kinematics import ee_position

CFG = replace_section(load_config(), "verify", loop_guide_time=0.5, loop_guide=True)
START = np.array([-0.7, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
END = START * [-1, 1, 1, 1, 1, 1, 1]  # joint 1 swung across: the hand travels ~0.6 m


@pytest.mark.slow
def test_a_stalled_loop_gets_a_guide_without_waiting_for_it():
    goal = ee_position(END)
    ee = ee_position(START)
    voxels = np.array([[0.2, 0.45, 0.9, 0.03]])
    assert np.linalg.norm(goal - ee) > 0.5
    guide = LoopGuide(CFG, goal, START)
    tick, dt = 0, CFG.planner.tick
    deadline = time.time() + 60
    while guide.asked == 0:  # the arm stands still: a stall once the worker is warm
        assert time.time() < deadline
        t0 = time.perf_counter()
        guide.update(tick, tick * dt, ee, voxels, START)
        assert time.perf_counter() - t0 < 0.05  # no tick waits on the worker
        tick += 1
        time.sleep(0.02)
    asked_at = tick - 1
    assert asked_at * dt >= STALL_TIME and guide.follower is None
    assert np.array_equal(guide.sub_goal(START)[0], goal)
    for k in range(asked_at + 1, asked_at + guide.due):
        guide.update(k, k * dt, ee, voxels, START)
        assert guide.follower is None  # not before it is due, however soon it was ready
    guide.update(asked_at + guide.due, (asked_at + guide.due) * dt, ee, voxels, START)
    assert guide.found == 1 and guide.follower is not None
    sub_goal, posture = guide.sub_goal(START)
    assert posture.shape == (7,) and not np.array_equal(sub_goal, goal)
    assert guidance._WORKER is not None  # one worker serves the process
