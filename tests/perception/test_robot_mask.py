"""The robot mask removes only the robot: a pixel is the arm where its measured depth agrees
with the arm model's there; surfaces in front of the arm and surfaces seen past its
outline stay in the scene."""

import numpy as np

from cfplan.perception.robot_mask import DEPTH_NOISE, ROBOT_MASK_MARGIN, robot_mask
from cfplan.robot import kinematics as kin
from cfplan.robot.arm import sphere_depth_range
from cfplan.storage.camera import read_camera
from tests.conftest import ROOT

Q = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])


def _setup():
    camera = read_camera(ROOT / "cfplan" / "assets" / "examples" / "camera_0.yaml")
    front, back = sphere_depth_range(Q, camera.K, camera.base_T_camera, 640, 480)
    return camera, front, back


def test_the_arm_itself_is_masked_and_a_wall_behind_its_outline_is_kept():
    camera, front, back = _setup()
    arm = np.isfinite(front)
    wall = np.nanmax(np.where(arm, back, np.nan)) + 0.3  # a wall 30 cm behind the whole arm
    depth = np.where(arm, front, wall).astype(np.float32)
    mask = robot_mask(camera, Q, depth)
    assert mask[arm].all()  # every pixel that shows the arm
    ring = ~arm & robot_mask(camera, Q)  # the margin round the outline: the wall there
    assert ring.sum() > 1000 and not mask[ring].any()


def test_a_surface_in_front_of_the_arm_and_one_seen_through_its_outline_stay():
    camera, front, back = _setup()
    arm = np.isfinite(front)
    rows = np.flatnonzero(arm.any(axis=1))
    band = np.zeros_like(arm)
    band[rows[len(rows) // 2] - 5 : rows[len(rows) // 2] + 5] = True  # a bar across the arm
    depth = np.where(arm, front, 0.0)
    nearest = np.nanmin(np.where(arm, front, np.nan))
    in_front = band & arm
    depth[in_front] = nearest - 2 * DEPTH_NOISE  # a bar between the camera and the arm
    mask = robot_mask(camera, Q, depth.astype(np.float32))
    assert in_front.sum() > 50 and not mask[in_front].any()
    # seen past the arm: inside the silhouette's margin but far beyond every sphere back
    depth2 = np.where(arm, front, 0.0)
    past = ~arm & robot_mask(camera, Q)
    depth2[past] = np.nanmax(np.where(arm, back, np.nan)) + 2 * DEPTH_NOISE
    assert not robot_mask(camera, Q, depth2.astype(np.float32))[past].any()
    assert ROBOT_MASK_MARGIN > 0


def test_a_sphere_off_the_axis_covers_every_pixel_whose_ray_meets_it():
    """The arm's spheres near the image's edge: every pixel whose ray through its centre
    meets the sphere is drawn (a disc round the projected centre misses the outer side of
    the ellipse an off-axis sphere projects to), and no pixel whose ray misses it."""
    camera = read_camera(ROOT / "cfplan" / "assets" / "examples" / "camera_0.yaml")
    K, T = camera.K, camera.base_T_camera
    u, v = np.meshgrid(np.arange(640), np.arange(480))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones(u.shape)], -1)
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    rng = np.random.default_rng(3)
    missed_by_disc = 0
    for _ in range(6):
        q = rng.uniform(-1.5, 1.5, 7)
        front, _ = sphere_depth_range(q, K, T, 640, 480)
        spheres = kin.arm_spheres(q)
        centres = (spheres[:, :3] - T[:3, 3]) @ T[:3, :3]  # camera frame
        hit = np.zeros((480, 640), bool)
        disc = np.zeros((480, 640), bool)
        for (x, y, z), r in zip(centres, spheres[:, 3], strict=True):
            if z - r <= 1e-3:
                continue
            along = rays @ np.array([x, y, z])
            hit |= (x * x + y * y + z * z - along**2 <= r * r) & (along > 0)
            pu, pv = K[0, 0] * x / z + K[0, 2], K[1, 1] * y / z + K[1, 2]
            radius = K[0, 0] * r / (z - r)
            disc |= (u - pu) ** 2 + (v - pv) ** 2 <= radius**2
        drawn = np.isfinite(front)
        assert (drawn == hit).mean() > 0.9999 and hit[~drawn].sum() <= 2  # rounding at rims
        missed_by_disc += int((hit & ~disc).sum())
    assert missed_by_disc > 100  # the case the disc got wrong occurs in these poses
