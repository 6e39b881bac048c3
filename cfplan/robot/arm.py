"""The Panda without a simulator: the numba kinematic model behind the interface the rollout
loop drives (set_q, ee_position, jacobian, joint limits, contact), and the arm's silhouette
in a camera image from its sphere model.

`plan --depth` and `cfplan.DepthPlanner` plan with this arm: the voxels are the only
geometry they know, so there is nothing for a physics engine to check, and not starting one
saves most of a second per process.
"""

from __future__ import annotations

import numpy as np

from cfplan.core.jit import kernel
from cfplan.robot import kinematics as kin
from cfplan.robot.panda import PLAN_Q_LOWER, PLAN_Q_UPPER


class KinematicArm:
    """A Panda holding joint angles q (7,), its end effector and Jacobian from the numba
    model (equal to PyBullet's to 1e-6 m, tests/robot/test_kinematics.py). It holds no
    obstacles, so in_contact() is False: the whole-arm check against what was perceived is
    the caller's (robot.distance.check_path)."""

    q_lower = PLAN_Q_LOWER
    q_upper = PLAN_Q_UPPER
    holds_obstacles = False  # nothing to test contacts against

    def __init__(self) -> None:
        self.q = np.zeros(7)

    def set_q(self, q: np.ndarray) -> None:
        self.q = np.asarray(q, float).copy()

    def ee_position(self) -> np.ndarray:
        return kin.ee_position(self.q)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The translational Jacobian (3, 7) of the end-effector point at q (7,)."""
        return kin.ee_jacobian(np.asarray(q, float))

    def in_contact(self) -> bool:
        return False

    def contact_at(self, q: np.ndarray) -> bool:
        return False

    def close(self) -> None:
        pass


def sphere_silhouette(
    q: np.ndarray, K: np.ndarray, base_T_camera: np.ndarray, width: int, height: int
) -> np.ndarray:
    """Depth (H, W) of the arm's sphere model at q (7,) as the camera (K (3, 3), optical
    frame base_T_camera (4, 4)) sees it: the nearest sphere front where a sphere covers the
    pixel, inf elsewhere. Each sphere is drawn as the disc of radius f r / (z - r), which
    holds its true outline (the model itself covers every link mesh)."""
    return sphere_depth_range(q, K, base_T_camera, width, height)[0]


def sphere_depth_range(
    q: np.ndarray, K: np.ndarray, base_T_camera: np.ndarray, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """(front, back) (H, W): the depths between which the arm's sphere model at q lies on
    each pixel's ray (front: the nearest sphere front z - r, back: the farthest sphere back
    z + r, of the spheres whose disc covers the pixel); inf and -inf where none does. Any
    surface of the arm a pixel sees lies in [front, back]."""
    spheres = kin.arm_spheres(q)
    camera_T_base = np.linalg.inv(base_T_camera)
    centres = spheres[:, :3] @ camera_T_base[:3, :3].T + camera_T_base[:3, 3]
    front = np.full((height, width), np.inf)
    back = np.full((height, width), -np.inf)
    K = np.asarray(K, np.float64)
    _draw_spheres(np.ascontiguousarray(centres), spheres[:, 3].copy(), K, front, back)
    return front, back


@kernel
def _draw_spheres(centres, radii, K, depth, back):
    """Each sphere (centre in the camera frame, radius) as the disc of radius f r / (z - r)
    round its projected centre: the nearest front into depth, the farthest back into back."""
    height, width = depth.shape
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    for s in range(centres.shape[0]):
        x, y, z, r = centres[s, 0], centres[s, 1], centres[s, 2], radii[s]
        front = z - r
        if front <= 1e-3:  # at or behind the camera: not in the image
            continue
        u, v = fx * x / z + cx, fy * y / z + cy
        ru, rv = fx * r / front, fy * r / front
        u0, u1 = max(int(np.floor(u - ru)), 0), min(int(np.ceil(u + ru)), width - 1)
        v0, v1 = max(int(np.floor(v - rv)), 0), min(int(np.ceil(v + rv)), height - 1)
        for vv in range(v0, v1 + 1):
            for uu in range(u0, u1 + 1):
                if ((uu - u) / ru) ** 2 + ((vv - v) / rv) ** 2 <= 1.0:
                    depth[vv, uu] = min(depth[vv, uu], front)
                    back[vv, uu] = max(back[vv, uu], z + r)
