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

from cfplan.robot.sphere_table import SPHERES

N_BODIES = 9
HAND = 8
NO_OBSTACLE = -1
FAR = 0.25  # m: clearances are reported up to this distance (beyond: as FAR)


def _origin(xyz: tuple[float, float, float], rpy: tuple[float, float, float]) -> np.ndarray:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = xyz
    return T


_HALF_PI = 1.57079632679  # as written in the URDF
# parent -> child at q = 0 for panda_joint1..7 (the URDF's <origin> of each joint)
JOINT_ORIGINS = np.stack(
    [
        _origin((0, 0, 0.333), (0, 0, 0)),
        _origin((0, 0, 0), (-_HALF_PI, 0, 0)),
        _origin((0, -0.316, 0), (_HALF_PI, 0, 0)),
        _origin((0.0825, 0, 0), (_HALF_PI, 0, 0)),
        _origin((-0.0825, 0.384, 0), (-_HALF_PI, 0, 0)),
        _origin((0, 0, 0), (_HALF_PI, 0, 0)),
        _origin((0.088, 0, 0), (_HALF_PI, 0, 0)),
    ]
)
# panda_link7 -> panda_hand: panda_joint8 (0.107 along z) then panda_hand_joint (-pi/4 about z)
LINK7_TO_HAND = _origin((0, 0, 0.107), (0, 0, 0)) @ _origin((0, 0, 0), (0, 0, -0.785398163397))
EE_IN_HAND = np.array([0.0, 0.0, 0.105])

SPHERE_TABLE = SPHERES
SPHERE_BODY = np.ascontiguousarray(SPHERES[:, 0].astype(np.int64))
SPHERE_LOCAL = np.ascontiguousarray(SPHERES[:, 1:4])
SPHERE_RADIUS = np.ascontiguousarray(SPHERES[:, 4])
N_SPHERES = len(SPHERES)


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


@numba.njit(cache=True)
def sphere_clearances(arm, grid, horizon):
    """Per arm sphere (S,): clearance to the nearest obstacle sphere (capped at horizon) and
    that obstacle's index (NO_OBSTACLE when none lies within horizon). arm (S, 4)."""
    centres, radii, cell_start, cell_order, grid_lo, dims, cell_size, rmax = grid
    n = arm.shape[0]
    clear = np.full(n, horizon)
    nearest = np.full(n, NO_OBSTACLE, np.int64)
    if centres.shape[0] == 0:
        return clear, nearest
    for s in range(n):
        x0, x1, x2, r = arm[s, 0], arm[s, 1], arm[s, 2], arm[s, 3]
        reach = horizon + r + rmax
        lo0 = max(int(math.floor((x0 - reach - grid_lo[0]) / cell_size)), 0)
        lo1 = max(int(math.floor((x1 - reach - grid_lo[1]) / cell_size)), 0)
        lo2 = max(int(math.floor((x2 - reach - grid_lo[2]) / cell_size)), 0)
        hi0 = min(int(math.floor((x0 + reach - grid_lo[0]) / cell_size)), dims[0] - 1)
        hi1 = min(int(math.floor((x1 + reach - grid_lo[1]) / cell_size)), dims[1] - 1)
        hi2 = min(int(math.floor((x2 + reach - grid_lo[2]) / cell_size)), dims[2] - 1)
        best, best_j = clear[s], NO_OBSTACLE
        for ix in range(lo0, hi0 + 1):
            for iy in range(lo1, hi1 + 1):
                for iz in range(lo2, hi2 + 1):
                    cell = (ix * dims[1] + iy) * dims[2] + iz
                    for slot in range(cell_start[cell], cell_start[cell + 1]):
                        j = cell_order[slot]
                        dx, dy, dz = centres[j, 0] - x0, centres[j, 1] - x1, centres[j, 2] - x2
                        d = math.sqrt(dx * dx + dy * dy + dz * dz) - r - radii[j]
                        if d < best:
                            best, best_j = d, j
        clear[s], nearest[s] = best, best_j
    return clear, nearest


