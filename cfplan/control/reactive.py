"""The closed loop a robot program calls once per depth frame: perceive, fuse the frame into
the living map, let PMAF's agents predict again from the current state among the obstacles
seen so far, track the leader for one planning period, check that stretch and the stopping
distance beyond it for the whole arm against the map, and command it, or stop.

    planner = ReactivePlanner.load()                 # the shipped model; or model=, gains=
    planner.reset(goal, q)
    while True:
        command = planner.step(depth, camera, q, t)  # every frame (default 10 Hz)
        send(command.q_path)                         # joint targets, one per control period
        if command.status == "reached": break

A stop brakes: each joint decelerates from the last command's velocity at
robot.limit_scale x the datasheet's acceleration, along the stretch that was checked with
that command (every command is checked together with the braking that may follow it).
No simulator, no files. First version (issue "Plan while you look"): the agents'
circular-field memory starts afresh each frame, and the braking keeps the acceleration
limit, not yet the jerk limit.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfplan.api import GainsFn, default_model, gains_source
from cfplan.config import Config
from cfplan.core.validate import finite_vector, joint_configuration
from cfplan.errors import CfplanError
from cfplan.perception.depth import perceive
from cfplan.perception.fusion import LiveMap
from cfplan.perception.robot_mask import robot_mask
from cfplan.perception.visibility import behind_arm_depth
from cfplan.planner.gains import default_gains
from cfplan.planner.pmaf import PMAF
from cfplan.robot import kinematics as kin
from cfplan.robot.distance import VoxelGrid, check_path, unseen_exposure
from cfplan.robot.panda import MAX_ACCELERATION, PLAN_Q_LOWER, PLAN_Q_UPPER
from cfplan.sim.rollout import ARM, MANIP_PROBE, NO_PRIMITIVES, ArmAwareCost, Controller
from cfplan.storage.camera import CameraFile, checked_depth

STATUSES = ("moving", "reached", "stopped-unsafe", "stopped-unseen")
RESYNC = 0.05  # m: the planner's point restarts at the end effector when this far off it


@dataclass(frozen=True)
class Command:
    """What to send for the next planning period: q_path (n, 7) joint targets, one per
    control period (rollout.control_dt); q (7,) the last of them; dq (7,) the joint velocity
    along them (rad/s); status (one of STATUSES); clearance (m) of the arm's sphere model to
    the map along the checked stretch; timings (s) of the tick's parts."""

    q_path: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    status: str
    clearance: float
    timings: dict


