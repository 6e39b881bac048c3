"""The simulated depth camera: intrinsics, OpenGL matrices, metric depth and robot masking."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cfplan.config import CameraConfig
from cfplan.core.geometry import look_at
from cfplan.sim.world import SimWorld

# OpenGL cameras look down -z with y up; the optical frame looks down +z with y down.
_GL_FROM_OPTICAL = np.diag([1.0, -1.0, -1.0, 1.0])


@dataclass(frozen=True)
class CameraImage:
    """One rendered view: rgb (H, W, 3) uint8, depth (H, W) float32 metres (0 = no return),
    body (H, W) int (PyBullet body id per pixel, -1 for background)."""

    rgb: np.ndarray
    depth: np.ndarray
    body: np.ndarray


@dataclass(frozen=True)
class Camera:
    """Pinhole intrinsics K (3, 3) with pixel centres at integer coordinates, and the pose."""

    width: int
    height: int
    K: np.ndarray
    base_T_camera: np.ndarray
    near: float
    far: float

    @staticmethod
    def from_config(
        cfg: CameraConfig,
        rng: np.random.Generator | None = None,
        view: tuple[np.ndarray, float] | None = None,
        goal: np.ndarray | None = None,
    ) -> Camera:
        """The configured camera: at cfg.eye (placement fixed), or with placement shell a pose
        drawn from rng round cfg.target, or round view = (focus (3,), azimuth rad) if given
        (a workcell's); placement shoulder: behind the robot looking at `goal` (3,).
        Placement auto: shell round `view` if given, else fixed."""
        fy = (cfg.height / 2.0) / np.tan(np.deg2rad(cfg.fov_deg) / 2.0)
        K = np.array(
            [[fy, 0.0, (cfg.width - 1) / 2.0], [0.0, fy, (cfg.height - 1) / 2.0], [0, 0, 1]]
        )
        if cfg.placement == "fixed" or (cfg.placement == "auto" and view is None):
            T = look_at(cfg.eye, cfg.target, cfg.up)
        elif cfg.placement == "shoulder":
            if rng is None or goal is None:
                raise ValueError("a shoulder camera needs a random generator and the goal")
            T = shoulder_pose(cfg, rng, np.asarray(goal, float))
        else:
            if rng is None:
                raise ValueError("a camera on a shell needs a random generator")
            T = shell_pose(cfg, rng, view)
        return Camera(cfg.width, cfg.height, K, T, cfg.near, cfg.far)

    @staticmethod
    def from_record(width: int, height: int, K, base_T_camera, near: float, far: float):
        """The camera a stored scene was rendered with."""
        return Camera(width, height, np.asarray(K, float), np.asarray(base_T_camera), near, far)

    def view_matrix(self) -> np.ndarray:
        """OpenGL view matrix (4, 4), column-vector convention."""
        return np.linalg.inv(self.base_T_camera @ _GL_FROM_OPTICAL)

    def projection_matrix(self) -> np.ndarray:
        """OpenGL projection (4, 4) reproducing K exactly (principal point offsets included)."""
        W, H, n, f = self.width, self.height, self.near, self.far
        fx, fy = self.K[0, 0], self.K[1, 1]
        cx, cy = self.K[0, 2] + 0.5, self.K[1, 2] + 0.5  # continuous pixel coordinates
        return np.array(
            [
                [2 * fx / W, 0.0, 1 - 2 * cx / W, 0.0],
                [0.0, 2 * fy / H, 2 * cy / H - 1, 0.0],
                [0.0, 0.0, -(f + n) / (f - n), -2 * f * n / (f - n)],
                [0.0, 0.0, -1.0, 0.0],
            ]
        )

    def render(self, world: SimWorld) -> CameraImage:
        rgb, buffer, body = world.render(
            self.view_matrix(), self.projection_matrix(), self.width, self.height
        )
        depth = buffer_to_metric_depth(buffer, self.near, self.far)
        depth[body < 0] = 0.0  # background: no return, like a real sensor
        return CameraImage(rgb, depth, body)


def shell_pose(
    cfg: CameraConfig, rng: np.random.Generator, view: tuple[np.ndarray, float] | None = None
) -> np.ndarray:
    """base_T_camera (4, 4) on a shell (see CameraConfig), looking at its centre moved by a
    uniform jitter of up to cfg.target_jitter per axis. The shell is centred on cfg.target
    with azimuths from the base x axis, or on view = (focus (3,), azimuth rad) with azimuths
    in cfg.shell_cell_azimuth_deg from that azimuth (a workcell's: the robot's side)."""
    distance = rng.uniform(*cfg.shell_distance)
    if view is None:
        target, azimuth = (
            np.asarray(cfg.target, float),
            np.deg2rad(rng.uniform(*cfg.shell_azimuth_deg)),
        )
    else:
        target = np.asarray(view[0], float)
        azimuth = view[1] + np.deg2rad(rng.uniform(*cfg.shell_cell_azimuth_deg))
    elevation = np.deg2rad(rng.uniform(*cfg.shell_elevation_deg))
    direction = np.array(
        [
            np.cos(elevation) * np.cos(azimuth),
            np.cos(elevation) * np.sin(azimuth),
            np.sin(elevation),
        ]
    )
    look = target + rng.uniform(-cfg.target_jitter, cfg.target_jitter, 3)
    return look_at(target + distance * direction, look, cfg.up)


def shoulder_pose(cfg: CameraConfig, rng: np.random.Generator, goal: np.ndarray) -> np.ndarray:
    """base_T_camera (4, 4) above and behind the robot's base (cfg.shoulder_*), looking at
    the goal moved by a uniform jitter of up to cfg.target_jitter per axis: the arm at its
    start pose stands between the camera and the cell."""
    azimuth = math.atan2(goal[1], goal[0]) + np.deg2rad(rng.uniform(*cfg.shoulder_azimuth_deg))
    distance = rng.uniform(*cfg.shoulder_distance)
    eye = np.array(
        [
            distance * math.cos(azimuth),
            distance * math.sin(azimuth),
            rng.uniform(*cfg.shoulder_height),
        ]
    )
    look = goal + rng.uniform(-cfg.target_jitter, cfg.target_jitter, 3)
    return look_at(eye, look, cfg.up)


def buffer_to_metric_depth(buffer: np.ndarray, near: float, far: float) -> np.ndarray:
    """OpenGL depth buffer values (H, W) in [0, 1] -> z-depth in metres (H, W) float32."""
    b = buffer.astype(np.float64)
    return (far * near / (far - (far - near) * b)).astype(np.float32)
