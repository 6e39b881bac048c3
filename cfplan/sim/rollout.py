"""A PMAF rollout: the planner steers a point, the Panda's end effector tracks it (damped
least squares, kinematic, in the numba arm model), and the world (PyBullet's link meshes
against the true obstacles) is asked about contact wherever the arm comes near them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cfplan.config import Config, RolloutConfig
from cfplan.core.cost import CostTerms, trajectory_cost
from cfplan.core.geometry import Primitives, clearance
from cfplan.planner.field import approach_fade
from cfplan.planner.guide import Guide
from cfplan.planner.pmaf import PMAF
from cfplan.robot import kinematics as kin
from cfplan.robot.clearance import CONTACT_SCREEN, primitive_args
from cfplan.robot.distance import VoxelGrid
from cfplan.robot.panda import PLAN_Q_LOWER, PLAN_Q_UPPER
from cfplan.robot.tracking import follow_paths, track_targets, tracking_step

if TYPE_CHECKING:  # the rollout drives either: pybullet is imported only by a SimWorld's user
    from cfplan.robot.arm import KinematicArm
    from cfplan.sim.world import SimWorld

MANIP_PROBE = 0.01  # m of end-effector motion used to find which way sigma_min rises


@dataclass(frozen=True)
class Rollout:
    """t (T,) s; q (T, 7); ee (T, 3) end-effector; agent (T, 3) planner reference;
    clearance (T,) end effector to the true primitives; leader (T,) agent index."""

    t: np.ndarray
    q: np.ndarray
    ee: np.ndarray
    agent: np.ndarray
    clearance: np.ndarray
    leader: np.ndarray
    contact: bool
    reached: bool
    cost: CostTerms
    wall_time: float
    stalled: bool = False  # ended early: no progress towards the goal for rollout.stall_time

    def summary(self) -> dict:
        """The rollout's outcome and cost terms as plain numbers (summary.json)."""
        c = self.cost
        return {
            "success": c.success,
            "contact": c.contact,
            "reached": self.reached,
            "stalled": self.stalled,
            "final_distance": c.goal_distance,
            "J": c.J,
            "cost_terms": {
                "C_cl": c.clearance,
                "C_pl": c.path_length,
                "C_sm": c.smoothness,
                "C_gd": c.goal_distance,
            },
            "path_length": c.path_length,
            "min_clearance": float(self.clearance.min()),
            "duration_s": float(self.t[-1]),
            "steps": int(len(self.t)),
            "planning_wall_time_s": self.wall_time,
            "leader_share": np.bincount(self.leader, minlength=7).tolist(),
        }