class ReactivePlanner:
    """Load once; reset(goal, q) per task; step(depth, camera, q, t) per frame."""

    def __init__(self, gains_fn: GainsFn, cfg: Config):
        self.gains_fn, self.cfg = gains_fn, cfg
        self.goal = np.zeros(3)
        self.map: LiveMap | None = None
        self.gains: np.ndarray | None = None
        self._x = self._v = None
        self._last = None
        self._braking = np.zeros((0, 7))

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
        self._last = joint_configuration(q, PLAN_Q_LOWER, PLAN_Q_UPPER)
        pc = self.cfg.perception
        lo, hi = pc.workspace.lo, pc.workspace.hi
        self.map = LiveMap(lo, hi, pc.voxel_pitch, pc.voxel_radius, pc.max_depth, pc.ray_stride)
        self.gains, self._x, self._v = None, None, None
        self._braking = np.zeros((0, 7))

    def step(self, depth: np.ndarray, camera: CameraFile, q, t: float) -> Command:
        """One frame (H, W) m seen with the arm at q (7,) at time t (s): the command for the
        next planning period (planner.tick)."""
        if self.map is None:
            raise CfplanError("call reset(goal, q) before step()")
        q = joint_configuration(q, PLAN_Q_LOWER, PLAN_Q_UPPER)
        depth = checked_depth(depth, camera)
        timings: dict[str, float] = {}
        t0 = time.perf_counter()
        self._fuse(depth, camera, q)
        timings["map_s"] = time.perf_counter() - t0
        ee = kin.ee_position(q)
        if np.linalg.norm(ee - self.goal) <= self.cfg.rollout.stop_distance:
            return self._hold(q, "reached", timings)
        t0 = time.perf_counter()
        voxels = self.map.voxels()
        grid = VoxelGrid.build(voxels) if len(voxels) else None
        if self.gains is None:
            self.gains = self._first_gains(depth, camera, q, ee)
        gains = self.gains if self.gains is not None else default_gains(self.cfg.planner)
        q_path = self._tick(q, ee, voxels, grid, gains)
        timings["plan_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        status, clearance = self._check(q, q_path, grid)
        timings["check_s"] = time.perf_counter() - t0
        if status != "moving":
            return self._stop(q, status, timings, clearance)
        self._last, self._braking = q_path[-1], self._stopping(q_path)
        dq = (q_path[-1] - q_path[-2]) / self.cfg.rollout.control_dt if len(q_path) > 1 else q * 0
        return Command(q_path, q_path[-1].copy(), dq, status, clearance, timings)

    def _fuse(self, depth, camera, q) -> None:
        arm = robot_mask(camera, q, depth)
        behind = None
        if self.cfg.verify.behind_arm == "continue":
            behind = behind_arm_depth(depth, arm, self.cfg.perception.ray_stride)
        self.map.update(depth, arm, camera.K, camera.base_T_camera, kin.arm_spheres(q), behind)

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
        if self._x is None or np.linalg.norm(self._x - ee) > RESYNC:
            self._x, self._v = ee.copy(), np.zeros(3)
        planner.reset(self._x)
        planner.v = self._v.copy()
        manip = kin.manipulability_force(q, cfg.planner.manip_sigma, MANIP_PROBE, ARM)
        tick = planner.tick(manip, ArmAwareCost(grid, cfg, self.goal).for_configuration(q))
        self._x, self._v = planner.x.copy(), planner.v.copy()
        per_control = int(round(cfg.rollout.control_dt / cfg.planner.dt))
        targets = tick.positions[per_control - 1 :: per_control]
        q_path, _, _ = Controller(grid, cfg.rollout).track(q, targets, q, NO_PRIMITIVES)
        return q_path

    def _check(self, q, q_path, grid) -> tuple[str, float]:
        """The stretch (this period's targets and the stopping distance beyond them at
        their speed) against the map: unsafe where the arm touches an occupied cell,
        unseen where it passes deeper into unseen space than verify.unseen_tolerance."""
        stretch = np.vstack([q[None], q_path, self._stopping(q_path)])
        clearance = np.inf
        if grid is not None:
            checked = check_path(stretch, grid, fine=self.cfg.verify.fine_arm_check)
            clearance = checked.clearance_min
            if checked.contact:
                return "stopped-unsafe", clearance
        if self.cfg.verify.unseen == "refuse":
            times = np.arange(len(stretch), dtype=float)
            exposure = unseen_exposure(stretch, times, self.map.visibility(), 0.0)
            if exposure.exceeds(self.cfg.verify.unseen_tolerance):
                return "stopped-unseen", clearance
        return "moving", clearance

    def _stopping(self, q_path: np.ndarray) -> np.ndarray:
        accel = self.cfg.robot.limit_scale * MAX_ACCELERATION
        return braking(q_path, self.cfg.rollout.control_dt, accel)

    def _stop(self, q, status: str, timings: dict, clearance: float) -> Command:
        """Brake along the stretch checked with the last command, then hold."""
        path = self._braking if len(self._braking) else np.asarray(self._last, float)[None]
        self._last, self._braking = path[-1], np.zeros((0, 7))
        return Command(path.copy(), path[-1].copy(), np.zeros(7), status, clearance, timings)

    def _hold(self, q, status: str, timings: dict) -> Command:
        held = np.asarray(q, float)
        return Command(held[None].copy(), held.copy(), np.zeros(7), status, np.inf, timings)


def braking(q_path: np.ndarray, control_dt: float, accel: np.ndarray) -> np.ndarray:
    """Joint positions (k, 7), one per control period, past the end of q_path (n, 7) while
    each joint brakes from its last velocity at accel (7,) rad/s^2 until all have stopped:
    what a stop from there sweeps. k >= 1."""
    if len(q_path) < 2:
        return q_path[-1:].copy()
    dq = (q_path[-1] - q_path[-2]) / control_dt
    stop_at = np.abs(dq) / accel  # s until each joint has stopped
    k = max(1, int(np.ceil(stop_at.max() / control_dt)))
    taus = np.minimum(control_dt * np.arange(1, k + 1)[:, None], stop_at)
    return q_path[-1] + dq * taus - 0.5 * np.sign(dq) * accel * taus**2
