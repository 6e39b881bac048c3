"""Panda forward kinematics, the sphere model and point Jacobians in numba (no simulator).

Frames follow pybullet_data's franka_panda/panda.urdf: body 0 is panda_link0 (the base,
at the origin of the base frame), bodies 1-7 are panda_link1..7 (joint i turns body i about
its own z axis), body 8 is panda_hand (panda_link8 turned by -pi/4; the fingers, held open,
are part of it). The end-effector point is panda_grasptarget, 0.105 m along the hand's z.
tests/robot/test_kinematics.py checks every frame against PyBullet to 1e-6 m.

The arm against obstacles is robot/clearance.py; the controller's step robot/tracking.py.
"""

from __future__ import annotations

import math

import numpy as np

from cfplan.core.jit import kernel
from cfplan.robot.panda import origin_transform
from cfplan.robot.sphere_table import SPHERES
from cfplan.robot.sphere_table_fine import SPHERES as FINE_SPHERES

N_BODIES = 9
HAND = 8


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
# opinion: 4 x the spheres, which stand off the hand by less (scripts/tools/fit_spheres.py --fine).
COARSE_MODEL = sphere_model(SPHERES)
FINE_MODEL = sphere_model(FINE_SPHERES)
SPHERE_BODY, SPHERE_LOCAL, SPHERE_RADIUS = COARSE_MODEL
N_SPHERES = len(SPHERES)
NO_MODEL = (np.zeros(0, np.int64), np.zeros((0, 3)), np.zeros(0))


@kernel
def _mul(A, B, out):
    for i in range(4):
        for j in range(4):
            s = 0.0
            for k in range(4):
                s += A[i, k] * B[k, j]
            out[i, j] = s


@kernel
def body_frames(q, joint_origins, link7_to_hand):
    """World frames (9, 4, 4) of bodies 0-8 at joint angles q (7,)."""
    F = np.empty((N_BODIES, 4, 4))
    F[0, :, :] = 0.0
    for i in range(4):
        F[0, i, i] = 1.0
    tmp = np.empty((4, 4))
    rot = np.eye(4)
    for i in range(7):
        c, s = math.cos(q[i]), math.sin(q[i])
        rot[0, 0], rot[0, 1], rot[1, 0], rot[1, 1] = c, -s, s, c
        _mul(F[i], joint_origins[i], tmp)
        _mul(tmp, rot, F[i + 1])
    _mul(F[7], link7_to_hand, F[HAND])
    return F


@kernel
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


@kernel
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


@kernel
def ee_point(F, ee_local):
    T = F[HAND]
    out = np.empty(3)
    for a in range(3):
        out[a] = T[a, 0] * ee_local[0] + T[a, 1] * ee_local[1] + T[a, 2] * ee_local[2] + T[a, 3]
    return out


@kernel
def frames_ee_jacobian(q, joint_origins, link7_to_hand, ee_local):
    """At q (7,): the body frames (9, 4, 4), the end-effector point (3,) and its
    translational Jacobian (3, 7)."""
    F = body_frames(q, joint_origins, link7_to_hand)
    ee = ee_point(F, ee_local)
    return F, ee, point_jacobian(F, HAND, ee)


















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




























@kernel
def _sigma_min(q, joint_origins, link7_to_hand, ee_local):
    _, S, _ = np.linalg.svd(frames_ee_jacobian(q, joint_origins, link7_to_hand, ee_local)[2])
    return S[2]


@kernel
def manipulability_force(q, threshold, probe, arm):
    """lambda * w_min (3,), the unscaled manipulability force at q (7,) (the numba form of
    cfplan/planner/manipulability.py on the end-effector Jacobian): w_min, the left singular
    vector of sigma_min, signed the way a probe-metre motion raises sigma_min; lambda rises
    from 0 at sigma_min = threshold to 1 at a singular pose. arm as in tracking_step."""
    joint_origins, link7_to_hand, _, ee_local = arm
    J = frames_ee_jacobian(q, joint_origins, link7_to_hand, ee_local)[2]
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
