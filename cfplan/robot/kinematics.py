"""Panda forward kinematics, sphere model and point Jacobians in numba (no simulator).

Frames follow pybullet_data's franka_panda/panda.urdf: body 0 is panda_link0 (the base,
at the origin of the base frame), bodies 1-7 are panda_link1..7 (joint i turns body i about
its own z axis), body 8 is panda_hand (panda_link8 turned by -pi/4; the fingers, held open,
are part of it). The end-effector point is panda_grasptarget, 0.105 m along the hand's z.
tests/robot/test_kinematics.py checks every frame against PyBullet to 1e-6 m.

Every numba kernel of the robot model lives in this one file on purpose: numba caches each
compiled kernel per source file and does not see changes in kernels it calls from another.
Obstacle grids are the tuple VoxelGrid.args() of cfplan/robot/distance.py.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from cfplan.core.geometry import Primitives, quat_to_matrix
from cfplan.planner.obstacles import cells_within
from cfplan.robot.panda import origin_transform
from cfplan.robot.sphere_table import SPHERES
from cfplan.robot.sphere_table_fine import SPHERES as FINE_SPHERES

N_BODIES = 9
HAND = 8
NORMAL_SOFTNESS = 0.01  # m: tau of the surface normal's weights (surface_normals)
FAR = 0.25  # m: clearances are reported up to this distance (beyond: as FAR)


_HALF_PI = 1.57079632679  # as written in the URDF
# parent -> child at q = 0 for panda_joint1..7 (the URDF's <origin> of each joint)
JOINT_ORIGINS = np.stack(
    [
        origin_transform((0, 0, 0.333), (0, 0, 0)),
        origin_transform((0, 0, 0), (-_HALF_PI, 0, 0)),
        origin_transform((0, -0.316, 0), (_HALF_PI, 0, 0)),
        origin_transform((0.0825, 0, 0), (_HALF_PI, 0, 0)),
        origin_transform((-0.0825, 0.384, 0), (-_HALF_PI, 0, 0)),
        origin_transform((0, 0, 0), (_HALF_PI, 0, 0)),
        origin_transform((0.088, 0, 0), (_HALF_PI, 0, 0)),
    ]
)
# panda_link7 -> panda_hand: panda_joint8 (0.107 along z) then panda_hand_joint (-pi/4 about z)
LINK7_TO_HAND = origin_transform((0, 0, 0.107), (0, 0, 0)) @ origin_transform(
    (0, 0, 0), (0, 0, -0.785398163397)
)
EE_IN_HAND = np.array([0.0, 0.0, 0.105])


def sphere_model(table: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A sphere table (S, 5) as the kernels take it: body (S,), local (S, 3), radius (S,)."""
    return (
        np.ascontiguousarray(table[:, 0].astype(np.int64)),
        np.ascontiguousarray(table[:, 1:4]),
        np.ascontiguousarray(table[:, 4]),
    )


SPHERE_TABLE = SPHERES
# The planner's model (every kernel above the final check), and the final check's second
# opinion: 4 x the spheres, which stand off the hand by less (scripts/fit_spheres.py --fine).
COARSE_MODEL = sphere_model(SPHERES)
FINE_MODEL = sphere_model(FINE_SPHERES)
SPHERE_BODY, SPHERE_LOCAL, SPHERE_RADIUS = COARSE_MODEL
N_SPHERES = len(SPHERES)
NO_MODEL = (np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0))


@numba.njit(cache=True)
def _mul(A, B, out):
    for i in range(4):
        for j in range(4):
            s = 0.0
            for k in range(4):
                s += A[i, k] * B[k, j]
            out[i, j] = s


@numba.njit(cache=True)
def body_frames(q, joint_origins, link7_to_hand):
    """World frames (9, 4, 4) of bodies 0-8 at joint angles q (7,)."""
    F = np.empty((N_BODIES, 4, 4))
    F[0] = np.eye(4)
    tmp = np.empty((4, 4))
    rot = np.eye(4)
    for i in range(7):
        c, s = math.cos(q[i]), math.sin(q[i])
        rot[0, 0], rot[0, 1], rot[1, 0], rot[1, 1] = c, -s, s, c
        _mul(F[i], joint_origins[i], tmp)
        _mul(tmp, rot, F[i + 1])
    _mul(F[7], link7_to_hand, F[HAND])
    return F


