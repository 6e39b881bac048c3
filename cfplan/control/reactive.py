"""The closed loop a robot program calls once per depth frame: perceive, fuse the frame into
the living map, let PMAF's agents predict again from the current state among the obstacles
seen so far, track the leader for one planning period, check that stretch and the stopping
distance beyond it for the whole arm against the map, and command it, or stop.

    planner = ReactivePlanner.load()                 # the shipped model; or model=, gains=
    planner.reset(goal, q)
    while True:
        command = planner.step(depth, camera, q, t)  # every frame (default 10 Hz)
        send(command.trajectory.q)                   # 1 kHz joint positions (libfranka)
        if command.status == "reached": break

Every command passes through the online limiter (control.limiter): the commanded positions
at 1 kHz keep robot.limit_scale x the datasheet's velocity, acceleration and jerk limits
and continue the previous command. A stop brakes along the jerk-limited stop that was
checked with the last command (every command is checked together with the stop that may
follow it); "reached" brakes the same way. No simulator, no files. The agents'
circular-field memory starts afresh each frame.

With verify.loop_commit (the default) the first frame that shows the workspace is planned
the whole way as plan --depth plans it (the model's candidates verified for the whole arm
against that frame's map and unseen space, the guide where none is safe, within
verify.guide_iterations), the arm at rest meanwhile. The loop then follows that path while every
frame's living map keeps its next COMMIT_HORIZON s clear; where the map shows it blocked the
arm brakes to rest and plans the whole way again (WHOLE_WAY_REPLANS times at most; in a
worker process with verify.loop_replan worker, control.replanning), and
PMAF plans period by period from where the arm is after that, or where no plan was safe.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cfplan.api import GainsFn, KnownScene, default_model, gains_source
from cfplan.config import Config
from cfplan.control.guidance import LoopGuide
from cfplan.control.limiter import MotionLimiter, Samples
from cfplan.control.replanning import WholeWayPlans, plan_whole_way
from cfplan.core.validate import finite_vector, joint_configuration
from cfplan.errors import CfplanError
from cfplan.perception.depth import perceive
from cfplan.perception.fusion import LiveMap
from cfplan.perception.movers import (
    MoverPrediction,
    MoverTracker,
    predicted_clearance,
    time_to_contact,
)
from cfplan.perception.robot_mask import robot_mask
from cfplan.perception.visibility import behind_arm_depth
from cfplan.planner.gains import default_gains
from cfplan.planner.pmaf import PMAF
from cfplan.robot import kinematics as kin
from cfplan.robot.distance import VoxelGrid, check_path, unseen_exposure
from cfplan.robot.panda import (
    DATASHEET_Q_LOWER,
    DATASHEET_Q_UPPER,
    PLAN_Q_LOWER,
    PLAN_Q_UPPER,
)
from cfplan.robot.timing import JointLimits
from cfplan.sim.rollout import ARM, MANIP_PROBE, NO_PRIMITIVES, ArmAwareCost, Controller
from cfplan.storage.camera import CameraFile, checked_depth

# "stopped": brake() was called (the program gives up, e.g. at its time limit)
STATUSES = ("moving", "reached", "stopped-unsafe", "stopped-unseen", "stopped")
RESYNC = 0.05  # m: the planner's point restarts at the end effector when this far off it
# rad: a measured joint state this far off the last command restarts the limiter there
# (a robot that tracks its commands never does; a recorded stream's joint states may)
RESYNC_JOINT = 0.01
# planning periods of the committed path ahead of the arm that a period's motion aims at
# (then one period, where the chord to two cuts into the map)
COMMIT_LOOKAHEAD = (2, 1)
# Each period the committed path's next COMMIT_HORIZON s are re-checked against the living
# map, at every COMMIT_CHECK_EVERY-th state and between them where a sphere moves more than
# COMMIT_CHECK_STEP m: it only decides whether to keep following (what is commanded is
# checked densely, _check), and a stretch far ahead is checked again when the arm comes
# near it, on the frames seen from nearer (the whole rest at every state took 17.7 ms for
# 92 states, and a 1 mm overlap near a shelf goal, 3 s ahead, dropped a path that was safe)
COMMIT_HORIZON, COMMIT_CHECK_EVERY, COMMIT_CHECK_STEP = 1.0, 3, 0.05
# m of overlap with the living map that the stretch ahead may show and still be followed:
# the path was verified on the first frame's perception, whose spheres sit some mm off the
# living map's (centroids of other returns); the commanded stretch itself gets no slack
COMMIT_SLACK = 0.005
# whole-way plans after the first, per task: where the committed path is blocked the arm
# brakes to rest along the stop checked with its last command and plans the whole way again
# from there (on the living map: verify.loop_replan_map; PMAF takes over once these are
# spent or none is safe)
WHOLE_WAY_REPLANS = 2
# Where PMAF drives (no committed path) and has brought the end effector no
# rollout.stall_progress nearer the goal for STALL_REPLAN_TIME s, the arm brakes to rest and
# plans the whole way again from there, STALL_REPLANS times a task at most: in front of a
# shelf or a cage the field stalls where a mover sent it, and the scene that is left once
# the mover has gone may have a way in that the sampler's guide finds
STALL_REPLAN_TIME, STALL_REPLANS = 2.0, 2
# planning periods back along the arm's own way that a retreat from a mover aims at, nearest
# first (then the start); TRAIL periods of the way are kept
RETREAT_BACK, TRAIL = (3, 6, 12, 24), 48
# s: a retreat is taken where a mover is predicted to meet the arm at least this much later
# than where it stays at rest (the best of them: the latest, none at all if one)
RETREAT_GAIN = 0.02


@dataclass(frozen=True)
class Command:
    """What to send for the next planning period: trajectory, the commanded states at 1 kHz
    (q, dq, ddq (n, 7), within the limits, continuing the last command); q_path (m, 7) the
    same every control period (rollout.control_dt), the last included; q (7,) and dq (7,)
    the state at its end; status (one of STATUSES); clearance (m) of the arm's sphere model
    to the map along the checked stretch; timings (s) of the tick's parts."""

    q_path: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    status: str
    clearance: float
    timings: dict
    trajectory: Samples


