"""Judging one method on one scene against the true primitives: its joint path re-checked
for contact at <= 1 cm of end-effector travel per check with PyBullet, its cost, whether the
re-timed path keeps the robot's limits, and false successes (claimed safe, touching)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from cfplan.baselines.rrt import plan_on_map, plan_rrt_connect
from cfplan.config import Config
from cfplan.control.limiter import sent_trajectory
from cfplan.core.geometry import clearance
from cfplan.evaluation.methods import scene_visibility
from cfplan.planner.gains import default_gains
from cfplan.robot import kinematics as kin
from cfplan.robot.distance import VoxelGrid
from cfplan.robot.panda import COMMAND_RATE
from cfplan.robot.timing import JointLimits, limit_problem, retime
from cfplan.sim.camera import Camera
from cfplan.sim.check import RECHECK_STEP, arm_clearance_along, judged_rollout, recheck_contact
from cfplan.sim.rollout import Rollout, path_cost, run_rollout
from cfplan.sim.world import SimWorld, world_validity
from cfplan.storage.camera import CameraFile
from cfplan.storage.results import METRICS, NO_TICKS
from cfplan.storage.scenes import SceneRecord


@dataclass(frozen=True)
class MethodRun:
    metrics: dict[str, float]  # one value per name in METRICS
    ee: np.ndarray  # (T, 3) end-effector path


def _metrics(
    ee,
    clear,
    arm,
    goal,
    contact,
    cfg: Config,
    wall: float,
    solved: bool = True,
    claimed: bool | None = None,
    unseen_refused: bool = False,
):
    """claimed: whether the method's own check called the path safe (None: no such check)."""
    cost = path_cost(ee, clear, goal, contact, cfg)
    values = (
        cost.success and solved,
        not solved,
        cost.contact,
        cost.goal_distance,
        cost.path_length,
        float(np.min(clear)),
        arm,
        cost.smoothness,
        cost.J,
        wall,
        math.nan if claimed is None else claimed and cost.contact,
        unseen_refused,
    )
    return dict(zip(METRICS[: len(values)], (float(v) for v in values), strict=True))


def run_gains(world: SimWorld, rec: SceneRecord, gains: np.ndarray, cfg: Config) -> MethodRun:
    """The rollout of gains on the true scene (the planner on the robot, stopped by a
    contact), densely re-checked."""
    r = judged_rollout(world, rec, gains, cfg)
    timed, trajectory = _timed_trajectory(r.q, r.t, cfg)
    if rec.mover is not None and world.mover is not None:  # the robot runs it as re-timed
        # the rollout met the mover where it starts; judged: what stands still, densely,
        # and the mover where it is at each instant
        contact, _, _ = _static_recheck(world, r.q)
        contact, arm = _against_the_mover(world, rec, r.q, *_every_20_ms(trajectory), contact)
    else:
        contact, arm = r.contact, arm_clearance_along(world, r.q)
    metrics = _metrics(r.ee, r.clearance, arm, rec.goal, contact, cfg, r.wall_time)
    return MethodRun(metrics | timed | NO_TICKS, r.ee)


def run_planned(
    world: SimWorld, rec: SceneRecord, r: Rollout, cfg: Config, wall: float
) -> MethodRun:
    """A plan made against the perceived voxels (a verified method's), judged as a robot
    would run what `plan --depth` hands it: its own joint path, re-checked densely on the
    true scene (not a new rollout there, which could part from the verified path)."""
    contact, _, _ = _static_recheck(world, r.q)
    return _judged(world, rec, r.q, r.ee, contact, cfg, wall, True, claimed=True)


def refused(
    world: SimWorld, rec: SceneRecord, cfg: Config, wall: float, unseen: bool = False
) -> MethodRun:
    """No path handed on: the robot stays at the start (a failure, with no contact).
    unseen: refused for space the camera did not see (a path clear of what it saw)."""
    start = np.asarray(rec.start_q, float)[None]
    contact, _, ee = _static_recheck(world, start)
    return _judged(world, rec, start, ee, contact, cfg, wall, False, False, unseen)