@numba.njit(cache=True)
def spheres_in_world(F, body, local, radius):
    """Arm spheres (S, 4) = centre, radius in the base frame, for body frames F (9, 4, 4)."""
    n = body.shape[0]
    out = np.empty((n, 4))
    for s in range(n):
        T = F[body[s]]
        for a in range(3):
            out[s, a] = T[a, 0] * local[s, 0] + T[a, 1] * local[s, 1] + T[a, 2] * local[s, 2]
            out[s, a] += T[a, 3]
        out[s, 3] = radius[s]
    return out


@numba.njit(cache=True)
def point_jacobian(F, body, p):
    """Translational Jacobian (3, 7) of a point p (3,) fixed to `body`, world frame: column j
    is z_j x (p - o_j) for the joints that move the body."""
    J = np.zeros((3, 7))
    last = min(body, 7)
    for j in range(last):
        z0, z1, z2 = F[j + 1, 0, 2], F[j + 1, 1, 2], F[j + 1, 2, 2]
        r0, r1, r2 = p[0] - F[j + 1, 0, 3], p[1] - F[j + 1, 1, 3], p[2] - F[j + 1, 2, 3]
        J[0, j] = z1 * r2 - z2 * r1
        J[1, j] = z2 * r0 - z0 * r2
        J[2, j] = z0 * r1 - z1 * r0
    return J


@numba.njit(cache=True)
def ee_point(F, ee_local):
    T = F[HAND]
    out = np.empty(3)
    for a in range(3):
        out[a] = T[a, 0] * ee_local[0] + T[a, 1] * ee_local[1] + T[a, 2] * ee_local[2] + T[a, 3]
    return out


@numba.njit(cache=True, inline="always")
def _frames_ee_jacobian(q, joint_origins, link7_to_hand, ee_local):
    """At q (7,): the body frames (9, 4, 4), the end-effector point (3,) and its
    translational Jacobian (3, 7)."""
    F = body_frames(q, joint_origins, link7_to_hand)
    ee = ee_point(F, ee_local)
    return F, ee, point_jacobian(F, HAND, ee)


@numba.njit(cache=True, inline="always")
def _cells_within(x, reach, grid):
    """The grid cells (index ranges lo0, lo1, lo2, hi0, hi1, hi2, inclusive) that can hold
    an obstacle centre within `reach` of the point x (3,)."""
    return cells_within(x, reach, grid[4], grid[5], grid[6])


CELL_MARGIN = 1e-6  # m: far above the rounding of a bound against a centre distance


@numba.njit(cache=True, inline="always")
def _beyond(x, reach, grid):
    """True when no obstacle sphere's surface can lie within reach of the point x (3,): x is
    in a grid cell whose floor (VoxelGrid.floor: a lower bound on the distance from any point
    of the cell to any sphere's surface) is at least reach. Outside the grid: False."""
    grid_lo, dims, cell_size, floor = grid[4], grid[5], grid[6], grid[8]
    i0 = int(math.floor((x[0] - grid_lo[0]) / cell_size))
    i1 = int(math.floor((x[1] - grid_lo[1]) / cell_size))
    i2 = int(math.floor((x[2] - grid_lo[2]) / cell_size))
    if i0 < 0 or i1 < 0 or i2 < 0 or i0 >= dims[0] or i1 >= dims[1] or i2 >= dims[2]:
        return False
    return floor[(i0 * dims[1] + i1) * dims[2] + i2] >= reach + CELL_MARGIN


@numba.njit(cache=True)
def cell_floors(cell_box, grid_lo, dims, cell_size):
    """(C,): for each grid cell, the smallest distance from its box to the bounding box of
    any cell's spheres (cell_box (C, 6): lo, hi; empty cells inf), a lower bound on the
    distance from any point of the cell to any sphere's surface (a sphere lies in its box)."""
    n = dims[0] * dims[1] * dims[2]
    full = np.flatnonzero(cell_box[:, 0] <= cell_box[:, 3])
    floor = np.full(n, np.inf)
    for c in range(n):
        i0, rest = c // (dims[1] * dims[2]), c % (dims[1] * dims[2])
        i1, i2 = rest // dims[2], rest % dims[2]
        lo0, lo1, lo2 = (
            grid_lo[0] + i0 * cell_size,
            grid_lo[1] + i1 * cell_size,
            grid_lo[2] + i2 * cell_size,
        )
        best = np.inf
        for k in full:
            b = cell_box[k]
            g = _interval_gap(lo0, lo0 + cell_size, b[0], b[3]) ** 2
            g += _interval_gap(lo1, lo1 + cell_size, b[1], b[4]) ** 2
            g += _interval_gap(lo2, lo2 + cell_size, b[2], b[5]) ** 2
            best = min(best, g)
        floor[c] = math.sqrt(best)
    return floor