class Controller:
    """The rollout's tracking controller (numba: robot.kinematics.tracking_step): damped least
    squares towards the end-effector target, a null-space pull towards the rest posture and,
    with rollout.arm_avoidance, velocity dampers on the sphere model of every link, hand and
    finger against the voxel spheres the planner sees, with priority over the task."""

    def __init__(self, grid: VoxelGrid | None, cfg: RolloutConfig, null_gain: float | None = None):
        """grid: the voxel spheres (None: nothing to avoid); null_gain: the pull's gain
        (default rollout.null_space_gain)."""
        on = cfg.arm_avoidance and grid is not None
        self.grid = (grid if grid is not None else NO_VOXELS).args()
        self.avoid = np.array(
            [cfg.avoid_influence, cfg.avoid_stop, cfg.avoid_speed] if on else [0.0, 0.0, 0.0]
        )
        self.dt = cfg.control_dt
        pull = cfg.null_space_gain if null_gain is None else null_gain
        self.gains = np.array([cfg.ik_damping, pull, cfg.max_joint_speed * cfg.control_dt])

    def step(self, q: np.ndarray, target: np.ndarray, q_rest: np.ndarray) -> np.ndarray:
        """The joint angles (7,) one control period after q (7,), tracking target (3,)."""
        args = (self.grid, self.avoid, self.dt, self.gains, LIMITS, ARM)
        return tracking_step(_vec(q), _vec(target), _vec(q_rest), *args)

    def track(
        self, q: np.ndarray, targets: np.ndarray, q_rest: np.ndarray, truth: tuple
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """One step per target (n, 3) from q (7,): joint angles (n, 7), end-effector points
        (n, 3) and the arm spheres' distance to the primitives `truth` (n,) after each."""
        args = (self.grid, self.avoid, self.dt, self.gains, LIMITS, ARM, truth)
        return track_targets(_vec(q), np.ascontiguousarray(targets, float), _vec(q_rest), *args)


def _vec(x: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=float)


NO_VOXELS = VoxelGrid.build(np.zeros((0, 4)))
NO_PRIMITIVES = primitive_args(Primitives.empty())
LIMITS = (PLAN_Q_LOWER, PLAN_Q_UPPER)  # the controller keeps the joints within these
ARM = (kin.JOINT_ORIGINS, kin.LINK7_TO_HAND, kin.COARSE_MODEL, kin.EE_IN_HAND)


class ArmAwareCost:
    """The arm's view of the agents' predicted paths: the arm model, from the current joint
    angles, follows each path with the rollout's controller; a path the arm cannot follow
    without touching a voxel, or cannot follow at all, costs more."""

    def __init__(self, grid: VoxelGrid | None, cfg: Config, goal: np.ndarray):
        pc, rc = cfg.planner, cfg.rollout
        self.on = pc.arm_aware and grid is not None
        self.grid_args = grid.args() if grid is not None else None
        self.goal = np.asarray(goal, float)
        self.pc, self.rc = pc, rc
        self.step_time = pc.arm_stride * pc.prediction_dt
        self.avoid = np.array([rc.avoid_influence, rc.avoid_stop, rc.avoid_speed])
        self.max_dq = rc.max_joint_speed * self.step_time

    def for_configuration(self, q: np.ndarray):
        """arm_cost(costs, paths, leader) for PMAF.tick from joint angles q (7,), or None
        when off: the agents' costs (A,) with the arm's view of each path added, where it
        can matter (see totals)."""
        if not self.on:
            return None
        q = np.asarray(q, float)

        def cost(costs: np.ndarray, paths: np.ndarray, leader: int) -> np.ndarray:
            return self.totals(q, costs, paths, leader)

        return cost

    def totals(self, q: np.ndarray, costs: np.ndarray, paths: np.ndarray, leader: int):
        """costs (A,) plus the arm's cost of following each path (A, S + 1, 3) from q (7,).

        The arm follows only the paths that can still win the leader's place: the arm's
        cost is at least fade * w_arm_clearance / avoid_influence (its clearance is capped
        there, every other term is >= 0, and rounding is monotone), so an agent whose cost
        plus that bound exceeds a total already known cannot be the argmin, and one whose
        bound reaches hysteresis x the leader's total cannot replace the leader; such an
        agent gets inf. The leader's total is always computed (the hysteresis compares with
        it), so PMAF.tick picks the leader it would pick with every path followed, bit for
        bit."""
        pc = self.pc
        # Like the field's repulsion, the wish for clearance fades for paths that end near
        # the goal: a pre-grasp pose a few cm from a board is close to it by design.
        # Contact is charged in full everywhere.
        end = np.linalg.norm(paths[:, -1] - self.goal, axis=1)
        fade = np.array([approach_fade(e, pc.approach_distance) for e in end])
        bound = costs + fade * pc.w_arm_clearance / max(self.avoid[0], 1e-3)
        totals = np.full(len(costs), np.inf)

        def follow(a: int) -> float:
            totals[a] = costs[a] + self._extra(q, paths[a : a + 1], fade[a : a + 1])[0]
            return totals[a]

        best = follow(leader)
        switch = pc.hysteresis * best  # PMAF.tick's test against the leader's total
        for a in np.argsort(bound, kind="stable"):
            # Skipped: it cannot be the argmin, or cannot undercut the leader enough to
            # take its place (then whichever agent is the argmin, the leader stays).
            if a == leader or bound[a] > best or bound[a] >= switch:
                continue
            best = min(best, follow(a))
        return totals

    def _extra(self, q: np.ndarray, paths: np.ndarray, fade: np.ndarray) -> np.ndarray:
        """The arm's cost (P,) of following paths (P, S + 1, 3) from q (7,)."""
        pc = self.pc
        clear, error = follow_paths(
            q,
            np.ascontiguousarray(paths),
            pc.arm_stride,
            pc.arm_steps,
            self.grid_args,
            self.avoid,
            self.step_time,
            self.rc.ik_damping,
            self.max_dq,
            PLAN_Q_LOWER,
            PLAN_Q_UPPER,
            kin.JOINT_ORIGINS,
            kin.LINK7_TO_HAND,
            kin.SPHERE_BODY,
            kin.SPHERE_LOCAL,
            kin.SPHERE_RADIUS,
            kin.EE_IN_HAND,
        )
        extra = fade * pc.w_arm_clearance / np.maximum(clear, 1e-3)
        extra += pc.w_arm_tracking * error
        return extra + np.where(clear <= 0.0, pc.w_arm_contact, 0.0)


def path_cost(
    ee: np.ndarray, clear: np.ndarray, goal: np.ndarray, contact: bool, cfg: Config
) -> CostTerms:
    """The configured trajectory cost of an end-effector path (T, 3) with clearances (T,)."""
    cc = cfg.cost
    weights = (cc.w_cl, cc.w_pl, cc.w_sm, cc.w_gd)
    return trajectory_cost(
        ee,
        clear,
        goal,
        contact,
        weights,
        cc.contact_penalty,
        cc.success_distance,
        cfg.rollout.clearance_cap,
    )


def run_rollout(
    world: SimWorld | KinematicArm,
    primitives: Primitives,
    spheres: np.ndarray,
    start_q: np.ndarray,
    goal: np.ndarray,
    gains: np.ndarray,
    cfg: Config,
    seed: int = 0,
    guide: Guide | None = None,
) -> Rollout:
    """Roll out PMAF with `gains` on one scene. The world must hold `primitives` as its
    obstacles (the truth the arm is checked against); `spheres` (N, 4) are what the
    planner sees (voxels). The arm moves in the numba model (robot.kinematics, PyBullet's
    frames to 1e-6 m); a world that holds obstacles is asked about contact at every control
    step where the arm's spheres come within CONTACT_SCREEN of one, and is left at the
    final joint angles. Deterministic in (scene, gains, seed, cfg, guide).

    guide (planner.guide): the agents are attracted to its sub-goal and the arm's null
    space to its posture, tick by tick; the stall watch then measures the way still to go
    along it (a path round a board first leads away from the goal)."""
    pc, rc = cfg.planner, cfg.rollout
    wall0 = time.perf_counter()
    planner = PMAF(spheres, goal, gains, pc, seed)
    q = np.asarray(start_q, float).copy()
    ee = kin.ee_position(q)
    planner.reset(ee)
    spheres = np.asarray(spheres, float).reshape(-1, 4)
    grid = VoxelGrid.build(spheres) if len(spheres) else None  # one grid for both users
    controller = Controller(grid, rc)
    arm_cost = ArmAwareCost(grid, cfg, goal)
    truth = world.primitive_args if world.holds_obstacles else NO_PRIMITIVES
    per_control = int(round(rc.control_dt / pc.dt))
    ts, qs, ees, agents, leaders = [0.0], [q.copy()], [ee], [ee.copy()], [0]
    contact = reached = stalled = False
    t = 0.0
    follower = guide.follower(goal, pc.approach_distance) if guide is not None else None
    rest = np.asarray(start_q, float)  # the posture the null space is pulled to
    best, best_t = np.linalg.norm(ee - goal) if guide is None else np.inf, 0.0  # stall watch
    n_ticks = int(np.ceil(rc.time_limit / pc.tick))
    for _ in range(n_ticks):
        if follower is not None:
            sub_goal, rest, to_go = follower.step(ee)
            planner.retarget(sub_goal)
        manip = kin.manipulability_force(q, pc.manip_sigma, MANIP_PROBE, ARM)
        tick = planner.tick(manip, arm_cost.for_configuration(q))
        targets = tick.positions[per_control - 1 :: per_control]
        step_q, step_ee, near = controller.track(q, targets, rest, truth)
        for i, target in enumerate(targets):
            q, ee = step_q[i], step_ee[i]
            t += rc.control_dt
            ts.append(t)
            qs.append(q)
            ees.append(ee)
            agents.append(target.copy())
            leaders.append(tick.leader)
            if near[i] <= CONTACT_SCREEN:  # the same screen as world.contact_at
                world.set_q(q)
                if world.in_contact():
                    contact = True
                    break
            distance = np.linalg.norm(ee - goal)
            if distance <= rc.stop_distance:
                reached = True
                break
            progress = distance if follower is None else to_go
            if progress < best - rc.stall_progress:
                best, best_t = progress, t
            elif rc.stall_time > 0 and t - best_t >= rc.stall_time:
                stalled = True
                break
        if contact or reached or stalled:
            break
    world.set_q(q)  # the world is left where the arm ended, as a user stepping it expects
    ends = (contact, reached, stalled, time.perf_counter() - wall0)
    return _rollout_of((ts, qs, ees, agents, leaders), ends, primitives, goal, cfg)


def _rollout_of(samples, ends, primitives: Primitives, goal: np.ndarray, cfg: Config) -> Rollout:
    """The Rollout of run_rollout's samples (t, q, ee, agent, leader lists) and how it
    ended (contact, reached, stalled, wall time)."""
    ts, qs, ees, agents, leaders = samples
    contact, reached, stalled, wall = ends
    ee = np.array(ees)
    clear = clearance(ee, primitives)
    return Rollout(
        t=np.array(ts),
        q=np.array(qs),
        ee=ee,
        agent=np.array(agents),
        clearance=clear,
        leader=np.array(leaders),
        contact=contact,
        reached=reached,
        cost=path_cost(ee, clear, goal, contact, cfg),
        wall_time=wall,
        stalled=stalled,
    )


def joint_path_rollout(
    q: np.ndarray, goal: np.ndarray, primitives: Primitives, cfg: Config
) -> Rollout:
    """A joint path q (T, 7) that no planner rolled out (a guide's own path) as a Rollout:
    each step timed for the fastest joint at rollout.max_joint_speed, the end effector's
    clearance to `primitives`, reached where it ends within rollout.stop_distance of goal
    (3,). It touches nothing by construction of its maker; the caller checks it."""
    q = np.asarray(q, float)
    ee = np.array([kin.ee_position(p) for p in q])
    steps = np.abs(np.diff(q, axis=0)).max(axis=1) / cfg.rollout.max_joint_speed
    clear = clearance(ee, primitives)
    return Rollout(
        t=np.concatenate([[0.0], np.cumsum(steps)]),
        q=q,
        ee=ee,
        agent=ee.copy(),
        clearance=clear,
        leader=np.zeros(len(q), np.int64),
        contact=False,
        reached=bool(np.linalg.norm(ee[-1] - goal) <= cfg.rollout.stop_distance),
        cost=path_cost(ee, clear, goal, False, cfg),
        wall_time=0.0,
    )