def run_closed_loop(world: SimWorld, rec: SceneRecord, spec, cfg: Config) -> MethodRun:
    """The closed loop on one scene until it reports the goal reached or rollout.time_limit
    runs out: each tick renders the scene's camera with the arm at its joint angles, steps
    the reactive planner and executes its targets; the executed joint path is judged on the
    true scene (densely re-checked). Wall time: the planner's steps, rendering excluded.
    Claimed safe: the loop reported the goal reached."""
    height, width = rec.depth.shape
    K, T = rec.intrinsics, rec.base_T_camera
    camera = Camera.from_record(width, height, K, T, cfg.camera.near, cfg.camera.far)
    frames = CameraFile(width, height, K, 0.001, T)
    loop = spec.make_loop()
    loop.reset(rec.goal, rec.start_q)
    q, path, status, tick_walls, stops = np.asarray(rec.start_q, float), [], "", [], 0
    late = 0.0
    path.append(q)
    sent = [loop.limiter.stopping()]  # the 1 kHz commands, from the start at rest
    times = [0.0]
    moving = rec.mover is not None and world.mover is not None
    for k in range(int(np.ceil(cfg.rollout.time_limit / cfg.planner.tick))):
        world.set_q(q)
        if moving:  # the frame shows the mover where it is now
            world.move_obstacle(world.mover, rec.mover.position_at(k * cfg.planner.tick))
        depth = camera.render(world).depth
        t0 = time.perf_counter()
        command = loop.step(depth, frames, q, k * cfg.planner.tick)
        # the loop's own time; not its lockstep wait for a late re-plan (replan_late says
        # how late: a loop in real time would not wait, it would hold the arm at rest)
        tick_walls.append(time.perf_counter() - t0 - command.timings.get("replan_wait_s", 0.0))
        late = max(late, command.timings.get("replan_late_s", 0.0))
        stops += command.status.startswith("stopped")
        path.extend(command.q_path)
        sent.append(command.trajectory)
        dt = cfg.rollout.control_dt
        times.extend(k * cfg.planner.tick + dt * (1 + np.arange(len(command.q_path))))
        q, status = command.q, command.status
        if status == "reached":
            break
    else:  # out of time: the arm brakes to rest, as a robot program would stop it
        command = loop.brake()
        path.extend(command.q_path)
        sent.append(command.trajectory)
        end = times[-1]
        times.extend(end + cfg.rollout.control_dt * (1 + np.arange(len(command.q_path))))
    if moving:
        world.move_obstacle(world.mover, rec.mover.position_at(0.0))
    q_path = np.array(path)
    contact, _, ee = _static_recheck(world, q_path)
    claimed = status == "reached"
    motion = sent_trajectory(sent)  # what the robot ran: its limits and its time to the goal
    timed = {"within_limits": float(not limit_problem(motion)), "duration": motion.duration}
    steady = tick_walls[1:] or tick_walls  # the first tick plans the whole way: its own figure
    ticks = {"stops": float(stops), "tick_p50": float(np.median(steady))}
    ticks["tick_p99"] = float(np.percentile(steady, 99))
    ticks["tick_first"] = float(tick_walls[0])
    ticks["replan_late"] = late
    wall = float(np.sum(tick_walls))
    timing = {"times": times, "timed": timed, "ticks": ticks}
    return _judged(world, rec, q_path, ee, contact, cfg, wall, True, claimed, **timing)


