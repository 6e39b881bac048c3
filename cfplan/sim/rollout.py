"""A PMAF rollout in PyBullet: the planner steers a point, the Panda's end effector tracks
it (damped least squares, kinematic), the whole arm is checked against the true obstacles.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from cfplan.config import Config, RolloutConfig
from cfplan.core.cost import CostTerms, trajectory_cost
from cfplan.core.geometry import Primitives, clearance
from cfplan.planner.manipulability import (
    joint_step_along,
    manipulability_direction,
    smallest_singular,
)
from cfplan.planner.pmaf import PMAF
from cfplan.robot import kinematics as kin
from cfplan.robot.distance import VoxelGrid
from cfplan.sim.world import SimWorld, arm_in_contact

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

    def summary(self) -> dict:
        """The rollout's outcome and cost terms as plain numbers (summary.json)."""
        c = self.cost
        return {
            "success": c.success,
            "contact": c.contact,
            "reached": self.reached,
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
    avoid_H: np.ndarray | None = None,
    avoid_g: np.ndarray | None = None,
    avoid_alpha: float = 0.0,
) -> np.ndarray:
    """Damped least-squares joint step (7,) for an end-effector position error (3,), with the
    arm's avoidance terms (avoid_H (7, 7), avoid_g (7,), from kinematics.avoidance_terms)
    added to the normal equations, and in the task's null space a pull towards q_rest that
    fades out as avoidance takes over (avoid_alpha in [0, 1]).
    Without avoidance terms this is J^T (J J^T + damping^2 I)^-1 error + N pull."""
    JJt = J @ J.T + damping**2 * np.eye(3)
    if avoid_H is None or not avoid_H.any():
        dq = J.T @ np.linalg.solve(JJt, error)
    else:
        H = J.T @ J + damping**2 * np.eye(7) + avoid_H
        dq = np.linalg.solve(H, J.T @ error + avoid_g)
    null = np.eye(7) - np.linalg.pinv(J) @ J
    return dq + (1.0 - avoid_alpha) * (null @ (null_gain * (q_rest - q)))


class ArmAvoidance:
    """Whole-arm reactive avoidance against the voxel spheres the planner sees: the sphere
    model of every link, hand and finger (cfplan/robot), priority over the end-effector task
    where an arm sphere comes within rollout.avoid_activation of a voxel."""

    def __init__(self, spheres: np.ndarray, cfg: RolloutConfig):
        self.cfg = cfg
        spheres = np.asarray(spheres, float).reshape(-1, 4)
        self.grid = VoxelGrid.build(spheres) if len(spheres) and cfg.avoid_weight > 0 else None

    def terms(self, q: np.ndarray) -> tuple[np.ndarray | None, np.ndarray | None, float]:
        """(H (7, 7), g (7,), alpha) of the avoidance task at q, or (None, None, 0) if off."""
        if self.grid is None:
            return None, None, 0.0
        c = self.cfg
        H, g, alpha, _ = kin.avoidance_terms(
            np.asarray(q, float),
            self.grid.args(),
            c.avoid_activation,
            c.avoid_full,
            c.avoid_speed,
            c.control_dt,
            c.avoid_weight,
            kin.JOINT_ORIGINS,
            kin.LINK7_TO_HAND,
            kin.SPHERE_BODY,
            kin.SPHERE_LOCAL,
            kin.SPHERE_RADIUS,
        )
        return H, g, float(alpha)


def manipulability_force_direction(world: SimWorld, q: np.ndarray, threshold: float) -> np.ndarray:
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
    world: SimWorld,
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
    avoidance = ArmAvoidance(spheres, rc)
    per_control = int(round(rc.control_dt / pc.dt))
    max_dq = rc.max_joint_speed * rc.control_dt
    ts, qs, ees, agents, leaders = [0.0], [q.copy()], [ee], [ee.copy()], [0]
    contact = reached = False
    t = 0.0
    n_ticks = int(np.ceil(rc.time_limit / pc.tick))
    for _ in range(n_ticks):
        manip = manipulability_force_direction(world, q, pc.manip_sigma)
        tick = planner.tick(manip)
        for target in tick.positions[per_control - 1 :: per_control]:
            J = world.jacobian(q)
            dq = dls_step(
                J, target - ee, q, start_q, rc.ik_damping, rc.null_space_gain, *avoidance.terms(q)
            )
            dq = np.clip(dq, -max_dq, max_dq)
            q = np.clip(q + dq, world.q_lower, world.q_upper)
            world.set_q(q)
            ee = world.ee_position()
            t += rc.control_dt
            ts.append(t)
            qs.append(q.copy())
            ees.append(ee)
            agents.append(target.copy())
            leaders.append(tick.leader)
            if arm_in_contact(world):
                contact = True
                break
            if np.linalg.norm(ee - goal) <= rc.stop_distance:
                reached = True
                break
        if contact or reached:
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
    )