@numba.njit(cache=True, inline="always")
def _interval_gap(a_lo, a_hi, b_lo, b_hi):
    """The gap between the intervals [a_lo, a_hi] and [b_lo, b_hi] (0 where they overlap)."""
    return max(0.0, max(b_lo - a_hi, a_lo - b_hi))


@numba.njit(cache=True)
def sphere_clearances(arm, grid, horizon):
    """Per arm sphere (S,): clearance to the nearest obstacle sphere, capped at horizon.
    arm (S, 4)."""
    centres, radii, cell_start, cell_order, grid_lo, dims, cell_size, rmax, _ = grid
    n = arm.shape[0]
    clear = np.full(n, horizon)
    if centres.shape[0] == 0:
        return clear
    for s in range(n):
        x0, x1, x2, r = arm[s, 0], arm[s, 1], arm[s, 2], arm[s, 3]
        lo0, lo1, lo2, hi0, hi1, hi2 = _cells_within(arm[s], horizon + r + rmax, grid)
        best = clear[s]
        if _beyond(arm[s], horizon + r, grid):
            continue
        for ix in range(lo0, hi0 + 1):
            for iy in range(lo1, hi1 + 1):
                for iz in range(lo2, hi2 + 1):
                    cell = (ix * dims[1] + iy) * dims[2] + iz
                    for slot in range(cell_start[cell], cell_start[cell + 1]):
                        j = cell_order[slot]
                        dx, dy, dz = centres[j, 0] - x0, centres[j, 1] - x1, centres[j, 2] - x2
                        d = math.sqrt(dx * dx + dy * dy + dz * dz) - r - radii[j]
                        best = min(best, d)
        clear[s] = best
    return clear


@numba.njit(cache=True)
def path_check(q_path, grid, step, joint_reach, joint_origins, link7_to_hand, model, fine):
    """Dense check of a joint path (T, 7): each segment is cut so that no sphere moves more
    than `step` (bound: sum_j |dq_j| * reach_j). model and fine are sphere models (body
    (S,), local (S, 3), radius (S,)); fine may be empty. Both cover every link mesh, so a
    body clear under either is clear: where a body of `model` touches, its `fine` spheres
    are consulted and the body's clearance is the larger of the two. Returns the minimum
    clearance, the index of the first waypoint segment with contact (-1: none), the body in
    first contact and the fraction along that segment."""
    body, local, radius = model
    has_fine = fine[0].shape[0] > 0
    min_clear = np.inf
    first_seg, first_body, first_frac = -1, -1, 0.0
    per_body = np.empty(N_BODIES)
    n = q_path.shape[0]
    for k in range(max(n - 1, 1)):
        a = q_path[k]
        b = q_path[k + 1] if n > 1 else a
        bound = 0.0
        for j in range(7):
            bound += abs(b[j] - a[j]) * joint_reach[j]
        pieces = max(1, int(math.ceil(bound / step)))
        start = 0 if k == 0 else 1
        for i in range(start, pieces + 1):
            f = i / pieces
            q = a + f * (b - a)
            F = body_frames(q, joint_origins, link7_to_hand)
            clear = sphere_clearances(spheres_in_world(F, body, local, radius), grid, FAR)
            per_body[:] = np.inf
            for s in range(clear.shape[0]):
                per_body[body[s]] = min(per_body[body[s]], clear[s])
            for bb in range(N_BODIES):
                if per_body[bb] <= 0.0 and has_fine:
                    per_body[bb] = max(per_body[bb], _body_clearance(F, bb, fine, grid))
                if per_body[bb] < min_clear:
                    min_clear = per_body[bb]
                if per_body[bb] <= 0.0 and first_seg < 0:
                    first_seg, first_body, first_frac = k, bb, f
            if n == 1:
                break
    return min_clear, first_seg, first_body, first_frac


@numba.njit(cache=True)
def _body_clearance(F, which, model, grid):
    """The clearance of body `which` under the sphere model (body, local, radius)."""
    body, local, radius = model
    rows = np.flatnonzero(body == which)
    if rows.shape[0] == 0:
        return -np.inf
    arm = spheres_in_world(F, body[rows], local[rows], radius[rows])
    return sphere_clearances(arm, grid, FAR).min()


def frames(q: np.ndarray) -> np.ndarray:
    """Body frames (9, 4, 4) at q (7,)."""
    return body_frames(np.asarray(q, float), JOINT_ORIGINS, LINK7_TO_HAND)