def loop_config(cfg: Config) -> Config:
    """cfg as the loop reads it: verify.unseen_tolerance is the loop's own
    (verify.loop_unseen_tolerance), for its first plan and for every period's check."""
    verify = replace(cfg.verify, unseen_tolerance=cfg.verify.loop_unseen_tolerance)
    return replace(cfg, verify=verify)


MEASURED_SLACK = 1e-6  # rad: a measured joint this far past the datasheet's limit is still read


def measured_joints(q, what: str) -> np.ndarray:
    """A measured joint state (7,): within the datasheet's limits (a robot can stand there;
    commands and float rounding end exactly on the planning limits), clipped into the
    planning limits for the planner; CfplanError where it is not a joint state."""
    lower, upper = DATASHEET_Q_LOWER - MEASURED_SLACK, DATASHEET_Q_UPPER + MEASURED_SLACK
    q = joint_configuration(q, lower, upper, what)
    return np.clip(q, PLAN_Q_LOWER, PLAN_Q_UPPER)


class ReactivePlanner:
    """Load once; reset(goal, q) per task; step(depth, camera, q, t) per frame."""

    follows_guides = True  # verify.loop_guide: where the loop stalls, a sampler's guide

    def __init__(self, gains_fn: GainsFn, cfg: Config):
        self.gains_fn, self.cfg = gains_fn, loop_config(cfg)
        self.goal = np.zeros(3)
        self.map: LiveMap | None = None
        self.gains: np.ndarray | None = None
        self._x = self._v = None
        self.limiter = MotionLimiter(JointLimits.datasheet(cfg.robot.limit_scale))
        self._per_control = max(1, int(round(cfg.rollout.control_dt / self.limiter.dt)))
        self._braking: Samples | None = None
        self._measured: tuple[np.ndarray, float] | None = None
        self.resyncs = 0  # frames whose joint state was off the last command (RESYNC_JOINT)
        self.guide: LoopGuide | None = None
        self._ticks = 0
        self._committed: np.ndarray | None = None  # (T, 7) the first plan's path, while clear
        self._along = 0  # the sample of the committed path the arm has come to
        # how the first plan went: "" (not yet), "followed", "blocked" (the map closed the
        # committed path), "none safe" (no candidate and no guide was safe)
        self.commitment = ""
        self.whole_way_plans = 0  # planned the whole way this task (the first included)
        self._replan = False  # a whole-way plan is due once the arm is at rest
        self.whole_way = WholeWayPlans(gains_fn, self.cfg)  # after the first: verify.loop_replan
        pc, vc = cfg.perception, cfg.verify
        self.prediction = MoverPrediction(new_speed=vc.loop_mover_speed)
        self.movers = MoverTracker(pc.voxel_radius, self.prediction)
        self._predicts = vc.loop_movers == "predict"
        self._mover_only = False  # the last refused stretch was clear but for a mover ahead
        self._trail = np.zeros((TRAIL, 7))  # the arm's state at the last TRAIL periods
        self._trail_n = 0
        self._start = np.zeros(7)
        self.retreats = 0  # periods that backed off from a mover this task
        self.stall_replans = 0  # whole-way plans asked where PMAF stalled, this task
        self._nearest, self._nearest_at = np.inf, 0.0  # the stall watch: best distance, when

    @staticmethod
    def load(
        model: str | Path | None = None, gains: str | None = None, config: Config | None = None
    ) -> ReactivePlanner:
        from cfplan.config import load_config

        cfg = config if config is not None else load_config()
        model = default_model(Path(model) if model else None, gains)
        return ReactivePlanner(gains_source(model, gains, cfg), cfg)

    def reset(self, goal, q) -> None:
        """A new task: reach goal (3,) m from the arm at q (7,); the map starts empty."""
        self.goal = finite_vector(goal, 3, "goal")
        self.limiter.reset(measured_joints(q, "reset q"))
        pc = self.cfg.perception
        lo, hi = pc.workspace.lo, pc.workspace.hi
        self.map = LiveMap(
            lo, hi, pc.voxel_pitch, pc.voxel_radius, pc.max_depth, pc.ray_stride,
            mover_margin=pc.mover_margin, mover_window=pc.mover_window,
            mover_depth=pc.mover_depth if self._predicts else 0.0,
            surface_depth=pc.surface_depth, held_static=pc.mover_again == "static",
        )  # fmt: skip
        self.gains, self._x, self._v = None, None, None
        self._braking, self._measured, self.resyncs = None, None, 0
        self._ticks = 0
        self._committed, self._along, self.commitment = None, 0, ""
        self.whole_way_plans, self._replan = 0, False
        self.whole_way.pending = None  # a previous task's answer is not this one's
        self.movers.reset()
        self._mover_only, self._trail_n, self.retreats = False, 0, 0
        self._start = self.limiter.q.copy()
        self.stall_replans, self._nearest, self._nearest_at = 0, np.inf, 0.0
        on = self.follows_guides and self.cfg.verify.loop_guide
        self.guide = LoopGuide(self.cfg, self.goal, self.limiter.q) if on else None

    def step(self, depth: np.ndarray, camera: CameraFile, q, t: float) -> Command:
        """One frame (H, W) m seen with the arm at q (7,) at time t (s): the command for the
        next planning period (planner.tick)."""
        if self.map is None:
            raise CfplanError("call reset(goal, q) before step()")
        q = measured_joints(q, "step q")
        depth = checked_depth(depth, camera)
        self._follow_measured(q, float(t))
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        self._fuse(depth, camera, q, float(t))
        timings["map_s"] = time.perf_counter() - t0
        ee = kin.ee_position(q)
        if np.linalg.norm(ee - self.goal) <= self.cfg.rollout.stop_distance:
            return self._stop("reached", timings, np.inf)
        t0 = time.perf_counter()
        voxels = self.obstacles()
        grid = VoxelGrid.build(voxels) if len(voxels) else None
        if self.guide is not None:
            self.guide.update(self._ticks, float(t), ee, voxels, q)
        self._ticks += 1
        self._remember(self.limiter.q)
        if self.gains is None:
            self._first_frame(depth, camera, q, ee, timings)
        elif self._replan and not self.limiter.moving and self.whole_way.pending is None:
            self._ask_whole_way(depth, camera, q, timings, voxels)
        self._take_up_whole_way(timings)
        waiting = False  # the committed path is clear but a mover comes across it
        for target in self._committed_targets(grid):
            motion, after, status, clearance = self._checked_motion(target, grid, timings)
            if status == "moving":
                timings["plan_s"] = time.perf_counter() - t0 - timings["check_s"]
                return self._move(motion, after, clearance, timings)
            waiting = waiting or self._mover_only
        if waiting:  # keep to the path: brake, back off if the mover comes at the arm
            timings["plan_s"] = time.perf_counter() - t0
            return self._stop_or_retreat(grid, timings)
        if self._drop_commitment() and self.whole_way_plans <= WHOLE_WAY_REPLANS:
            self._replan = True  # brake to rest, then plan the whole way from there
        if self._stalled(ee, float(t)):
            self._replan = True
        if self._replan:
            timings["plan_s"] = time.perf_counter() - t0
            return self._stop_or_retreat(grid, timings)
        target = self._target(q, ee, voxels, grid)
        if target is None:  # no way from here on this map
            timings["plan_s"] = time.perf_counter() - t0
            return self._stop_or_retreat(grid, timings)
        motion, after, status, clearance = self._checked_motion(target, grid, timings)
        timings["plan_s"] = time.perf_counter() - t0 - timings["check_s"]
        if status != "moving":
            return self._stop_or_retreat(grid, timings, status, clearance)
        return self._move(motion, after, clearance, timings)

    def _remember(self, q: np.ndarray) -> None:
        """Keep q (7,) as the way's latest state where the arm has moved since the last."""
        if self._trail_n and np.abs(self._trail[(self._trail_n - 1) % TRAIL] - q).max() < 1e-3:
            return
        self._trail[self._trail_n % TRAIL] = q
        self._trail_n += 1

    def _stop_or_retreat(
        self, grid, timings: dict, status: str = "stopped-unsafe", clearance: float = np.inf
    ) -> Command:
        """Stop (status); where the arm is at rest and a mover would reach it within
        verify.loop_retreat_horizon, back off along the way it came (or toward the start)
        where that motion and its stop are clear of the map and of the movers."""
        movers = [m for m in self.movers.movers() if m.frames > 1]  # velocity known
        if not self._predicts or self.limiter.moving or not movers:
            return self._stop(status, timings, clearance)
        here = self._mover_contact_time(self.limiter.q[None], movers)
        if here == np.inf:  # nothing comes at the arm at rest
            return self._stop(status, timings, clearance)
        best, latest = None, here + RETREAT_GAIN
        for target in self._retreat_targets():
            motion, after, stretch = self._motion_and_stretch(target)
            met = self._mover_contact_time(stretch, movers)  # first: the cheaper check
            if met > latest and self._map_check(stretch, grid)[0] == "moving":
                best, latest = (motion, after), met
        if best is None:
            return self._stop(status, timings, clearance)
        self.retreats += 1
        return self._move(*best, clearance, timings)

    def _retreat_targets(self):
        """States of the way the arm came, RETREAT_BACK periods back (nearest first), then
        the start."""
        for back in RETREAT_BACK:
            if back < min(self._trail_n, TRAIL):
                yield self._trail[(self._trail_n - 1 - back) % TRAIL]
        yield self._start

    def _checked_motion(self, target: np.ndarray, grid, timings: dict):
        """The limiter's motion toward target (7,) for one planning period, the stop after
        it, and its check against the map: (motion, stop, status, clearance)."""
        motion, after, stretch = self._motion_and_stretch(target)
        t0 = time.perf_counter()
        status, clearance = self._check(stretch, grid)
        timings["check_s"] = timings.get("check_s", 0.0) + time.perf_counter() - t0
        return motion, after, status, clearance

    def _motion_and_stretch(self, target: np.ndarray):
        """The limiter's motion toward target (7,) for one planning period, the stop after
        it, and the states to check (per control period from the commanded state)."""
        motion = self.limiter.toward(target, self.cfg.planner.tick)
        after = self.limiter.stopping(motion)
        every = self._per_control
        stretch = np.vstack([self.limiter.q[None], motion.every(every), after.every(every)])
        return motion, after, stretch

    def _move(self, motion: Samples, after: Samples, clearance: float, timings) -> Command:
        self.limiter.commit(motion)
        self._braking = after
        return self._command(motion, "moving", clearance, timings)

    def _first_frame(self, depth, camera, q, ee, timings: dict) -> None:
        """The task's gains from the first frame that shows the workspace and, with
        verify.loop_commit, the path planned the whole way on it (timings' first_plan_s)."""
        self.gains = self._first_gains(depth, camera, q, ee)
        if self.gains is not None and self.cfg.verify.loop_commit:
            self.whole_way.warm_up(depth, camera, self.goal, q)
            self._plan_whole_way(depth, camera, q, timings)

    def _plan_whole_way(self, depth, camera, q, timings: dict) -> None:
        """Plan from q (the arm at rest) to the goal on this frame as plan --depth plans,
        and commit to the path where it is safe (timings' first_plan_s)."""
        t0 = time.perf_counter()
        self.whole_way_plans += 1
        path = plan_whole_way(depth, camera, self.goal, q, self.gains_fn, self.cfg)
        timings["first_plan_s"] = time.perf_counter() - t0
        self._commit(path)

    def _ask_whole_way(self, depth, camera, q, timings: dict, voxels: np.ndarray) -> None:
        """A whole-way plan after the first (verify.loop_replan), on the living map or the
        frame (verify.loop_replan_map): inline, planned and committed to now (timings'
        first_plan_s); in the worker, asked for (replan_ask_s). voxels (V, 4): the living
        map's this tick."""
        t0 = time.perf_counter()
        self.whole_way_plans += 1
        known = None
        if self.cfg.verify.loop_replan_map == "living":
            known = KnownScene(voxels, self.map.visibility())
        path = self.whole_way.ask(depth, camera, self.goal, q, self._ticks, known)
        if self.whole_way.in_worker:
            timings["replan_ask_s"] = time.perf_counter() - t0
            return
        timings["first_plan_s"] = time.perf_counter() - t0
        self._replan = False
        self._commit(path)

    def _take_up_whole_way(self, timings: dict) -> None:
        """The worker's answer once it is due (timings' replan_wait_s: how long this tick
        waited for it, lockstep only; replan_late_s: how much longer than it was given it
        took): committed to where the arm is still where it was asked from (it may have
        backed off from a mover meanwhile)."""
        taken, path, asked_at = self.whole_way.take_up(self._ticks)
        if not taken:
            return
        timings["replan_wait_s"] = self.whole_way.wait_s
        timings["replan_late_s"] = self.whole_way.late_s
        self._replan = False
        moved = np.abs(self.limiter.q - asked_at).max() > RESYNC_JOINT or self.limiter.moving
        self._commit(None if moved else path)

    def _commit(self, path: np.ndarray | None) -> None:
        """Follow path (T, 7) from here on; None: no whole-way plan was safe."""
        if path is not None:
            self._committed, self._along, self.commitment = path, 0, "followed"
        else:
            self.commitment = "none safe"

    def _committed_targets(self, grid):
        """The joint targets along the committed path, COMMIT_LOOKAHEAD periods ahead of
        where the arm has come to, while the living map keeps the path's next
        COMMIT_HORIZON s clear (none once it does not)."""
        if self._committed is None:
            return
        path = self._committed
        per_tick = max(1, int(round(self.cfg.planner.tick / self.cfg.rollout.control_dt)))
        window = path[self._along : self._along + 3 * per_tick + 1]
        self._along += int(np.argmin(np.linalg.norm(window - self.limiter.q, axis=1)))
        if self._along == len(path) - 1 and not self.limiter.moving:
            return  # at the path's end short of the goal: PMAF goes on from there
        horizon = int(round(COMMIT_HORIZON / self.cfg.rollout.control_dt))
        if not self._still_clear(path[self._along : self._along + horizon + 1], grid):
            return
        for ahead in COMMIT_LOOKAHEAD:
            yield path[min(self._along + ahead * per_tick, len(path) - 1)]

    def _still_clear(self, rest: np.ndarray, grid) -> bool:
        """Whether the committed path's stretch ahead (n, 7) keeps clear of the map's voxels
        (COMMIT_CHECK_STEP) and out of its unseen space (verify.unseen)."""
        rest = np.vstack([rest[::COMMIT_CHECK_EVERY], rest[-1:]])
        if grid is not None:
            checked = check_path(rest, grid, step=COMMIT_CHECK_STEP, fine=True)
            if checked.clearance_min < self.cfg.verify.loop_margin - COMMIT_SLACK:
                return False
        return not self._too_deep_unseen(rest)

    def _too_deep_unseen(self, states: np.ndarray) -> bool:
        """Whether the arm at states (n, 7) passes deeper into the map's unseen space than
        verify.unseen_tolerance (never with verify.unseen free)."""
        if self.cfg.verify.unseen != "refuse":
            return False
        times = np.arange(len(states), dtype=float)
        exposure = unseen_exposure(states, times, self.map.visibility(), 0.0)
        return exposure.exceeds(self.cfg.verify.unseen_tolerance)

    def _stalled(self, ee: np.ndarray, t: float) -> bool:
        """Whether PMAF, driving with no committed path, has brought ee no nearer the goal
        for STALL_REPLAN_TIME s (a whole-way plan is then due; STALL_REPLANS a task)."""
        to_go = float(np.linalg.norm(ee - self.goal))
        watching = self._committed is None and self.whole_way.pending is None
        if not watching or to_go < self._nearest - self.cfg.rollout.stall_progress:
            self._nearest, self._nearest_at = to_go, t
            return False
        if t - self._nearest_at < STALL_REPLAN_TIME or self.stall_replans >= STALL_REPLANS:
            return False
        self.stall_replans += 1
        self._nearest, self._nearest_at = np.inf, t
        return True

    def _drop_commitment(self) -> bool:
        """PMAF plans from here on: the planner's point restarts at the end effector. Whether
        a committed path was dropped."""
        if self._committed is None:
            return False
        self._committed, self.commitment, self._x = None, "blocked", None
        return True

    def _target(self, q, ee, voxels, grid) -> np.ndarray | None:
        """The joint target (7,) of this planning period (None: no motion found): the end of
        PMAF's stretch among the voxels seen so far, with the task's gains."""
        gains = self.gains if self.gains is not None else default_gains(self.cfg.planner)
        return self._tick(q, ee, voxels, grid, gains)[-1]

    def brake(self) -> Command:
        """The stop checked with the last command, to rest (the state itself when at rest):
        what to send when the program stops calling step()."""
        return self._stop("stopped", {}, np.inf)

    def _follow_measured(self, q: np.ndarray, t: float) -> None:
        """Restart the limiter at the measured state when it is off the last command (its
        velocity from the last two measurements); the stop from there is the fallback."""
        last, self._measured = self._measured, (q, t)
        if np.abs(q - self.limiter.q).max() <= RESYNC_JOINT:
            return
        dq = None
        if last is not None and t > last[1]:
            dq = (q - last[0]) / (t - last[1])
        self.limiter.reset(q, dq)
        self._braking = self.limiter.stopping()
        self.resyncs += 1

    def _command(self, motion: Samples, status: str, clearance: float, timings) -> Command:
        q, dq, _ = motion.last()
        targets = motion.every(self._per_control)
        return Command(targets, q.copy(), dq.copy(), status, clearance, timings, motion)

    def _fuse(self, depth, camera, q, t: float) -> None:
        arm = robot_mask(camera, q, depth)
        behind = None
        if self.cfg.verify.behind_arm == "continue":
            behind = behind_arm_depth(depth, arm, self.cfg.perception.ray_stride)
        spheres = kin.arm_spheres(q)
        self.map.update(depth, arm, camera.K, camera.base_T_camera, spheres, behind)
        if self._predicts:
            cells = self.map.mover_cells()
            unseen = self.cfg.perception.mover_unseen
            seen_through = None if unseen == "gone" else self.map.seen_through
            hidden = self.map.behind_arm if unseen == "behind-arm" else None
            self.movers.update(
                *cells, t=t, seen_through=seen_through, arm=spheres, behind_arm=hidden
            )

    def obstacles(self) -> np.ndarray:
        """(V, 4) the obstacles of this tick: the map's voxel spheres and, with movers
        predicted, where a mover went unseen and may have stopped (its trace)."""
        voxels = self.map.voxels()
        if not self._predicts:
            return voxels
        trace = self.movers.trace()
        return np.vstack([voxels, trace]) if len(trace) else voxels

    def _first_gains(self, depth, camera, q, ee) -> np.ndarray | None:
        """The gains of the task, from the first frame that shows the workspace, as plan
        --depth chooses them (the source's first proposal); None while none has (the
        default gains plan meanwhile)."""
        keep = ~robot_mask(camera, q, depth)
        rng = np.random.default_rng(0)
        try:
            seen = perceive(depth, camera.K, camera.base_T_camera, self.cfg.perception, rng, keep)
        except ValueError:  # nothing in the workspace yet
            return None
        return np.asarray(self.gains_fn(seen.points, np.concatenate([ee, self.goal])), float)

    def _tick(self, q, ee, voxels, grid, gains) -> np.ndarray:
        """The joint targets (n, 7) of one planning period: PMAF among the voxels seen so
        far, from its own point (restarted at the end effector when the arm lags), the
        leader tracked by the rollout's controller."""
        cfg = self.cfg
        planner = PMAF(voxels, self.goal, gains, cfg.planner)
        posture = q  # the null space's pull: where the arm is, or the guide's pose
        if self.guide is not None:
            sub_goal, posture = self.guide.sub_goal(q)
            planner.retarget(sub_goal)
        if self._x is None or np.linalg.norm(self._x - ee) > RESYNC:
            self._x, self._v = ee.copy(), np.zeros(3)
        planner.reset(self._x)
        planner.v = self._v.copy()
        manip = kin.manipulability_force(q, cfg.planner.manip_sigma, MANIP_PROBE, ARM)
        tick = planner.tick(manip, ArmAwareCost(grid, cfg, self.goal).for_configuration(q))
        self._x, self._v = planner.x.copy(), planner.v.copy()
        per_control = int(round(cfg.rollout.control_dt / cfg.planner.dt))
        targets = tick.positions[per_control - 1 :: per_control]
        q_path, _, _ = Controller(grid, cfg.rollout).track(q, targets, posture, NO_PRIMITIVES)
        return q_path

    def _check(self, stretch: np.ndarray, grid) -> tuple[str, float]:
        """The stretch (7,) per control period (from the commanded state: this period's
        motion and the stop that may follow it) against the map: unsafe where the arm
        touches an occupied cell, unseen where it passes deeper into unseen space than
        verify.unseen_tolerance; with verify.loop_movers predict, unsafe too where it meets
        a mover where the mover will be then (self._mover_only: only that)."""
        self._mover_only = False
        status, clearance = self._map_check(stretch, grid)
        if status != "moving":
            return status, clearance
        if self._predicts and self._mover_clearance(stretch) < self.cfg.verify.loop_mover_clearance:
            self._mover_only = True
            return "stopped-unsafe", clearance
        return "moving", clearance

    def _map_check(self, stretch: np.ndarray, grid) -> tuple[str, float]:
        """_check against the map alone: its occupied cells and its unseen space."""
        clearance = np.inf
        if grid is not None:
            checked = check_path(stretch, grid, fine=self.cfg.verify.fine_arm_check)
            clearance = checked.clearance_min
            if checked.contact or clearance < self.cfg.verify.loop_margin:
                return "stopped-unsafe", clearance
        if self._too_deep_unseen(stretch):
            return "stopped-unseen", clearance
        return "moving", clearance

    def _mover_clearance(self, stretch: np.ndarray) -> float:
        """The arm's least clearance to the movers where they are predicted, along stretch
        (T, 7), one state per control period from now, and then at rest at its end for
        verify.loop_retreat_horizon s: where the arm stops must stay clear of what comes at
        it, or it is hit while it waits (inf without movers)."""
        movers = self.movers.movers()
        if not movers:
            return np.inf
        return predicted_clearance(*self._held(stretch), movers, self.prediction)

    def _mover_contact_time(self, stretch: np.ndarray, movers) -> float:
        """When (s from now) the arm along stretch and then at rest meets a mover (inf: it
        meets none within verify.loop_retreat_horizon after it stops)."""
        return time_to_contact(*self._held(stretch), movers, self.prediction)

    def _held(self, stretch: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The arm's spheres (T + H, S, 4) along stretch (T, 7) and then held at its end for
        verify.loop_retreat_horizon s, and their times (T + H,) s from now."""
        dt = self.cfg.rollout.control_dt
        held = int(round(self.cfg.verify.loop_retreat_horizon / dt))
        arm = np.stack([kin.arm_spheres(q) for q in stretch])
        arm = np.concatenate([arm, np.repeat(arm[-1:], held, axis=0)])
        return arm, dt * np.arange(len(arm))

    def _stop(self, status: str, timings: dict, clearance: float) -> Command:
        """Brake along the stop checked with the last command (held where the arm rests)."""
        path = self._braking if self._braking is not None else self.limiter.stopping()
        self.limiter.commit(path)
        self._braking = None
        return self._command(path, status, clearance, timings)
