"""The robot, camera and perception sections."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from cfplan.config.checks import (
    BoxRegion,
    Problems,
    Range,
    Vec3,
    _check,
    _non_negative,
    _ordered,
    _parallel,
    _positive,
    _within,
)
from cfplan.constants import N_JOINTS
from cfplan.robot.panda import Q_LOWER, Q_UPPER

MAX_IMAGE_SIDE = 8192  # pixels; a renderer buffer beyond this is a typo, not a camera


@dataclass(frozen=True)
class RobotConfig:
    """The Panda: its home pose (the start of `plan --depth` unless --start-q is given, and
    the centre of the scenes' random starts)."""

    home_q: tuple[float, ...] = (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785)
    # every returned path is re-timed within the datasheet's velocity, acceleration and jerk
    # limits times this factor (robot.timing); the robot itself stops at 1.0
    limit_scale: float = 0.8

    def problems(self) -> Problems:
        out: Problems = []
        if len(self.home_q) != N_JOINTS:
            return [("home_q", f"must hold 7 joint angles, got {len(self.home_q)}")]
        inside = all(lo <= q <= hi for q, lo, hi in zip(self.home_q, Q_LOWER, Q_UPPER, strict=True))
        _check(out, inside, "home_q", "must lie within the Panda's joint limits")
        _check(out, 0 < self.limit_scale <= 1, "limit_scale", "must lie in (0, 1]")
        return out


@dataclass(frozen=True)
class CameraConfig:
    """A pinhole depth camera looking at the workspace (PyBullet's CPU renderer)."""

    width: int = 640
    height: int = 480
    fov_deg: float = 60.0
    near: float = 0.1
    far: float = 4.0
    eye: Vec3 = (1.8, 0.0, 1.3)
    target: Vec3 = (0.3, 0.0, 0.35)
    up: Vec3 = (0.0, 0.0, 1.0)
    # fixed: the paper's camera at eye, looking at target. shell: per scene a pose drawn on
    # a shell round target (distance, azimuth about z from the base x axis, elevation above
    # the horizontal), looking at target moved by up to target_jitter in each axis; for a
    # workcell the shell is centred on the cell, azimuths measured from the robot's side of
    # it (shell_cell_azimuth_deg). auto: fixed for the paper family, shell for workcells.
    placement: Literal["auto", "fixed", "shell", "shoulder"] = "auto"
    shell_distance: Range = (1.4, 2.2)  # m
    shell_azimuth_deg: Range = (-120.0, 120.0)
    shell_cell_azimuth_deg: Range = (-50.0, 50.0)
    shell_elevation_deg: Range = (15.0, 60.0)
    target_jitter: float = 0.1  # m
    # placement shoulder: above and behind (or beside) the robot's base, looking at the
    # goal, so that the arm at its start pose stands in the image and hides part of the
    # cell. Azimuth: from the goal's azimuth about the base z axis (180: straight behind);
    # distance: from the base z axis; height: above the base.
    shoulder_azimuth_deg: Range = (135.0, 225.0)
    shoulder_distance: Range = (0.7, 1.3)
    shoulder_height: Range = (1.1, 1.7)
    # placement auto: this share of the scenes of workcell families (and mixed) gets a
    # shoulder camera instead of a shell one (0 keeps the committed datasets' scenes)
    shoulder_share: float = 0.0

    def problems(self) -> Problems:
        out: Problems = []
        for name in ("width", "height"):
            size = getattr(self, name)
            _check(out, 1 <= size <= MAX_IMAGE_SIDE, name, f"must be 1..{MAX_IMAGE_SIDE} pixels")
        _check(out, 0 < self.fov_deg < 180, "fov_deg", "must lie strictly between 0 and 180")
        _positive(self, out, "near")
        _check(out, self.far > self.near, "far", "must be greater than near")
        _check(out, self.eye != self.target, "eye", "must differ from target")
        _check(
            out,
            not _parallel(self.up, self.eye, self.target),
            "up",
            "must not be parallel to the view direction (eye to target) nor zero",
        )
        _within(self, out, "far", 0.0, 100.0)
        _ordered(self, out, "shell_distance", "shell_azimuth_deg", low=None)
        _ordered(self, out, "shell_cell_azimuth_deg", low=None)
        _ordered(self, out, "shell_elevation_deg", low=-89.0)
        _check(out, self.shell_distance[0] > 0, "shell_distance", "must be positive")
        _check(out, self.shell_elevation_deg[1] <= 89.0, "shell_elevation_deg", "must be <= 89")
        _non_negative(self, out, "target_jitter")
        _ordered(self, out, "shoulder_azimuth_deg", low=None)
        _ordered(self, out, "shoulder_distance", "shoulder_height")
        _within(self, out, "shoulder_share", 0.0, 1.0)
        return out


@dataclass(frozen=True)
class PerceptionConfig:
    """Depth image -> point cloud -> 2,500 points and spherical voxels."""

    # Points outside are dropped. Reaches 0.53 m below the base for bins and table legs (the
    # robot on a pedestal); lo is kept on the grid of both pitches, so nothing above moves.
    workspace: BoxRegion = BoxRegion((-0.9, -1.0, -0.53), (1.1, 1.0, 1.4))
    max_depth: float = 3.0  # pixels farther than this (or 0 / NaN) carry no point
    downsample_pitch: float = 0.03  # m; sets the FPS input size (~3.7k points, 12 ms)
    n_points: int = 2500
    voxel_pitch: float = 0.04
    # The voxel spheres' radius: wider ones swell every surface by as much and shut the arm
    # out of cubbies and shelves (why 2 cm: docs/studies/settings.md).
    voxel_radius: float = 0.02
    min_points_per_voxel: int = 3
    # Within focus_radius (m) of the goal the voxels are focus_pitch cells (radius scaled
    # by focus_pitch / voxel_pitch, min_points_per_voxel by its square, at least 1): a slot
    # between boards is narrowed by half as much. 0: one pitch everywhere.
    focus_radius: float = 0.0
    focus_pitch: float = 0.02
    occlusion_depth: float = 0.0  # m of assumed-occupied space behind each seen voxel
    # plan --depth refuses an image whose pixels inside the workspace are fewer than this
    # share of the image: a near-empty image is no empty world (docs/studies/settings.md)
    min_valid_share: float = 0.01
    # the seen/free/unseen map (perception.visibility): its cell size, and every ray_stride-th
    # pixel cast in each direction (3: 1.5 cm between rays at 2 m with the examples' camera)
    visibility_pitch: float = 0.04
    ray_stride: int = 3
    # a pixel with no return (0, NaN) or beyond max_depth: free (its ray saw nothing up to
    # max_depth: a renderer's background, a sensor out of range) or unseen (a sensor that
    # drops dark or shiny surfaces: set this)
    no_return: Literal["free", "unseen"] = "free"
    # The living map (perception.fusion): a cell that turns occupied where rays had seen it
    # free holds something that moved in; for mover_window frames its voxel sphere is
    # mover_margin larger (where it may be by the end of the checked stretch; 0: off).
    # Validation (docs/closed_loop.md), closed loop with movers: 0 -> 0.05 m: success
    # 50 -> 65 %, contact 30 -> 20 %; static mixed 84 -> 88 %. Opt-in for now: a static
    # box's cells that a ray carried past the arm saw "free" count as a mover once the arm
    # has passed (the replanning baseline re-planned 14 times round one static box).
    mover_margin: float = 0.0
    mover_window: int = 10
    # How deep (m) a mover is taken to reach behind what the camera sees of it (along the
    # camera's rays, where no ray of the frame sees free space; perception.movers): the
    # space behind it was seen free before it came, so the map alone holds only its near side.
    mover_depth: float = 0.10
    # How deep (m) the closed loop's living map takes a static surface to reach behind what
    # the camera sees of it, the same way (0: off, the space behind counts as unseen only).
    # Validation (docs/closed_loop.md, "A hidden side for what stands still"): 0 -> 0.05 m,
    # static mixed (seed 7950) 92 -> 90 %, false successes 2 -> 0; moving (seed 7700) 65 %
    # either way, 9 -> 8.
    surface_depth: float = 0.05
    # A cell of the living map that turns occupied again, where an earlier frame believed
    # something stood: mover, a mover like any cell that turns occupied where rays saw free
    # space; static, what stood there (a surface's edge that grazing rays cleared for a
    # while, which the loop otherwise tracks as a new mover grown at
    # verify.loop_mover_speed in every direction), at the price of a mover that comes back
    # through cells something held before: mapped, not predicted. Opt-in: on validation
    # static scenes it gained, with movers it touched once more (docs/closed_loop.md).
    mover_again: Literal["static", "mover"] = "mover"
    # A tracked mover that a frame shows no cells of (behind the arm, say; perception.movers):
    # gone, dropped; stays, it moves on at its velocity for up to 1 s unless the frame sees
    # through where it would be, and where it went unseen stays an obstacle at rest (its
    # trace) until a frame sees through it or the arm stands there; behind-arm, the same
    # for a mover some of which would now be where the arm hid the frame. Opt-in: on
    # validation scenes with movers stays gives as many successes, half the contacts and
    # no false success, over the shoulder 97 -> 93 %; behind-arm as many successes with
    # one contact fewer in 80, the static sets as gone (docs/closed_loop.md, "A mover
    # behind the arm").
    mover_unseen: Literal["gone", "stays", "behind-arm"] = "gone"

    def problems(self) -> Problems:
        out: Problems = []
        _positive(self, out, "max_depth", "downsample_pitch", "n_points", "voxel_pitch")
        _positive(self, out, "voxel_radius", "min_points_per_voxel")
        _non_negative(self, out, "occlusion_depth")
        _within(self, out, "mover_margin", 0.0, 0.5)
        _within(self, out, "mover_window", 0, 1000)
        _within(self, out, "mover_depth", 0.0, 1.0)
        _within(self, out, "surface_depth", 0.0, 1.0)
        _check(out, self.n_points <= 100_000, "n_points", "must be at most 100,000")
        _within(self, out, "max_depth", 0.0, 100.0)
        _within(self, out, "downsample_pitch", 0.002, 1.0)
        _within(self, out, "voxel_pitch", 0.005, 1.0)
        _within(self, out, "voxel_radius", 0.0, 0.5)
        _within(self, out, "focus_radius", 0.0, 2.0)
        _within(self, out, "focus_pitch", 0.005, 1.0)
        _within(self, out, "occlusion_depth", 0.0, 2.0)
        _within(self, out, "min_valid_share", 0.0, 1.0)
        _within(self, out, "visibility_pitch", 0.01, 0.5)
        _within(self, out, "ray_stride", 1, 64)
        return out
