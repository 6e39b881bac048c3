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
from tests.conftest import drive_loop, run_python

# frames come faster than real time here: the re-plan worker's answers are taken up in
# lockstep with them, so what a test sees does not depend on the machine's speed
CFG = load_config(None, ["camera.width=320", "camera.height=240", "verify.loop_replan=lockstep"])
HOME = np.array(CFG.robot.home_q)
GOAL = np.array([0.45, 0.35, 0.35])
# a slab below the workspace (top 1 cm under the base): a first frame that shows enough of
# the workspace to plan on (perception.min_valid_share)
SLAB = make_primitive(BOX, (0.6, 0.0, -0.03), (0.3, 0.5, 0.02))


def planner() -> ReactivePlanner:
    from cfplan.api import fixed_gains

    return ReactivePlanner(fixed_gains(default_gains(CFG.planner)), CFG)


def closed_loop(world, camera: Camera, ticks: int, on_tick=None):
    """Run the loop; (statuses, whether any commanded target touched the true scene, q,
    the loop)."""
    loop = planner()
    loop.reset(GOAL, HOME)
    commands, touched = drive_loop(world, loop, CFG, ticks, on_tick)
    return [c.status for c in commands], touched, commands[-1].q, loop


def test_the_loop_reaches_the_goal_round_a_box_it_sees(world):
    world.set_obstacles(make_primitive(BOX, (0.55, 0.05, 0.30), (0.05, 0.12, 0.08)))
    statuses, touched, q, _ = closed_loop(world, Camera.from_config(CFG.camera), 80)
    assert statuses[-1] == "reached" and not touched
    assert np.linalg.norm(ee_position(q) - GOAL) <= CFG.rollout.stop_distance + 1e-9


def test_a_box_dropped_into_the_way_is_never_touched(world):
    camera = Camera.from_config(CFG.camera)
    world.set_obstacles(SLAB)

    def drop(k):  # after two frames a box lands on the way to the goal, 15 cm ahead
        if k == 2:
            ahead = ee_position(HOME) + 0.7 * (GOAL - ee_position(HOME))
            world.set_obstacles(SLAB.concat(make_primitive(BOX, ahead, (0.05, 0.05, 0.05))))

    statuses, touched, q, loop = closed_loop(world, camera, 30, drop)
    assert not touched and set(statuses) <= set(STATUSES)
    # the first plan's path ran through where it fell: the arm braked and planned again
    assert loop.whole_way_plans >= 2
    world.set_q(q)
    assert world.arm_min_distance(0.5) > 0.0  # held off the box it had not seen at first


def test_a_box_that_crosses_the_way_is_waited_for_not_met(world):
    """verify.loop_movers predict: a box crossing the way at 0.3 m/s, timed to meet the arm
    near 60 % of it, is tracked from frame to frame and the arm keeps off where it will be;
    checked against the map as the last frame showed it, the arm meets it."""
    from cfplan.api import fixed_gains
    from cfplan.config import replace_section

    start = ee_position(HOME)
    crossing = start + 0.6 * (GOAL - start)
    side = np.cross(GOAL - start, (0.0, 0.0, 1.0))
    side /= np.linalg.norm(side)

    def cross(k):  # from 0.4 m beside the way, from 0.3 s on, gone 0.25 m past it
        along = 0.4 - 0.3 * max(k * CFG.planner.tick - 0.3, 0.0)
        at = crossing + along * side if along > -0.25 else np.array([3.0, 3.0, 3.0])
        world.set_obstacles(SLAB.concat(make_primitive(BOX, at, (0.04, 0.04, 0.04))))

    touched, reached = {}, {}
    for movers in ("predict", "as-seen"):
        cfg = replace_section(CFG, "verify", loop_movers=movers)
        loop = ReactivePlanner(fixed_gains(default_gains(cfg.planner)), cfg)
        loop.reset(GOAL, HOME)
        commands, touched[movers] = drive_loop(world, loop, cfg, 60, cross)
        reached[movers] = commands[-1].status == "reached"
    assert not touched["predict"] and reached["predict"]
    assert touched["as-seen"]