def arm_spheres(q: np.ndarray) -> np.ndarray:
    """The sphere model (S, 4) at q (7,), base frame."""
    return spheres_in_world(frames(q), SPHERE_BODY, SPHERE_LOCAL, SPHERE_RADIUS)


def base_clearance(point: np.ndarray) -> float:
    """Distance (m) from a point (3,) to the volume that the Panda's base (link0) and first
    link (link1) sweep as joint 1 turns: negative inside. Those two bodies move with no
    other joint, so no pose takes them out of the way of a goal there."""
    spheres = arm_spheres(np.zeros(7))[SPHERE_BODY <= 1]
    rho_s = np.hypot(spheres[:, 0], spheres[:, 1])
    rho_p = math.hypot(point[0], point[1])
    return float(np.min(np.hypot(rho_p - rho_s, point[2] - spheres[:, 2]) - spheres[:, 3]))


def ee_position(q: np.ndarray) -> np.ndarray:
    """The end-effector point (3,) at q (7,)."""
    return ee_point(frames(q), EE_IN_HAND)


def ee_jacobian(q: np.ndarray) -> np.ndarray:
    """Translational Jacobian (3, 7) of the end-effector point at q."""
    F = frames(q)
    return point_jacobian(F, HAND, ee_point(F, EE_IN_HAND))


@numba.njit(cache=True)
def surface_normals(arm, grid, horizon, tau):
    """Per arm sphere (S,): clearance to the nearest obstacle sphere (capped at horizon) and
    the unit normal (S, 3) of the obstacle surface there: the mean of the directions from
    the obstacle spheres within horizon to the arm sphere, weighted exp(-(d - d_min) / tau).
    A wall of voxel spheres then pushes along its normal, not towards the one bump nearest,
    so an arm sliding along it does not run into the next bump."""
    centres, radii, cell_start, cell_order, grid_lo, dims, cell_size, rmax, _ = grid
    n = arm.shape[0]
    clear = np.full(n, horizon)
    normals = np.zeros((n, 3))
    if centres.shape[0] == 0:
        return clear, normals
    for s in range(n):
        x0, x1, x2, r = arm[s, 0], arm[s, 1], arm[s, 2], arm[s, 3]
        lo0, lo1, lo2, hi0, hi1, hi2 = _cells_within(arm[s], horizon + r + rmax, grid)
        # One pass: the weights are kept relative to the smallest distance seen so far.
        best = horizon
        m0 = m1 = m2 = 0.0
        if _beyond(arm[s], horizon + r, grid):
            continue
        for ix in range(lo0, hi0 + 1):
            for iy in range(lo1, hi1 + 1):
                for iz in range(lo2, hi2 + 1):
                    cell = (ix * dims[1] + iy) * dims[2] + iz
                    for slot in range(cell_start[cell], cell_start[cell + 1]):
                        j = cell_order[slot]
                        dx, dy, dz = x0 - centres[j, 0], x1 - centres[j, 1], x2 - centres[j, 2]
                        dc = math.sqrt(dx * dx + dy * dy + dz * dz)
                        d = dc - r - radii[j]
                        if d >= horizon:
                            continue
                        if d < best:
                            shrink = math.exp(-(best - d) / tau)
                            m0, m1, m2 = m0 * shrink, m1 * shrink, m2 * shrink
                            best = d
                        w = math.exp(-(d - best) / tau) / max(dc, 1e-9)
                        m0 += w * dx
                        m1 += w * dy
                        m2 += w * dz
        clear[s] = best
        norm = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
        if norm > 0.0:
            normals[s, 0], normals[s, 1], normals[s, 2] = m0 / norm, m1 / norm, m2 / norm
    return clear, normals


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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


@numba.njit(cache=True, inline="always")
def _dampers(F, grid, avoid, model):
    """dampers_at for avoid (3,) = influence, stop, approach and a sphere model."""
    body, local, radius = model
    return dampers_at(F, grid, avoid[0], avoid[1], avoid[2], body, local, radius)


@numba.njit(cache=True)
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


@numba.njit(cache=True)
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
            F, ee, J = _frames_ee_jacobian(q, joint_origins, link7_to_hand, ee_local)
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


# ------------------------------------------------------------ the rollout's tracking step
# Primitive kinds as in cfplan/core/geometry.py (BOX, SPHERE, CYLINDER); the distance is
# written here again because numba's cache would not see a change in another file's kernel.
_BOX, _SPHERE, _CYLINDER = 0, 1, 2
# A simulator's contact test on the link meshes need only run where the arm's sphere model
# comes this close to a true primitive: the spheres cover every mesh. Along rollouts on 40
# mixed test scenes the spheres' distance never exceeded the meshes' (0.18 mm below at the
# closest) and every PyBullet contact had the spheres 4 mm or more inside
# (tests/sim/test_rollout.py holds the rule on random poses round a slab).
CONTACT_SCREEN = 0.01  # m


