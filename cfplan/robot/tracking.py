"""The rollout's controller in numba: velocity dampers of the arm spheres, the small QP that
keeps them, damped least-squares tracking of end-effector targets, and path following.

Obstacle grids are VoxelGrid.args() (robot/distance.py); arm: (joint_origins,
link7_to_hand, sphere model, ee_local) as in tracking_step.
"""

from __future__ import annotations

import math

import numpy as np

from cfplan.core.jit import kernel
from cfplan.robot.clearance import arm_primitive_clearance, sphere_clearances, surface_normals
from cfplan.robot.kinematics import (
    body_frames,
    ee_point,
    frames_ee_jacobian,
    point_jacobian,
    spheres_in_world,
)

NORMAL_SOFTNESS = 0.01  # m: tau of the surface normal's weights (surface_normals)


@kernel
def damper_rows(
    q, grid, influence, stop, approach, joint_origins, link7_to_hand, body, local, radius
):
    """Velocity dampers of the arm spheres (Faverjon and Tournassoud): every sphere within
    `influence` of an obstacle sphere may approach it at most at
    approach * (d - stop) / (influence - stop) m/s (so it halts at `stop`, and moves away
    inside it). Returns rows A (S, 7) = n^T J_s (n: the obstacle surface's normal at the
    arm sphere, from surface_normals; J_s: the sphere centre's Jacobian), bounds b (S,) in
    m/s with A dq / dt >= b wanted, a mask (S,) of the rows in force, and the arm's minimum
    clearance
    (capped at influence)."""
    F = body_frames(q, joint_origins, link7_to_hand)
    return dampers_at(F, grid, influence, stop, approach, body, local, radius)


@kernel
def dampers_at(F, grid, influence, stop, approach, body, local, radius):
    """damper_rows at the pose whose body frames (9, 4, 4) are F."""
    arm = spheres_in_world(F, body, local, radius)
    clear, normals = surface_normals(arm, grid, influence, NORMAL_SOFTNESS)
    n_s = arm.shape[0]
    A = np.zeros((n_s, 7))
    bound = np.zeros(n_s)
    active = np.zeros(n_s, np.bool_)
    span = max(influence - stop, 1e-9)
    for s in range(n_s):
        if clear[s] >= influence:
            continue
        n = normals[s]
        Js = point_jacobian(F, body[s], arm[s, :3])
        A[s] = n[0] * Js[0] + n[1] * Js[1] + n[2] * Js[2]
        bound[s] = -approach * (clear[s] - stop) / span
        active[s] = True
    return A, bound, active, clear.min()


@kernel
def _dampers(F, grid, avoid, model):
    """dampers_at for avoid (3,) = influence, stop, approach and a sphere model."""
    body, local, radius = model
    return dampers_at(F, grid, avoid[0], avoid[1], avoid[2], body, local, radius)


@kernel
def constrained_step(H, g, A, bound, active, dt):
    """The joint step dq (7,) minimising 1/2 dq^T H dq - g^T dq (the tracking task, H
    positive definite) subject to A dq >= bound * dt for the rows in force: a small
    quadratic programme, solved in its dual by projected Gauss-Seidel (Hildreth's method),
    which handles nearly parallel rows of neighbouring spheres."""
    Hinv = np.linalg.inv(H)
    x0 = Hinv @ g
    rows = np.flatnonzero(active)
    m = rows.shape[0]
    if m == 0:
        return x0
    Am = A[rows]
    HA = Hinv @ Am.T  # (7, m)
    P = Am @ HA  # (m, m)
    slack = Am @ x0 - bound[rows] * dt  # >= 0 where x0 already keeps the row
    if slack.min() >= 0.0:
        return x0
    lam = np.zeros(m)
    for _ in range(200):
        change = 0.0
        for i in range(m):
            if P[i, i] <= 1e-12:  # no joint moves this sphere (the base link's): no row
                continue
            w = slack[i]
            for j in range(m):
                w += P[i, j] * lam[j]
            new = max(0.0, lam[i] - w / P[i, i])
            change = max(change, abs(new - lam[i]))
            lam[i] = new
        if change < 1e-12:
            break
    return x0 + HA @ lam