def test_an_arm_that_a_box_comes_at_backs_off_the_way_it_came(world):
    """A box coming down the way from beyond the goal at 0.25 m/s from 0.3 s on, settling
    0.2 m ahead of the start: the arm stops, then backs off (retreats) before the box
    reaches it, and goes round it; checked against the map as it was, the arm is hit."""
    from cfplan.api import fixed_gains
    from cfplan.config import replace_section

    start = ee_position(HOME)
    way = (GOAL - start) / np.linalg.norm(GOAL - start)
    begin, end = GOAL + 0.1 * way, start + 0.2 * way

    def come(k):
        gone = 0.25 * max(k * CFG.planner.tick - 0.3, 0.0)
        at = begin - way * min(gone, float(np.linalg.norm(end - begin)))
        if k < 3:
            at = np.array([3.0, 3.0, 3.0])
        world.set_obstacles(SLAB.concat(make_primitive(BOX, at, (0.04, 0.04, 0.04))))

    touched, loops = {}, {}
    for movers in ("predict", "as-seen"):
        cfg = replace_section(CFG, "verify", loop_movers=movers)
        loops[movers] = ReactivePlanner(fixed_gains(default_gains(cfg.planner)), cfg)
        loops[movers].reset(GOAL, HOME)
        _, touched[movers] = drive_loop(world, loops[movers], cfg, 40, come)
    assert not touched["predict"] and loops["predict"].retreats > 0
    assert touched["as-seen"]


def test_the_loop_follows_its_first_plan_while_the_map_keeps_it_clear(world):
    """verify.loop_commit: the first frame is planned the whole way as plan --depth plans it
    (with the loop's own unseen tolerance), and the arm follows that path (every commanded
    state near it) to the goal; without it, PMAF plans period by period."""
    from cfplan.api import PlanRequest, fixed_gains, plan_from_depth
    from cfplan.config import replace_section
    from cfplan.control.reactive import loop_config

    world.set_obstacles(SLAB.concat(make_primitive(BOX, (0.55, 0.05, 0.30), (0.05, 0.12, 0.08))))
    camera = Camera.from_config(CFG.camera)
    cam = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    world.set_q(HOME)
    gains = fixed_gains(default_gains(CFG.planner))
    plan = plan_from_depth(
        camera.render(world).depth, cam, PlanRequest(goal=GOAL, start_q=HOME), gains,
        loop_config(CFG),
    )  # fmt: skip
    assert plan.success
    ends = {}
    for commit in (True, False):
        cfg = replace_section(CFG, "verify", loop_commit=commit)
        loop = ReactivePlanner(gains, cfg)
        loop.reset(GOAL, HOME)
        commands, touched = drive_loop(world, loop, cfg, 80)
        q = np.vstack([c.q_path for c in commands])
        off_plan = np.linalg.norm(q[:, None] - plan.rollout.q[None], axis=2).min(axis=1)
        ends[commit] = (loop.commitment, commands[-1].status, touched, off_plan.max())
    assert ends[True][:3] == ("followed", "reached", False) and ends[True][3] < 0.05
    assert ends[False][:3] == ("", "reached", False)


def test_step_before_reset_is_refused():
    with pytest.raises(CfplanError, match="reset"):
        planner().step(np.zeros((2, 2)), None, HOME, 0.0)


def test_a_measured_state_on_or_past_the_planning_limit_is_read_not_refused():
    """A robot (or the simulator's rounding) may stand exactly on, or a little past, the
    planning limits (the datasheet's, 2 cm inside): such a state is clipped for planning; one
    outside the datasheet's limits is refused, naming the argument."""
    from cfplan.control.reactive import measured_joints
    from cfplan.robot.panda import DATASHEET_Q_UPPER, PLAN_Q_UPPER

    q = HOME.copy()
    q[5] = PLAN_Q_UPPER[5] + 1e-12  # where an evaluation stood on 2026-12-18
    np.testing.assert_array_equal(measured_joints(q, "step q")[5], PLAN_Q_UPPER[5])
    q[5] = DATASHEET_Q_UPPER[5] - 1e-3
    assert measured_joints(q, "step q")[5] == PLAN_Q_UPPER[5]
    q[5] = DATASHEET_Q_UPPER[5] + 0.01
    with pytest.raises(CfplanError, match="step q: joint 6"):
        measured_joints(q, "step q")


def test_the_loop_needs_no_simulator():
    run_python(
        "import sys\n"
        "import cfplan.control.reactive\n"
        "assert 'pybullet' not in sys.modules and 'torch' not in sys.modules\n"
    )


def test_what_the_loop_commands_keeps_the_limits_at_1_khz_and_ends_at_rest(world):
    """The 1 kHz trajectories of all commands, sent one after the other, are one motion a
    Panda accepts: within robot.limit_scale x the datasheet, no jump between commands,
    starting and ending at rest (the stop after "reached" included)."""
    from cfplan.robot.timing import JointLimits, finite_difference_ratios

    world.set_obstacles(make_primitive(BOX, (0.55, 0.05, 0.30), (0.05, 0.12, 0.08)))
    loop = planner()
    loop.reset(GOAL, HOME)
    commands, _ = drive_loop(world, loop, CFG, 80)
    for command in commands:
        np.testing.assert_array_equal(command.q_path[-1], command.trajectory.q[-1])
    sent = [HOME[None]] + [command.trajectory.q for command in commands]
    assert command.status == "reached" and np.abs(command.dq).max() == 0.0
    q_sent = np.vstack(sent)
    times = np.arange(len(q_sent)) * 1e-3
    ratios = finite_difference_ratios(times, q_sent, JointLimits.datasheet())
    assert ratios.max() <= CFG.robot.limit_scale + 1e-6