def primitive_args(prims: Primitives) -> tuple:
    """Primitives as arm_primitive_clearance takes them: kind (P,), centre (P, 3), rotation
    (P, 3, 3) of each primitive's frame in the base frame, size (P, 3)."""
    return (
        np.ascontiguousarray(prims.kind, np.int64),
        np.ascontiguousarray(prims.position, float),
        np.ascontiguousarray(quat_to_matrix(prims.quaternion).reshape(-1, 3, 3)),
        np.ascontiguousarray(prims.size, float),
    )


def primitive_clearance(q: np.ndarray, primitives: tuple) -> float:
    """The arm's sphere model at q (7,) to primitives (primitive_args), surface to surface."""
    return float(arm_primitive_clearance(arm_spheres(q), primitives))


@numba.njit(cache=True, inline="always")
def _primitive_distance(p, kind, centre, rot, size):
    """Signed distance from p (3,) to one primitive's surface (< 0 inside); rot (3, 3)
    turns the primitive's frame into the base frame."""
    d0, d1, d2 = p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]
    x = rot[0, 0] * d0 + rot[1, 0] * d1 + rot[2, 0] * d2
    y = rot[0, 1] * d0 + rot[1, 1] * d1 + rot[2, 1] * d2
    z = rot[0, 2] * d0 + rot[1, 2] * d1 + rot[2, 2] * d2
    if kind == _SPHERE:
        return math.sqrt(x * x + y * y + z * z) - size[0]
    if kind == _BOX:
        qx, qy, qz = abs(x) - size[0], abs(y) - size[1], abs(z) - size[2]
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0)
    radial = math.sqrt(x * x + y * y) - size[0]
    axial = abs(z) - size[1]
    o0, o1 = max(radial, 0.0), max(axial, 0.0)
    return math.sqrt(o0 * o0 + o1 * o1) + min(max(radial, axial), 0.0)


@numba.njit(cache=True)
def arm_primitive_clearance(arm, primitives):
    """The smallest distance from the arm spheres (S, 4) to primitives (kind (P,), centre
    (P, 3), rotation (P, 3, 3), size (P, 3)), surface to surface (inf: no primitives)."""
    kinds, centres, rots, sizes = primitives
    best = np.inf
    for s in range(arm.shape[0]):
        for k in range(kinds.shape[0]):
            d = _primitive_distance(arm[s], kinds[k], centres[k], rots[k], sizes[k]) - arm[s, 3]
            best = min(best, d)
    return best


@numba.njit(cache=True)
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
    F, ee, J = _frames_ee_jacobian(q, joint_origins, link7_to_hand, ee_local)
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


@numba.njit(cache=True)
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
        qs[i] = q
        ees[i] = ee_point(F, ee_local)
        near[i] = arm_primitive_clearance(spheres_in_world(F, body, local, radius), primitives)
    return qs, ees, near


@numba.njit(cache=True)
def _sigma_min(q, joint_origins, link7_to_hand, ee_local):
    _, S, _ = np.linalg.svd(_frames_ee_jacobian(q, joint_origins, link7_to_hand, ee_local)[2])
    return S[2]


@numba.njit(cache=True)
def manipulability_force(q, threshold, probe, arm):
    """lambda * w_min (3,), the unscaled manipulability force at q (7,) (the numba form of
    cfplan/planner/manipulability.py on the end-effector Jacobian): w_min, the left singular
    vector of sigma_min, signed the way a probe-metre motion raises sigma_min; lambda rises
    from 0 at sigma_min = threshold to 1 at a singular pose. arm as in tracking_step."""
    joint_origins, link7_to_hand, _, ee_local = arm
    J = _frames_ee_jacobian(q, joint_origins, link7_to_hand, ee_local)[2]
    U, S, _ = np.linalg.svd(J)
    sigma = S[2]
    out = np.zeros(3)
    if sigma >= threshold:
        return out
    w = U[:, 2].copy()
    dq = np.linalg.pinv(J) @ (probe * w)
    plus = _sigma_min(q + dq, joint_origins, link7_to_hand, ee_local)
    minus = _sigma_min(q - dq, joint_origins, link7_to_hand, ee_local)
    lam = max(0.0, 1.0 - sigma / threshold)
    sign = 1.0 if plus >= minus else -1.0
    for k in range(3):
        out[k] = lam * sign * w[k]
    return out
