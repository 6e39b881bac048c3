"""A PMAF rollout in PyBullet: the planner steers a point, the Panda's end effector tracks
it (damped least squares, kinematic), the whole arm is checked against the true obstacles.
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
from cfplan.planner.manipulability import (
    joint_step_along,
    manipulability_direction,
    smallest_singular,
)
from cfplan.planner.pmaf import PMAF
from cfplan.robot import kinematics as kin
from cfplan.robot.distance import VoxelGrid
from cfplan.robot.panda import Q_LOWER, Q_UPPER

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


def dls_step(
    J: np.ndarray,
    error: np.ndarray,
    q: np.ndarray,
    q_rest: np.ndarray,
    damping: float,
    null_gain: float,
    dampers: tuple | None = None,
) -> np.ndarray:
    """Damped least-squares joint step (7,) for an end-effector position error (3,), plus in
    the task's null space a pull towards q_rest: J^T (J J^T + damping^2 I)^-1 error + N pull.
    dampers (A, bound, active, dt): the arm's velocity dampers (ArmAvoidance), which take
    priority: where the step would break one, the step is the nearest one (in the
    tracking task's metric, with the pull as a damped target: the same formula where no
    damper binds) that keeps them all."""
    JJt = J @ J.T + damping**2 * np.eye(3)
    pull = (np.eye(7) - np.linalg.pinv(J) @ J) @ (null_gain * (q_rest - q))
    dq = J.T @ np.linalg.solve(JJt, error) + pull
    if dampers is None:
        return dq
    A, bound, active, dt = dampers
    if not active.any() or np.all(A[active] @ dq >= bound[active] * dt - 1e-12):
        return dq
    H = J.T @ J + damping**2 * np.eye(7)
    return kin.constrained_step(H, J.T @ error + damping**2 * pull, A, bound, active, dt)


class ArmAvoidance:
    """Whole-arm reactive avoidance against the voxel spheres the planner sees: velocity
    dampers on the sphere model of every link, hand and finger (cfplan/robot), with priority
    over the end-effector task."""

    def __init__(self, grid: VoxelGrid | None, cfg: RolloutConfig):
        """grid: the voxel spheres (None: nothing to avoid)."""
        self.cfg = cfg
        self.grid = grid if cfg.arm_avoidance else None

    def dampers(self, q: np.ndarray) -> tuple | None:
        """(A, bound, active, dt) for dls_step at q, or None when avoidance is off."""
        if self.grid is None:
            return None
        c = self.cfg
        A, bound, active, _ = kin.damper_rows(
            np.asarray(q, float),
            self.grid.args(),
            c.avoid_influence,
            c.avoid_stop,
            c.avoid_speed,
            kin.JOINT_ORIGINS,
            kin.LINK7_TO_HAND,
            kin.SPHERE_BODY,
            kin.SPHERE_LOCAL,
            kin.SPHERE_RADIUS,
        )
        return A, bound, active, c.control_dt


class ArmAwareCost:
    """The arm's view of the agents' predicted paths: the arm model, from the current joint
    angles, follows each path with the rollout's controller; a path the arm cannot follow
    without touching a voxel, or cannot follow at all, costs more."""

    def __init__(self, grid: VoxelGrid | None, cfg: Config, goal: np.ndarray):
        pc, rc = cfg.planner, cfg.rollout
        self.on = pc.arm_aware and grid is not None
        self.grid = grid
        self.goal = np.asarray(goal, float)
        self.pc, self.rc = pc, rc
        self.step_time = pc.arm_stride * pc.prediction_dt
        self.avoid = np.array([rc.avoid_influence, rc.avoid_stop, rc.avoid_speed])
        self.max_dq = rc.max_joint_speed * self.step_time

    def for_configuration(self, q: np.ndarray):
        """extra_cost(paths) for PMAF.tick from joint angles q (7,), or None when off."""
        if not self.on:
            return None
        pc = self.pc

        def cost(paths: np.ndarray) -> np.ndarray:
            clear, error = kin.follow_paths(
                np.asarray(q, float),
                paths,
                pc.arm_stride,
                pc.arm_steps,
                self.grid.args(),
                self.avoid,
                self.step_time,
                self.rc.ik_damping,
                self.max_dq,
                Q_LOWER,
                Q_UPPER,
                kin.JOINT_ORIGINS,
                kin.LINK7_TO_HAND,
                kin.SPHERE_BODY,
                kin.SPHERE_LOCAL,
                kin.SPHERE_RADIUS,
                kin.EE_IN_HAND,
            )
            # Like the field's repulsion, the wish for clearance fades for paths that end near
            # the goal: a pre-grasp pose a few cm from a board is close to it by design.
            # Contact is charged in full everywhere.
            end = np.linalg.norm(paths[:, -1] - self.goal, axis=1)
            fade = np.array([approach_fade(e, pc.approach_distance) for e in end])
            extra = fade * pc.w_arm_clearance / np.maximum(clear, 1e-3)
            extra += pc.w_arm_tracking * error
            return extra + np.where(clear <= 0.0, pc.w_arm_contact, 0.0)

        return cost


def manipulability_force_direction(
    world: SimWorld | KinematicArm, q: np.ndarray, threshold: float
) -> np.ndarray:
    J = world.jacobian(q)
    sigma, w = smallest_singular(J)
    if sigma >= threshold:
        return np.zeros(3)
    dq = joint_step_along(J, w, MANIP_PROBE)
    plus = smallest_singular(world.jacobian(q + dq))[0]
    minus = smallest_singular(world.jacobian(q - dq))[0]
    return manipulability_direction(J, plus, minus, threshold)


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
) -> Rollout:
    """Roll out PMAF with `gains` on one scene. The world must hold `primitives` as its
    obstacles (the truth the arm is checked against); `spheres` (N, 4) are what the
    planner sees (voxels). Deterministic in (scene, gains, seed, cfg)."""
    pc, rc = cfg.planner, cfg.rollout
    wall0 = time.perf_counter()
    planner = PMAF(spheres, goal, gains, pc, seed)
    q = np.asarray(start_q, float).copy()
    world.set_q(q)
    ee = world.ee_position()
    planner.reset(ee)
    spheres = np.asarray(spheres, float).reshape(-1, 4)
    grid = VoxelGrid.build(spheres) if len(spheres) else None  # one grid for both users
    avoidance = ArmAvoidance(grid, rc)
    arm_cost = ArmAwareCost(grid, cfg, goal)
    per_control = int(round(rc.control_dt / pc.dt))
    max_dq = rc.max_joint_speed * rc.control_dt
    ts, qs, ees, agents, leaders = [0.0], [q.copy()], [ee], [ee.copy()], [0]
    contact = reached = stalled = False
    t = 0.0
    best, best_t = np.linalg.norm(ee - goal), 0.0  # the stall watch
    n_ticks = int(np.ceil(rc.time_limit / pc.tick))
    for _ in range(n_ticks):
        manip = manipulability_force_direction(world, q, pc.manip_sigma)
        tick = planner.tick(manip, arm_cost.for_configuration(q))
        for target in tick.positions[per_control - 1 :: per_control]:
            J = world.jacobian(q)
            dq = dls_step(
                J, target - ee, q, start_q, rc.ik_damping, rc.null_space_gain, avoidance.dampers(q)
            )
            dq = dq * min(1.0, max_dq / max(np.abs(dq).max(), 1e-12))  # keeps the direction
            q = np.clip(q + dq, world.q_lower, world.q_upper)
            world.set_q(q)
            ee = world.ee_position()
            t += rc.control_dt
            ts.append(t)
            qs.append(q.copy())
            ees.append(ee)
            agents.append(target.copy())
            leaders.append(tick.leader)
            if world.in_contact():
                contact = True
                break
            distance = np.linalg.norm(ee - goal)
            if distance <= rc.stop_distance:
                reached = True
                break
            if distance < best - rc.stall_progress:
                best, best_t = distance, t
            elif rc.stall_time > 0 and t - best_t >= rc.stall_time:
                stalled = True
                break
        if contact or reached or stalled:
            break
    ee_arr = np.array(ees)
    clear = clearance(ee_arr, primitives)
    cost = path_cost(ee_arr, clear, goal, contact, cfg)
    return Rollout(
        t=np.array(ts),
        q=np.array(qs),
        ee=ee_arr,
        agent=np.array(agents),
        clearance=clear,
        leader=np.array(leaders),
        contact=contact,
        reached=reached,
        cost=cost,
        wall_time=time.perf_counter() - wall0,
        stalled=stalled,
    )