def test_brake_stops_a_moving_arm_within_the_limits_and_then_holds(world):
    """A program that gives up mid-motion (its time limit) sends brake(): the stop checked
    with the last command, to rest; a second brake() holds there."""
    from cfplan.robot.timing import JointLimits, finite_difference_ratios

    world.set_obstacles(SLAB)  # its own scene, not what the module's last test left
    loop = planner()
    loop.reset(GOAL, HOME)
    commands, _ = drive_loop(world, loop, CFG, 4)
    command = commands[-1]
    sent = [HOME[None]] + [c.trajectory.q for c in commands]
    assert command.status == "moving" and np.abs(command.dq).max() > 0.05
    stop = loop.brake()
    assert stop.status == "stopped" and np.abs(stop.dq).max() == 0.0
    sent.append(stop.trajectory.q)
    q_sent = np.vstack(sent)
    times = np.arange(len(q_sent)) * 1e-3
    assert finite_difference_ratios(times, q_sent, JointLimits.datasheet()).max() <= 0.8 + 1e-6
    again = loop.brake()
    np.testing.assert_array_equal(again.q_path, stop.q[None])


def test_a_loop_margin_stops_the_arm_where_it_would_pass_closer_than_that(world):
    """verify.loop_margin: a stretch that keeps less clearance to the map is not commanded."""
    from cfplan.api import fixed_gains
    from cfplan.config import replace_section

    world.set_obstacles(make_primitive(BOX, (0.55, 0.05, 0.30), (0.05, 0.12, 0.08)))
    camera = Camera.from_config(CFG.camera)
    cam = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    world.set_q(HOME)
    depth = camera.render(world).depth
    statuses = {}
    for margin in (0.0, 0.19):
        cfg = replace_section(CFG, "verify", loop_margin=margin)
        loop = ReactivePlanner(fixed_gains(default_gains(cfg.planner)), cfg)
        loop.reset(GOAL, HOME)
        command = loop.step(depth, cam, HOME, 0.0)
        statuses[margin] = (command.status, command.clearance)
    assert statuses[0.0][0] == "moving" and statuses[0.0][1] < 0.19
    assert statuses[0.19][0] == "stopped-unsafe"


def test_steps_allocate_nothing_that_grows_with_time(world):
    """Ticks of a loop on its way: the memory held after tick 10 and after tick 25 differs
    by less than 256 KiB (traced from tick 5 on: the first ticks load the kernels)."""
    import tracemalloc

    world.set_obstacles(make_primitive(BOX, (0.55, 0.05, 0.30), (0.05, 0.12, 0.08)))
    camera = Camera.from_config(CFG.camera)
    cam = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    loop = planner()
    loop.reset(np.array([0.3, -0.45, 0.6]), HOME)  # far off: it keeps going
    q, held = HOME.copy(), {}
    for k in range(26):
        if k == 5:
            tracemalloc.start()
        world.set_q(q)
        command = loop.step(camera.render(world).depth, cam, q, k * CFG.planner.tick)
        q = command.q
        if k in (10, 25):
            held[k] = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    assert command.status != "reached"
    assert held[25] - held[10] < 256 * 1024


def test_where_the_field_stalls_a_whole_way_plan_is_due_a_few_times_a_task():
    """No committed path and the end effector no nearer the goal for STALL_REPLAN_TIME s: a
    whole-way plan is due (the watch restarts after it), STALL_REPLANS times a task at most;
    an arm that closes in, or one that follows a committed path, is no stall."""
    from cfplan.control.reactive import STALL_REPLAN_TIME, STALL_REPLANS

    loop = planner()
    loop.reset(GOAL, HOME)
    times = np.round(np.arange(0.0, 12.0, 0.1), 1)
    due = [t for t in times if loop._stalled(ee_position(HOME), t)]
    assert len(due) == STALL_REPLANS and due[0] == STALL_REPLAN_TIME
    assert due[1] - due[0] >= STALL_REPLAN_TIME
    loop.reset(GOAL, HOME)
    away = np.array([0.0, 0.0, 0.5])
    closing = [GOAL + away * (1.0 - 0.008 * k) for k in range(len(times))]
    assert not any(loop._stalled(ee, t) for ee, t in zip(closing, times, strict=True))
    loop.reset(GOAL, HOME)
    loop._committed = np.tile(HOME, (10, 1))
    assert not any(loop._stalled(ee_position(HOME), t) for t in times)
