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


def first_frame(world) -> tuple[CameraFile, np.ndarray]:
    """The camera and the frame it sees of SCENE with the arm at HOME."""
    world.set_obstacles(SCENE)
    camera = Camera.from_config(CFG.camera)
    world.set_q(HOME)
    cam = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    return cam, camera.render(world).depth


def test_the_worker_plans_what_the_tick_would_and_answers_when_due(world):
    cam, depth = first_frame(world)
    gains = fixed_gains(default_gains(CFG.planner))
    inline = WholeWayPlans(gains, replace_section(CFG, "verify", loop_replan="inline"))
    path = inline.ask(depth, cam, GOAL, HOME, tick=5)
    assert path is not None and inline.take_up(6) == (False, None, None)
    lock = WholeWayPlans(gains, replace_section(CFG, "verify", loop_replan="lockstep"))
    assert lock.ask(depth, cam, GOAL, HOME, tick=5) is None
    assert not lock.take_up(5 + REPLAN_DUE - 1)[0]  # not before it is due
    taken, answer, asked_at = lock.take_up(5 + REPLAN_DUE)  # then, waiting for it
    assert taken and np.array_equal(answer, path) and np.array_equal(asked_at, HOME)
    assert lock.pending is None and lock.late_s >= 0.0


def test_a_real_time_loop_never_waits_for_the_worker(world):
    """verify.loop_replan worker: no take_up blocks; a late answer is taken up at the first
    tick after it has come, the same path as planned inline."""
    cam, depth = first_frame(world)
    gains = fixed_gains(default_gains(CFG.planner))
    path = WholeWayPlans(gains, replace_section(CFG, "verify", loop_replan="inline")).ask(
        depth, cam, GOAL, HOME, tick=0
    )
    worker = WholeWayPlans(gains, CFG)
    assert CFG.verify.loop_replan == "worker" and worker.ask(depth, cam, GOAL, HOME, 0) is None
    assert not worker.take_up(REPLAN_DUE - 1)[0]
    answer, slowest = when_ready(worker, REPLAN_DUE)
    assert np.array_equal(answer, path) and worker.wait_s < 0.05 and slowest < 0.05


def when_ready(plans: WholeWayPlans, first: int):
    """Tick on from first (10 ms apart) until the answer is taken up: (the answer, the
    slowest take_up call in s)."""
    import time

    slowest = 0.0
    for tick in range(first, first + 3000):
        t0 = time.perf_counter()
        taken, answer, _ = plans.take_up(tick)
        slowest = max(slowest, time.perf_counter() - t0)
        if taken:
            return answer, slowest
        time.sleep(0.01)
    raise AssertionError("no answer within 3,000 ticks")


def test_a_script_without_a_main_guard_is_not_run_again_by_the_worker(tmp_path):
    """A robot program written as a plain script (no `if __name__ == "__main__"`): the
    worker's process starts without running it again (spawn would, as __mp_main__)."""
    import subprocess
    import sys

    from tests.conftest import ROOT

    marker = tmp_path / "ran.txt"
    script = tmp_path / "robot_program.py"
    script.write_text(
        "from cfplan.control.guidance import submit\n"
        f"with open({str(marker)!r}, 'a') as f:\n"
        "    f.write('top level\\n')\n"
        "assert submit(abs, -3).result(timeout=120) == 3\n"
    )
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          cwd=ROOT, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert marker.read_text().splitlines() == ["top level"]


def test_a_gains_source_the_worker_cannot_take_is_planned_inline(world):
    """A gains source that does not pickle (a closure): the request falls back to planning
    within the tick, the same path."""
    cam, depth = first_frame(world)
    fixed = default_gains(CFG.planner)

    def closure(points, task):
        return fixed

    inline = WholeWayPlans(fixed_gains(fixed), replace_section(CFG, "verify", loop_replan="inline"))
    path = inline.ask(depth, cam, GOAL, HOME, tick=0)
    plans = WholeWayPlans(closure, replace_section(CFG, "verify", loop_replan="worker"))
    asked = plans.ask(depth, cam, GOAL, HOME, tick=0)
    answer = asked if asked is not None else when_ready(plans, REPLAN_DUE)[0]
    assert np.array_equal(answer, path) and not plans.in_worker


def test_a_plan_on_a_known_scene_keeps_clear_of_what_the_frame_does_not_show(world):
    """A re-plan on the living map (KnownScene): a wall the loop knows of, which this frame
    does not show (hidden by the arm, say), is planned round or refused, never passed
    through as the frame's own plan passes through it."""
    from cfplan.api import KnownScene, PlanRequest, plan_from_depth
    from cfplan.perception.robot_mask import robot_mask, see
    from cfplan.robot.distance import VoxelGrid, check_path
    from cfplan.robot.kinematics import ee_position

    cam, depth = first_frame(world)
    gains = fixed_gains(default_gains(CFG.planner))
    plan = plan_from_depth(depth, cam, PlanRequest(goal=GOAL, start_q=HOME), gains, CFG)
    assert plan.success
    middle = ee_position(plan.rollout.q[len(plan.rollout.q) // 2])
    offsets = np.stack(np.meshgrid(*[np.linspace(-0.06, 0.06, 4)] * 3), -1).reshape(-1, 3)
    wall = np.column_stack([middle + offsets, np.full(len(offsets), 0.02)])
    assert check_path(plan.rollout.q, VoxelGrid.build(wall)).contact
    known = KnownScene(
        np.vstack([plan.voxels, wall]), see(depth, robot_mask(cam, HOME, depth), cam, HOME, CFG)
    )
    inline = WholeWayPlans(gains, replace_section(CFG, "verify", loop_replan="inline"))
    path = inline.ask(depth, cam, GOAL, HOME, tick=0, known=known)
    assert path is None or not check_path(path, VoxelGrid.build(known.voxels)).contact