def run_rrt_perceived(world: SimWorld, rec: SceneRecord, spec, cfg: Config) -> MethodRun:
    """RRT-Connect against what the camera saw (the verified methods' information): refused
    where the start already touches the perceived voxels, where no goal pose is found on
    that model or where the planner finds no path within its budget; otherwise the path is
    judged on the true scene, claimed safe."""
    t0 = time.perf_counter()
    seen = scene_visibility(rec, cfg) if cfg.verify.unseen == "refuse" else None
    grid = VoxelGrid.build(rec.voxels)
    res = plan_on_map(grid, seen, rec.start_q, rec.goal, cfg, spec.iterations)
    wall = time.perf_counter() - t0
    if res is None or not res.solved:
        return refused(world, rec, cfg, wall)
    contact, _, ee = _static_recheck(world, res.q)
    return _judged(world, rec, res.q, ee, contact, cfg, wall, True, claimed=True)


def run_rrt(world: SimWorld, rec: SceneRecord, cfg: Config, iterations: int) -> MethodRun:
    res = plan_rrt_connect(world_validity(world), rec.start_q, rec.goal_q, iterations)
    return run_joint_path(world, rec, res.q, cfg, res.wall_time, res.solved)


def run_joint_path(
    world: SimWorld, rec: SceneRecord, q: np.ndarray, cfg: Config, wall: float, solved: bool
) -> MethodRun:
    """A joint path (T, 7) judged on the true scene: densely re-checked for contact."""
    contact, _, ee = _static_recheck(world, q)
    return _judged(world, rec, q, ee, contact, cfg, wall, solved)


def _judged(
    world, rec, q, ee, contact: bool, cfg, wall: float, solved: bool, claimed=None, unseen=False,
    times=None, timed=None, ticks=None,
):  # fmt: skip
    """The metrics of a joint path q (T, 7) with its end-effector path ee (N, 3). With a
    moving obstacle the path is also checked against it where it is at each instant: the
    robot runs q at `times` (T,) s, or as re-timed by robot.timing when times is None.
    timed: within_limits and duration when the method timed its motion itself at `times`
    (else q is re-timed as plan --depth re-times it); ticks: a closed loop's (NO_TICKS)."""
    clear = clearance(ee, rec.primitives)
    if timed is None:
        timed, trajectory = _timed_trajectory(q, None, cfg)
    if rec.mover is not None and world.mover is not None:
        run = _every_20_ms(trajectory) if times is None else (q, np.asarray(times, float))
        contact, arm = _against_the_mover(world, rec, q, *run, contact)
    else:
        arm = arm_clearance_along(world, q)
    metrics = _metrics(ee, clear, arm, rec.goal, contact, cfg, wall, solved, claimed, unseen)
    return MethodRun(metrics | timed | (NO_TICKS if ticks is None else ticks), ee)


def _static_recheck(world: SimWorld, q_path: np.ndarray):
    """recheck_contact against what stands still: the mover, if any, out of the scene (left
    where it starts, it would be met there at every instant of the path)."""
    with world.mover_away():
        return recheck_contact(world, q_path)


def _every_20_ms(trajectory) -> tuple[np.ndarray, np.ndarray]:
    """A re-timed trajectory's joint path and times every 20 ms of the robot's motion."""
    step = max(1, int(trajectory.rate / 50))
    return trajectory.q[::step], trajectory.t[::step]


def _against_the_mover(world, rec, q, q_run, t_run, contact: bool) -> tuple[bool, float]:
    """(contact, arm clearance) of a path q (T, 7) that the robot runs as q_run at t_run s,
    in a scene with a mover: contact (what stands still, judged before) or the mover met
    at some instant; the arm's clearance to what stands still along q and to the whole
    scene, the mover where it is, along q_run (where q_run is q, the second alone: it
    holds the first)."""
    arm = moving_arm_clearance(world, rec.mover, q_run, t_run)
    if q_run is not q:
        with world.mover_away():
            arm = min(arm, arm_clearance_along(world, q))
    return contact or moving_contact(world, rec.mover, q_run, t_run), arm


