"""The Panda without a simulator: the numba kinematic model behind the interface the rollout
loop drives (set_q, ee_position, jacobian, joint limits, contact), and the arm's silhouette
in a camera image from its sphere model.

`plan --depth` and `cfplan.DepthPlanner` plan with this arm: the voxels are the only
geometry they know, so there is nothing for a physics engine to check, and not starting one
saves most of a second per process.
"""

from __future__ import annotations

import math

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
    pixel, inf elsewhere. Each sphere covers exactly the pixels whose ray meets it (the
    model itself covers every link mesh)."""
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
    """Each sphere (centre in the camera frame, radius) drawn on the pixels whose ray
    through the pixel centre meets it: the nearest front z - r into depth, the farthest
    back z + r into back. Off the optical axis a sphere's image is an ellipse stretched
    away from the image centre, wider than the disc of radius f r / (z - r) round the
    projected centre that was drawn before (it left 44 returns of link 5 at an image's
    edge outside the robot mask: a phantom obstacle on the arm that held the closed loop
    stopped): the pixels are bounded by the sphere's tangent planes through the camera's
    axes, and each is tested exactly."""
    height, width = depth.shape
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    for s in range(centres.shape[0]):
        x, y, z, r = centres[s, 0], centres[s, 1], centres[s, 2], radii[s]
        if z - r <= 1e-3:  # at or behind the camera: not in the image
            continue
        u0, u1 = _tangent_span(x, z, r, fx, cx, width)
        v0, v1 = _tangent_span(y, z, r, fy, cy, height)
        c2 = x * x + y * y + z * z
        for vv in range(v0, v1 + 1):
            dy = (vv - cy) / fy
            for uu in range(u0, u1 + 1):
                dx = (uu - cx) / fx
                along = dx * x + dy * y + z  # d . c with d = (dx, dy, 1)
                if c2 - along * along / (dx * dx + dy * dy + 1.0) <= r * r:
                    depth[vv, uu] = min(depth[vv, uu], z - r)
                    back[vv, uu] = max(back[vv, uu], z + r)


@kernel
def _tangent_span(a, z, r, f, c, size):
    """The pixels (first, last) between the two planes through the camera's axis that touch
    the sphere of radius r at lateral offset a and depth z (z > r), on an axis of size
    pixels with focal length f and principal point c."""
    middle, half = math.atan2(a, z), math.asin(r / math.sqrt(a * a + z * z))
    lo, hi = middle - half, middle + half
    first = 0 if lo <= -0.5 * math.pi else int(math.floor(f * math.tan(lo) + c))
    last = size - 1 if hi >= 0.5 * math.pi else int(math.ceil(f * math.tan(hi) + c))
    return max(first, 0), min(last, size - 1)
