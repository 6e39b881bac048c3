"""The robot in the camera's view: which pixels show the arm itself, and what the camera saw
of the workspace round it (perception.visibility with the arm masked). camera: anything with K
(3, 3), base_T_camera (4, 4), width and height (storage.camera.CameraFile, sim.camera.Camera).
Pure numpy/numba; no I/O."""

from __future__ import annotations

import numpy as np

from cfplan.config import Config
from cfplan.perception.depth import dilate_cross, minimum_filter_square
from cfplan.perception.visibility import VisibilityMap, behind_arm_depth, build_visibility
from cfplan.robot.arm import sphere_depth_range
from cfplan.robot.kinematics import arm_spheres

ROBOT_MASK_MARGIN = 4  # pixels added round the rendered robot silhouette
# m: measured this much nearer than the arm's nearest sphere front, or farther than its
# farthest sphere back, a pixel is no arm (depth noise of a structured-light sensor at 2 m)
DEPTH_NOISE = 0.03


def robot_mask(camera, start_q: np.ndarray, depth: np.ndarray | None = None) -> np.ndarray:
    """(H, W) True where the Panda at start_q is what the image shows: pixels of the
    silhouette of its sphere model plus a margin whose measured depth agrees with the arm,
    i.e. lies between the nearest sphere front and the farthest sphere back round the pixel
    (within the sensor's noise). A surface measured clearly in front of the arm (between
    camera and robot) or clearly beyond it (seen past the arm's outline) stays in the
    scene; a pixel with no return is masked (the arm may have absorbed it)."""
    front, back = sphere_depth_range(
        start_q, camera.K, camera.base_T_camera, camera.width, camera.height
    )
    mask = dilate_cross(np.isfinite(front), ROBOT_MASK_MARGIN)
    if depth is None or not mask.any():
        return mask
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    box = np.s_[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]  # the filters' work: here
    window = 2 * ROBOT_MASK_MARGIN + 1
    nearest = minimum_filter_square(front[box], window)
    farthest = -minimum_filter_square(-back[box], window)
    d = depth[box]
    agrees = (d <= 0) | ((d >= nearest - DEPTH_NOISE) & (d <= farthest + DEPTH_NOISE))
    out = np.zeros_like(mask)
    out[box] = mask[box] & agrees
    return out


def see(depth: np.ndarray, arm_pixels: np.ndarray, camera, start_q, cfg: Config) -> VisibilityMap:
    """The seen/free/unseen map of the image over perception.workspace, the arm at start_q
    masked (its pixels' rays carried on behind it with verify.behind_arm continue)."""
    pc = cfg.perception
    behind = None
    if cfg.verify.behind_arm == "continue":
        behind = behind_arm_depth(depth, arm_pixels, pc.ray_stride)
    return build_visibility(
        depth,
        arm_pixels,
        camera.K,
        camera.base_T_camera,
        pc.workspace.lo,
        pc.workspace.hi,
        pc.visibility_pitch,
        pc.max_depth,
        pc.ray_stride,
        behind,
        arm_spheres(start_q),
        pc.no_return == "free",
    )
