"""The fine contact re-check of a joint path against the true obstacles in the simulator."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cfplan.config import Config
from cfplan.robot import kinematics as kin
from cfplan.sim.rollout import Rollout, path_cost, run_rollout
from cfplan.sim.world import SimWorld

RECHECK_STEP = 0.01  # m of end-effector travel between two contact checks


def recheck_contact(
    world: SimWorld, q_path: np.ndarray, step: float = RECHECK_STEP
) -> tuple[bool, np.ndarray, np.ndarray]:
    """Densify a joint path (T, 7) so the end effector moves <= step between checks; return
    (contact anywhere, the dense joint path (D, 7), its end-effector path (D, 3)).
    Contacts are the world's (contact_at: PyBullet's meshes where the spheres come near)."""
    dense_q, dense_ee = [q_path[0]], [kin.ee_position(q_path[0])]
    contact = world.contact_at(q_path[0])
    for a, b in zip(q_path[:-1], q_path[1:], strict=True):
        travel = np.linalg.norm(kin.ee_position(b) - dense_ee[-1])
        n = max(1, int(np.ceil(travel / step)))
        for s in np.linspace(0, 1, n + 1)[1:]:
            q = a + s * (b - a)
            contact = contact or world.contact_at(q)
            dense_q.append(q)
            dense_ee.append(kin.ee_position(q))
    return contact, np.array(dense_q), np.array(dense_ee)


def arm_clearance_along(world: SimWorld, q_path: np.ndarray, cap: float = 0.5) -> float:
    """The arm's smallest distance (m) to the true obstacles over a joint path (T, 7), from
    PyBullet's closest points between every link mesh and every obstacle (capped at cap;
    negative: penetration)."""
    best = cap
    for q in q_path:
        world.set_q(q)
        best = min(best, world.arm_min_distance(cap))
    return float(best)


def fine_checked(world: SimWorld, r: Rollout, goal: np.ndarray, cfg: Config) -> Rollout:
    """The rollout with its path re-checked densely (recheck_contact): a contact between two
    control steps counts as contact, with the cost and success that follow. `world` holds
    the true obstacles."""
    contact, _, _ = recheck_contact(world, r.q)
    if not contact or r.contact:
        return r
    return replace(r, contact=True, cost=path_cost(r.ee, r.clearance, goal, True, cfg))


def judged_rollout(world: SimWorld, rec, gains: np.ndarray, cfg: Config) -> Rollout:
    """The rollout of gains (36,) on scene record `rec` as evaluate judges a gain vector: the
    planner on the robot among the true obstacles (`world` holds them), stopped by a
    contact, then densely re-checked (fine_checked); its cost carries success and J."""
    r = run_rollout(world, rec.primitives, rec.voxels, rec.start_q, rec.goal, gains, cfg)
    return fine_checked(world, r, rec.goal, cfg)