@kernel
def follow_paths(
    q0,
    paths,
    stride,
    n_follow,
    grid,
    avoid,
    step_time,
    damping,
    max_dq,
    q_lower,
    q_upper,
    joint_origins,
    link7_to_hand,
    body,
    local,
    radius,
    ee_local,
):
    """The arm model tracking each predicted end-effector path with the rollout's controller.

    paths (A, S + 1, 3); every stride-th point is one tracking step (up to n_follow steps);
    avoid (3,): influence, stop, approach speed as in damper_rows;
    step_time: the time between two tracked points.
    Returns per path the arm's minimum clearance to the obstacle spheres (capped at the
    activation distance; <= 0: contact) and the end-effector's distance from the last point
    it tracked (how well the arm can follow)."""
    n_paths, last = paths.shape[0], paths.shape[1] - 1
    min_clear = np.empty(n_paths)
    error = np.empty(n_paths)
    eye = np.eye(7)
    for a in range(n_paths):
        q = q0.copy()
        worst = np.inf
        s = 0
        for i in range(1, n_follow + 1):
            s = min(i * stride, last)
            F, ee, J = frames_ee_jacobian(q, joint_origins, link7_to_hand, ee_local)
            A, bound, active, clear = _dampers(F, grid, avoid, (body, local, radius))
            worst = min(worst, clear)
            e = paths[a, s] - ee
            H = J.T @ J + damping * damping * eye
            dq = constrained_step(H, J.T @ e, A, bound, active, step_time)
            biggest = np.abs(dq).max()
            if biggest > max_dq:  # scale, not clip: the dampers hold for the scaled step
                dq *= max_dq / biggest
            for j in range(7):
                q[j] = min(max(q[j] + dq[j], q_lower[j]), q_upper[j])
            if s == last:
                break
        F = body_frames(q, joint_origins, link7_to_hand)
        arm = spheres_in_world(F, body, local, radius)
        clear = sphere_clearances(arm, grid, avoid[0])
        min_clear[a] = min(worst, clear.min())
        ee = ee_point(F, ee_local)
        d = paths[a, s] - ee
        error[a] = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    return min_clear, error


@kernel
def tracking_step(q, target, q_rest, grid, avoid, dt, gains, limits, arm):
    """One step of the rollout's controller from q (7,) towards the end-effector target
    (3,): the damped least-squares step J^T (J J^T + d^2 I)^-1 e plus, in the task's null
    space, a pull null_gain (q_rest - q); where the arm's velocity dampers (avoid: influence,
    stop, approach speed as in damper_rows; avoid[0] <= 0: off) would be broken, the nearest
    step in the task's metric that keeps them (constrained_step); scaled to at most max_dq
    per joint, clipped to limits (q_lower (7,), q_upper (7,)). gains: (damping, null_gain,
    max_dq); arm: (joint_origins, link7_to_hand, sphere model, ee_local). Returns q (7,)."""
    damping, null_gain, max_dq = gains[0], gains[1], gains[2]
    joint_origins, link7_to_hand, model, ee_local = arm
    F, ee, J = frames_ee_jacobian(q, joint_origins, link7_to_hand, ee_local)
    error = target - ee
    JJt = J @ J.T + damping * damping * np.eye(3)
    pull = (np.eye(7) - np.linalg.pinv(J) @ J) @ (null_gain * (q_rest - q))
    dq = J.T @ np.linalg.solve(JJt, error) + pull
    if avoid[0] > 0.0:
        A, bound, active, _ = _dampers(F, grid, avoid, model)
        kept = True
        for s in range(active.shape[0]):
            if active[s] and A[s] @ dq < bound[s] * dt - 1e-12:
                kept = False
                break
        if not kept:
            H = J.T @ J + damping * damping * np.eye(7)
            dq = constrained_step(H, J.T @ error + damping * damping * pull, A, bound, active, dt)
    scale = min(1.0, max_dq / max(np.abs(dq).max(), 1e-12))  # keeps the direction
    out = np.empty(7)
    for j in range(7):
        out[j] = min(max(q[j] + dq[j] * scale, limits[0][j]), limits[1][j])
    return out


@kernel
def track_targets(q0, targets, q_rest, grid, avoid, dt, gains, limits, arm, primitives):
    """The controller through targets (n, 3), one tracking_step each from q0 (7,). Returns
    joint angles (n, 7) and end-effector points (n, 3) after each step, and after each step
    the smallest distance from the arm spheres to `primitives` (n,) (arm_primitive_clearance;
    inf without primitives)."""
    n = targets.shape[0]
    qs = np.empty((n, 7))
    ees = np.empty((n, 3))
    near = np.empty(n)
    joint_origins, link7_to_hand, model, ee_local = arm
    body, local, radius = model
    q = q0.copy()
    for i in range(n):
        q = tracking_step(q, targets[i], q_rest, grid, avoid, dt, gains, limits, arm)
        F = body_frames(q, joint_origins, link7_to_hand)
        ee = ee_point(F, ee_local)
        for k in range(7):
            qs[i, k] = q[k]
        for k in range(3):
            ees[i, k] = ee[k]
        near[i] = arm_primitive_clearance(spheres_in_world(F, body, local, radius), primitives)
    return qs, ees, near