@numba.njit(cache=True)
def path_check(q_path, grid, step, joint_reach, joint_origins, link7_to_hand, body, local, radius):
    """Dense check of a joint path (T, 7): each segment is cut so that no sphere moves more
    than `step` (bound: sum_j |dq_j| * reach_j). Returns the minimum clearance, the index of
    the first waypoint segment with contact (-1: none), the arm sphere in first contact and
    the fraction along that segment."""
    min_clear = np.inf
    first_seg, first_sphere, first_frac = -1, -1, 0.0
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
            arm = spheres_in_world(F, body, local, radius)
            clear, _ = sphere_clearances(arm, grid, FAR)
            for s in range(clear.shape[0]):
                if clear[s] < min_clear:
                    min_clear = clear[s]
                if clear[s] <= 0.0 and first_seg < 0:
                    first_seg, first_sphere, first_frac = k, s, f
            if n == 1:
                break
    return min_clear, first_seg, first_sphere, first_frac


def frames(q: np.ndarray) -> np.ndarray:
    """Body frames (9, 4, 4) at q (7,)."""
    return body_frames(np.asarray(q, float), JOINT_ORIGINS, LINK7_TO_HAND)


def arm_spheres(q: np.ndarray) -> np.ndarray:
    """The sphere model (S, 4) at q (7,), base frame."""
    return spheres_in_world(frames(q), SPHERE_BODY, SPHERE_LOCAL, SPHERE_RADIUS)


def ee_position(q: np.ndarray) -> np.ndarray:
    """The end-effector point (3,) at q (7,)."""
    return ee_point(frames(q), EE_IN_HAND)


def ee_jacobian(q: np.ndarray) -> np.ndarray:
    """Translational Jacobian (3, 7) of the end-effector point at q."""
    F = frames(q)
    return point_jacobian(F, HAND, ee_point(F, EE_IN_HAND))


@numba.njit(cache=True)
def avoidance_terms(
    q, grid, activation, full, speed, dt, weight, joint_origins, link7_to_hand, body, local, radius
):
    """The whole-arm avoidance task as least-squares terms (H (7, 7), g (7,), clearance).

    Every arm sphere within `activation` of an obstacle sphere contributes the row
    a = n^T J_s (n: unit vector from the nearest obstacle to the sphere, J_s: the sphere
    centre's Jacobian) with the wish a dq = alpha * speed * dt (move away), weighted by
    weight * alpha; alpha rises smoothly from 0 at `activation` to 1 at `full` (no chatter
    at the boundary). Added to the tracking terms J^T J, J^T e, the avoidance dominates the
    end-effector task wherever they conflict. Also returns the largest alpha and the arm's
    minimum clearance (capped at activation)."""
    F = body_frames(q, joint_origins, link7_to_hand)
    arm = spheres_in_world(F, body, local, radius)
    clear, nearest = sphere_clearances(arm, grid, activation)
    centres = grid[0]
    H = np.zeros((7, 7))
    g = np.zeros(7)
    span = max(activation - full, 1e-9)
    alpha_max = 0.0
    for s in range(arm.shape[0]):
        j = nearest[s]
        if j == NO_OBSTACLE or clear[s] >= activation:
            continue
        t = min(1.0, (activation - clear[s]) / span)
        alpha = t * t * (3.0 - 2.0 * t)  # smoothstep
        alpha_max = max(alpha_max, alpha)
        n = arm[s, :3] - centres[j]
        n /= max(math.sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]), 1e-9)
        Js = point_jacobian(F, body[s], arm[s, :3])
        a = n[0] * Js[0] + n[1] * Js[1] + n[2] * Js[2]
        w = weight * alpha
        want = alpha * speed * dt
        for r in range(7):
            g[r] += w * a[r] * want
            for c in range(7):
                H[r, c] += w * a[r] * a[c]
    return H, g, alpha_max, clear.min()
