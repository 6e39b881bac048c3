"""The closed loop in the simulator, called as a robot program calls it: a frame rendered
with the arm where it is, one step, the commanded joint targets executed and checked
against the true scene."""

import numpy as np
import pytest

from cfplan.config import load_config
from cfplan.control.reactive import STATUSES, ReactivePlanner
from cfplan.core.geometry import BOX, make_primitive
from cfplan.errors import CfplanError
from cfplan.planner.gains import default_gains
from cfplan.robot.kinematics import ee_position
from cfplan.sim.camera import Camera
from cfplan.storage.camera import CameraFile
from tests.conftest import run_python

CFG = load_config(None, ["camera.width=320", "camera.height=240"])
HOME = np.array(CFG.robot.home_q)
GOAL = np.array([0.45, 0.35, 0.35])


def planner() -> ReactivePlanner:
    from cfplan.api import fixed_gains

    return ReactivePlanner(fixed_gains(default_gains(CFG.planner)), CFG)


def closed_loop(world, camera: Camera, ticks: int, on_tick=None):
    """Run the loop; (statuses, whether any commanded target touched the true scene, q)."""
    cam = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    loop = planner()
    loop.reset(GOAL, HOME)
    q, statuses, touched = HOME.copy(), [], False
    for k in range(ticks):
        if on_tick is not None:
            on_tick(k)
        world.set_q(q)
        command = loop.step(camera.render(world).depth, cam, q, k * CFG.planner.tick)
        statuses.append(command.status)
        touched |= any(world.contact_at(target) for target in command.q_path)
        q = command.q
        if command.status == "reached":
            break
    return statuses, touched, q


def test_the_loop_reaches_the_goal_round_a_box_it_sees(world):
    world.set_obstacles(make_primitive(BOX, (0.55, 0.05, 0.30), (0.05, 0.12, 0.08)))
    statuses, touched, q = closed_loop(world, Camera.from_config(CFG.camera), 80)
    assert statuses[-1] == "reached" and not touched
    assert np.linalg.norm(ee_position(q) - GOAL) <= CFG.rollout.stop_distance + 1e-9


def test_a_box_dropped_into_the_way_is_never_touched(world):
    camera = Camera.from_config(CFG.camera)
    world.set_obstacles(make_primitive(BOX, (3.0, 3.0, 3.0), (0.01, 0.01, 0.01)))

    def drop(k):  # after two frames a box lands on the way to the goal, 15 cm ahead
        if k == 2:
            ahead = ee_position(HOME) + 0.7 * (GOAL - ee_position(HOME))
            world.set_obstacles(make_primitive(BOX, ahead, (0.05, 0.05, 0.05)))

    statuses, touched, q = closed_loop(world, camera, 30, drop)
    assert not touched and set(statuses) <= set(STATUSES)
    world.set_q(q)
    assert world.arm_min_distance(0.5) > 0.0  # held off the box it had not seen at first


def test_step_before_reset_is_refused():
    with pytest.raises(CfplanError, match="reset"):
        planner().step(np.zeros((2, 2)), None, HOME, 0.0)


def test_the_loop_needs_no_simulator():
    run_python(
        "import sys\n"
        "import cfplan.control.reactive\n"
        "assert 'pybullet' not in sys.modules and 'torch' not in sys.modules\n"
    )


def test_braking_keeps_the_acceleration_and_ends_at_rest():
    from cfplan.control.reactive import braking
    from cfplan.robot.panda import MAX_ACCELERATION

    dt, accel = 0.02, 0.8 * MAX_ACCELERATION
    dq = np.array([1.0, -0.5, 0.3, 2.0, 0.0, -1.5, 0.7])  # rad/s at the end of the stretch
    path = np.array([HOME - dq * dt, HOME])
    brake = braking(path, dt, accel)
    q = np.vstack([path, brake])
    v = np.diff(q, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    assert np.all(np.abs(a) <= accel + 1e-6)
    np.testing.assert_allclose(v[-1], 0.0, atol=1e-9)  # stopped
    stop = dq**2 / (2 * accel)
    np.testing.assert_allclose(np.abs(brake[-1] - HOME), stop, atol=1e-9)
