"""The closed loop's whole-way re-plans in a worker process: the worker plans what the tick
would have planned, and its answer is taken up when due, not before."""

import numpy as np

from cfplan.api import fixed_gains
from cfplan.config import load_config, replace_section
from cfplan.control.reactive import loop_config
from cfplan.control.replanning import REPLAN_DUE, WholeWayPlans
from cfplan.core.geometry import BOX, make_primitive
from cfplan.planner.gains import default_gains
from cfplan.sim.camera import Camera
from cfplan.storage.camera import CameraFile

CFG = loop_config(load_config(None, ["camera.width=320", "camera.height=240"]))
HOME = np.array(CFG.robot.home_q)
GOAL = np.array([0.45, 0.35, 0.35])
SCENE = make_primitive(BOX, (0.6, 0.0, -0.03), (0.3, 0.5, 0.02)).concat(
    make_primitive(BOX, (0.55, 0.05, 0.30), (0.05, 0.12, 0.08))
)


def test_the_worker_plans_what_the_tick_would_and_answers_when_due(world):
    world.set_obstacles(SCENE)
    camera = Camera.from_config(CFG.camera)
    cam = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    world.set_q(HOME)
    depth = camera.render(world).depth
    gains = fixed_gains(default_gains(CFG.planner))
    inline = WholeWayPlans(gains, replace_section(CFG, "verify", loop_replan="inline"))
    path = inline.ask(depth, cam, GOAL, HOME, tick=5)
    assert path is not None and inline.take_up(6) == (False, None, None)
    worker = WholeWayPlans(gains, replace_section(CFG, "verify", loop_replan="worker"))
    assert worker.ask(depth, cam, GOAL, HOME, tick=5) is None
    assert not worker.take_up(5 + REPLAN_DUE - 1)[0]  # not before it is due
    taken, answer, asked_at = worker.take_up(5 + REPLAN_DUE)
    assert taken and np.array_equal(answer, path) and np.array_equal(asked_at, HOME)
    assert worker.pending is None