def moving_samples(mover, q_path: np.ndarray, times: np.ndarray, step: float = RECHECK_STEP):
    """(q (7,), t) along a joint path q_path (T, 7) run at times (T,) s: each sample, and
    between two samples enough instants (the arm linear in joint space, the mover along
    its path) that neither the end effector nor the mover moves more than step m from one
    to the next."""
    q_path, times = np.asarray(q_path, float), np.asarray(times, float)
    yield q_path[0], float(times[0])
    ee, at = kin.ee_position(q_path[0]), mover.position_at(float(times[0]))
    for i in range(1, len(q_path)):
        ee_next, at_next = kin.ee_position(q_path[i]), mover.position_at(float(times[i]))
        travel = max(np.linalg.norm(ee_next - ee), np.linalg.norm(at_next - at))
        n = max(1, int(np.ceil(travel / step)))
        for s in np.linspace(0.0, 1.0, n + 1)[1:]:
            q = q_path[i - 1] + s * (q_path[i] - q_path[i - 1])
            yield q, float(times[i - 1] + s * (times[i] - times[i - 1]))
        ee, at = ee_next, at_next


def moving_contact(world: SimWorld, mover, q_path: np.ndarray, times: np.ndarray) -> bool:
    """Whether the arm run along q_path (T, 7) at `times` (T,) s touches the scene, the
    moving obstacle where it is at that instant, at any of moving_samples; the mover is put
    back where it starts."""
    try:
        for q, t in moving_samples(mover, q_path, times):
            world.move_obstacle(world.mover, mover.position_at(t))
            if world.contact_at(q):
                return True
        return False
    finally:
        world.move_obstacle(world.mover, mover.position_at(0.0))


def moving_arm_clearance(world: SimWorld, mover, q_path, times, cap: float = 0.5) -> float:
    """The arm's smallest distance (m, capped at cap; negative: penetration) to the scene
    over q_path (T, 7) run at times (T,) s, the mover where it is at each sample."""
    best = cap
    try:
        for q, t in zip(q_path, times, strict=True):
            world.move_obstacle(world.mover, mover.position_at(float(t)))
            world.set_q(q)
            best = min(best, world.arm_min_distance(cap))
        return float(best)
    finally:
        world.move_obstacle(world.mover, mover.position_at(0.0))


RRT_STEP = 0.02  # rad: a sampled path's straight segments, densified before the spline


def _timed(q: np.ndarray, t: np.ndarray | None, cfg: Config) -> dict[str, float]:
    return _timed_trajectory(q, t, cfg)[0]


def _timed_trajectory(q: np.ndarray, t: np.ndarray | None, cfg: Config):
    """within_limits and duration of the joint path q (T, 7) re-timed as plan --depth
    re-times it, and that trajectory; t None: a path of straight segments (RRT-Connect's),
    densified so that the spline through it keeps to them."""
    if t is None:
        q = _densified(np.asarray(q, float), RRT_STEP)
        t = np.arange(len(q), dtype=float)
    trajectory = retime(q, t, JointLimits.datasheet(cfg.robot.limit_scale), COMMAND_RATE)
    metrics = {
        "within_limits": float(not limit_problem(trajectory)),
        "duration": trajectory.duration,
    }
    return metrics, trajectory


def _densified(q: np.ndarray, step: float) -> np.ndarray:
    out = [q[:1]]
    for a, b in zip(q[:-1], q[1:], strict=True):
        n = max(1, int(np.ceil(np.abs(b - a).max() / step)))
        out.append(a + np.linspace(0, 1, n + 1)[1:, None] * (b - a))
    return np.vstack(out)


def warm_up(world: SimWorld, rec: SceneRecord, cfg: Config) -> None:
    """One untimed rollout, so no method's wall time includes loading compiled kernels."""
    world.set_obstacles(rec.primitives)
    run_rollout(
        world, rec.primitives, rec.voxels, rec.start_q, rec.goal, default_gains(cfg.planner), cfg
    )
