"""One typed config, loaded from YAML and overridden from the command line.

Every section is a frozen dataclass; a key that is not a field is rejected with its dotted
name, so a typo never silently becomes a new setting. Choices are `Literal` types; every
section checks its own ranges (`problems()`) when it is built, so a bad value is refused once,
at load, with the key named. The resolved config is stored (as YAML) inside every output file.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import yaml

from cfplan.errors import ConfigError

Vec3 = tuple[float, float, float]
Range = tuple[float, float]
Heuristic = Literal["had", "goal", "obstacle", "goal_obstacle", "velocity", "random"]
Problems = list[tuple[str, str]]  # (key within the section, what is wrong)
N_AGENTS = 7


MAX_INT = 2**63 - 1  # seeds and counts live in int64 (numpy, HDF5)


def _check(problems: Problems, ok: bool, key: str, message: str) -> None:
    if not ok:
        problems.append((key, message))


def _positive(obj: Any, problems: Problems, *names: str) -> None:
    for name in names:
        _check(problems, getattr(obj, name) > 0, name, "must be positive")


def _non_negative(obj: Any, problems: Problems, *names: str) -> None:
    for name in names:
        _check(problems, getattr(obj, name) >= 0, name, "must be zero or positive")


def _within(obj: Any, problems: Problems, name: str, lo: float, hi: float) -> None:
    """lo <= value <= hi: the bounds of values that multiply work or make a check vacuous."""
    value = getattr(obj, name)
    _check(problems, lo <= value <= hi, name, f"must lie in [{lo:g}, {hi:g}]")


def _seed(obj: Any, problems: Problems, name: str = "seed") -> None:
    _check(problems, 0 <= getattr(obj, name) <= MAX_INT, name, "must lie in 0..2^63-1")


def _ordered(obj: Any, problems: Problems, *names: str, low: float | None = 0.0) -> None:
    """[lo, hi] ranges with lo <= hi (and lo >= low unless low is None)."""
    for name in names:
        lo, hi = getattr(obj, name)
        _check(problems, lo <= hi, name, f"must be an ordered [lo, hi] range, got [{lo}, {hi}]")
        if low is not None:
            _check(problems, lo >= low, name, f"must not go below {low}, got [{lo}, {hi}]")


@dataclass(frozen=True)
class BoxRegion:
    """An axis-aligned box in the robot base frame, metres."""

    lo: Vec3
    hi: Vec3

    def problems(self) -> Problems:
        out: Problems = []
        ok = all(a < b for a, b in zip(self.lo, self.hi, strict=True))
        _check(out, ok, "lo", f"must lie below hi in x, y and z (lo {self.lo}, hi {self.hi})")
        return out


FAMILIES = ("paper", "shelf", "cubby", "cage", "bin", "table")
Family = Literal["paper", "shelf", "cubby", "cage", "bin", "table", "mixed"]


def _parallel(up: Vec3, eye: Vec3, target: Vec3) -> bool:
    """True if up is (nearly) zero or parallel to target - eye: no camera roll follows."""
    view = [t - e for t, e in zip(target, eye, strict=True)]
    cross = (
        up[1] * view[2] - up[2] * view[1],
        up[2] * view[0] - up[0] * view[2],
        up[0] * view[1] - up[1] * view[0],
    )
    norm = lambda v: math.sqrt(sum(c * c for c in v))  # noqa: E731
    return norm(cross) <= 1e-6 * norm(up) * norm(view) or norm(up) == 0


def _placement_problems(obj: Any, out: Problems) -> None:
    """A unit placed round the robot: azimuth (deg, about z from the base x axis) and
    distance (m, base z axis to the unit's front or centre)."""
    _ordered(obj, out, "azimuth_deg", low=None)
    _ordered(obj, out, "distance")
    _check(out, obj.distance[0] > 0, "distance", "must be positive")


@dataclass(frozen=True)
class ShelfConfig:
    """Shelf: 2-5 boards between side walls and a back panel, facing the robot from the
    front or a side (yaw jitter about the facing direction), objects on the boards."""

    boards: tuple[int, int] = (2, 5)
    width: Range = (0.5, 0.9)
    depth: Range = (0.25, 0.4)
    spacing: Range = (0.2, 0.32)  # board to board
    thickness: Range = (0.015, 0.03)
    bottom: Range = (-0.15, 0.3)  # z of the lowest board's top, base frame
    max_top: float = 1.15  # boards above this are dropped
    azimuth_deg: Range = (-100.0, 100.0)
    distance: Range = (0.42, 0.62)  # base z axis to the front face
    yaw_jitter_deg: float = 15.0
    objects_per_board: tuple[int, int] = (0, 2)

    def problems(self) -> Problems:
        out: Problems = []
        _ordered(self, out, "boards", "width", "depth", "spacing", "thickness")
        _ordered(self, out, "bottom", low=None)
        _ordered(self, out, "objects_per_board")
        _check(out, self.boards[0] >= 2, "boards", "must be at least 2 (a cell needs two)")
        _check(out, self.thickness[0] > 0, "thickness", "must be positive")
        _non_negative(self, out, "yaw_jitter_deg")
        _placement_problems(self, out)
        return out


@dataclass(frozen=True)
class CubbyConfig:
    """Cubby: a rows x columns grid of open cells with walls, a back panel, some cells
    holding an object."""

    rows: tuple[int, int] = (2, 3)
    columns: tuple[int, int] = (2, 4)
    cell_width: Range = (0.18, 0.28)
    cell_height: Range = (0.18, 0.26)
    depth: Range = (0.25, 0.35)
    thickness: Range = (0.012, 0.025)
    bottom: Range = (-0.05, 0.35)  # z of the lowest cell floor, base frame
    azimuth_deg: Range = (-90.0, 90.0)
    distance: Range = (0.42, 0.6)
    yaw_jitter_deg: float = 15.0
    object_probability: float = 0.3  # per cell

    def problems(self) -> Problems:
        out: Problems = []
        _ordered(self, out, "rows", "columns", "cell_width", "cell_height", "depth")
        _ordered(self, out, "thickness")
        _ordered(self, out, "bottom", low=None)
        _check(out, self.rows[0] >= 1 and self.columns[0] >= 1, "rows", "must be at least 1")
        _check(out, self.thickness[0] > 0, "thickness", "must be positive")
        _check(out, 0 <= self.object_probability <= 1, "object_probability", "must be in [0, 1]")
        _non_negative(self, out, "yaw_jitter_deg")
        _placement_problems(self, out)
        return out


@dataclass(frozen=True)
class CageConfig:
    """Cage: posts and rails round the workspace, a top frame, cross bars, some gaps."""

    front: Range = (0.65, 0.85)  # x of the front side
    back: Range = (-0.4, -0.3)  # x of the back side
    half_width: Range = (0.5, 0.75)  # |y| of the sides
    height: Range = (0.9, 1.15)  # z of the top frame
    floor: float = -0.1  # z where posts end
    bar_radius: Range = (0.01, 0.025)
    post_spacing: Range = (0.25, 0.4)
    rails: tuple[int, int] = (1, 3)  # horizontal rails per side
    cross_bars: tuple[int, int] = (1, 3)  # bars across the workspace, under the top frame
    gap_probability: float = 0.25  # a post or rail left out: the cage's openings

    def problems(self) -> Problems:
        out: Problems = []
        _ordered(self, out, "front", "half_width", "height", "bar_radius", "post_spacing")
        _ordered(self, out, "rails", "cross_bars")
        _ordered(self, out, "back", low=None)
        _check(out, self.bar_radius[0] > 0, "bar_radius", "must be positive")
        _check(out, self.post_spacing[0] > 0, "post_spacing", "must be positive")
        _check(out, 0 <= self.gap_probability < 1, "gap_probability", "must be in [0, 1)")
        return out


@dataclass(frozen=True)
class BinConfig:
    """Bin: an open-top box beside or in front of the robot, its floor possibly below the
    base (the robot on a pedestal), objects lying in it."""

    length: Range = (0.3, 0.5)  # inner, along the bin's radial axis
    width: Range = (0.3, 0.5)
    wall_height: Range = (0.1, 0.3)
    thickness: Range = (0.01, 0.02)
    floor: Range = (-0.25, 0.1)  # z of the inner floor, base frame
    azimuth_deg: Range = (-110.0, 110.0)
    distance: Range = (0.45, 0.62)  # base z axis to the bin's centre
    yaw_jitter_deg: float = 20.0
    objects: tuple[int, int] = (0, 3)

    def problems(self) -> Problems:
        out: Problems = []
        _ordered(self, out, "length", "width", "wall_height", "thickness", "objects")
        _ordered(self, out, "floor", low=None)
        _check(out, self.thickness[0] > 0, "thickness", "must be positive")
        _non_negative(self, out, "yaw_jitter_deg")
        _placement_problems(self, out)
        return out


@dataclass(frozen=True)
class TableConfig:
    """Table: a top on four legs facing the robot, objects on it; goals above and under."""

    top: Range = (0.0, 0.3)  # z of the top surface, base frame
    length: Range = (0.5, 0.8)  # radial
    width: Range = (0.6, 1.1)
    thickness: Range = (0.03, 0.05)
    leg_size: Range = (0.04, 0.06)
    leg_length: float = 0.6
    azimuth_deg: Range = (-60.0, 60.0)
    distance: Range = (0.3, 0.45)  # base z axis to the near edge
    yaw_jitter_deg: float = 10.0
    objects: tuple[int, int] = (1, 4)
    under_probability: float = 0.35  # share of goals drawn under the top

    def problems(self) -> Problems:
        out: Problems = []
        _ordered(self, out, "length", "width", "thickness", "leg_size", "objects")
        _ordered(self, out, "top", low=None)
        _check(out, self.thickness[0] > 0, "thickness", "must be positive")
        _check(out, self.leg_size[0] > 0, "leg_size", "must be positive")
        _positive(self, out, "leg_length")
        _check(out, 0 <= self.under_probability <= 1, "under_probability", "must be in [0, 1]")
        _non_negative(self, out, "yaw_jitter_deg")
        _placement_problems(self, out)
        return out


@dataclass(frozen=True)
class MixedConfig:
    """Weights of the families in `mixed` (each scene draws one; need not sum to 1)."""

    paper: float = 1.0
    shelf: float = 1.0
    cubby: float = 1.0
    cage: float = 1.0
    bin: float = 1.0
    table: float = 1.0

    def weights(self) -> tuple[float, ...]:
        return tuple(getattr(self, name) for name in FAMILIES)

    def problems(self) -> Problems:
        out: Problems = []
        _non_negative(self, out, *FAMILIES)
        _check(out, sum(self.weights()) > 0, "paper", "at least one weight must be positive")
        return out


@dataclass(frozen=True)
class ScenesConfig:
    """Scene randomisation; all lengths in metres, base frame, z up. `family` picks the
    generator: paper (the paper's pillar, wall, desk and floating primitives) or a workcell
    (its own section below); the paper's keys also set the workcells' start, floating
    clutter and attempt limits."""

    family: Family = "paper"

    n_floating: tuple[int, int] = (5, 10)
    floating_region: BoxRegion = BoxRegion((0.2, -0.6, 0.15), (0.85, 0.6, 0.95))
    floating_half_extent: Range = (0.03, 0.09)
    floating_radius: Range = (0.03, 0.08)
    floating_cylinder_half_length: Range = (0.05, 0.15)
    blockers: int = 1  # floating primitives placed across the straight start-goal line
    blocker_offset: float = 0.03  # m, std. dev. of a blocker's offset from that line
    pillar_radius: Range = (0.05, 0.09)
    pillar_distance: Range = (0.45, 0.65)
    pillar_height: float = 1.3
    wall_distance: Range = (0.65, 0.85)
    wall_size: tuple[float, float, float] = (1.4, 0.05, 1.3)
    desk_front: Range = (0.3, 0.4)
    desk_top: Range = (0.0, 0.12)
    desk_size: tuple[float, float, float] = (0.7, 1.2, 0.04)
    goal_region: BoxRegion = BoxRegion((0.3, -0.45, 0.2), (0.75, 0.45, 0.75))
    goal_clearance: float = 0.1
    goal_min_distance: float = 0.35
    start_q_noise: float = 0.35  # rad, uniform around robot.home_q
    start_clearance: float = 0.05
    arm_clearance: float = 0.05  # m, every arm link to every obstacle at the start and goal poses
    max_attempts: int = 200
    # Workcell families: goals are pre-grasp points this far from the nearest surface, with
    # an IK pose whose every link keeps goal_arm_clearance; some floating clutter is added.
    surface_distance: Range = (0.03, 0.10)
    goal_arm_clearance: float = 0.01
    clutter: tuple[int, int] = (0, 3)
    shelf: ShelfConfig = field(default_factory=ShelfConfig)
    cubby: CubbyConfig = field(default_factory=CubbyConfig)
    cage: CageConfig = field(default_factory=CageConfig)
    bin: BinConfig = field(default_factory=BinConfig)
    table: TableConfig = field(default_factory=TableConfig)
    mixed: MixedConfig = field(default_factory=MixedConfig)

    def problems(self) -> Problems:
        out: Problems = []
        _ordered(self, out, "n_floating", "floating_half_extent", "floating_radius")
        _ordered(self, out, "floating_cylinder_half_length", "pillar_radius", "pillar_distance")
        _ordered(self, out, "wall_distance", "desk_front")
        _ordered(self, out, "desk_top", low=None)
        _positive(self, out, "pillar_height", "max_attempts")
        _within(self, out, "max_attempts", 1, 1_000_000)
        _non_negative(self, out, "blockers", "blocker_offset", "goal_clearance")
        _non_negative(self, out, "goal_min_distance", "start_q_noise", "start_clearance")
        _non_negative(self, out, "arm_clearance", "goal_arm_clearance")
        _ordered(self, out, "surface_distance", "clutter")
        _check(out, self.surface_distance[0] > 0, "surface_distance", "must be positive")
        for name in ("wall_size", "desk_size"):
            _check(out, min(getattr(self, name)) > 0, name, "sizes must be positive")
        return out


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
        from cfplan.robot.panda import Q_LOWER, Q_UPPER

        out: Problems = []
        if len(self.home_q) != N_AGENTS:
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
    # 2 cm: with the shipped model's 8 candidates 94.0 % of the mixed test scenes end safe on
    # the true scene against 88.5 % with 3 cm spheres (scripts/check_occlusion.py): 3 cm
    # spheres swell a surface by 3 cm and shut the arm out of cubbies and shelves.
    voxel_radius: float = 0.02
    min_points_per_voxel: int = 3
    occlusion_depth: float = 0.0  # m of assumed-occupied space behind each seen voxel
    # plan --depth refuses an image whose pixels inside the workspace are fewer than this
    # share of the image (the examples: 41 % and 44 %): a near-empty image is no empty world
    min_valid_share: float = 0.01
    # the seen/free/unseen map (core.visibility): its cell size, and every ray_stride-th
    # pixel cast in each direction (3: 1.5 cm between rays at 2 m with the examples' camera)
    visibility_pitch: float = 0.04
    ray_stride: int = 3
    # a pixel with no return (0, NaN) or beyond max_depth: free (its ray saw nothing up to
    # max_depth: a renderer's background, a sensor out of range) or unseen (a sensor that
    # drops dark or shiny surfaces: set this)
    no_return: Literal["free", "unseen"] = "free"

    def problems(self) -> Problems:
        out: Problems = []
        _positive(self, out, "max_depth", "downsample_pitch", "n_points", "voxel_pitch")
        _positive(self, out, "voxel_radius", "min_points_per_voxel")
        _non_negative(self, out, "occlusion_depth")
        _check(out, self.n_points <= 100_000, "n_points", "must be at most 100,000")
        _within(self, out, "max_depth", 0.0, 100.0)
        _within(self, out, "downsample_pitch", 0.002, 1.0)
        _within(self, out, "voxel_pitch", 0.005, 1.0)
        _within(self, out, "voxel_radius", 0.0, 0.5)
        _within(self, out, "occlusion_depth", 0.0, 2.0)
        _within(self, out, "min_valid_share", 0.0, 1.0)
        _within(self, out, "visibility_pitch", 0.01, 0.5)
        _within(self, out, "ray_stride", 1, 64)
        return out


@dataclass(frozen=True)
class GainsConfig:
    """Default gains, one per agent (order: HAD, goal, obstacle, goal-obstacle, velocity,
    random, random). Chosen by hand on the unit-test scenes and generated smoke scenes for
    the force scales in cfplan/planner/field.py; docs/planner.md "Gains" says how."""

    k_p: tuple[float, ...] = (4.0,) * 7
    k_v: tuple[float, ...] = (4.0,) * 7
    k_cf: tuple[float, ...] = (10.0,) * 7
    k_manip: tuple[float, ...] = (1.0,) * 7
    k_r: tuple[float, ...] = (1.0,) * 7
    r_d: float = 0.35

    def problems(self) -> Problems:
        out: Problems = []
        for name in ("k_p", "k_v", "k_cf", "k_manip", "k_r"):
            values = getattr(self, name)
            if len(values) != N_AGENTS:
                out.append((name, f"must hold 7 values (one per agent), got {len(values)}"))
            elif min(values) < 0 or (name == "k_v" and min(values) <= 0):
                out.append((name, "must be positive" if name == "k_v" else "must be >= 0"))
        _positive(self, out, "r_d")
        _within(self, out, "r_d", 0.0, 2.0)
        return out


@dataclass(frozen=True)
class PlannerConfig:
    """PMAF planner: point mass, field laws, predictive agents (simulated time, seconds)."""

    heuristics: tuple[Heuristic, ...] = (
        "had",
        "goal",
        "obstacle",
        "goal_obstacle",
        "velocity",
        "random",
        "random",
    )
    agent_radius: float = 0.05
    max_speed: float = 0.5
    max_accel: float = 13.0
    reference_distance: float = 0.1  # d_ref of the force normalisation
    distance_floor: float = 1e-3
    # The circular field, repulsion and the arm-aware clearance wish fade out within this
    # distance of the goal. 0.3 (was 0.2): 73 % -> 81 % success on the 180 scenes of
    # scripts/bench_families.py, contacts 4 -> 4 (docs/benchmarks.md).
    approach_distance: float = 0.3
    dt: float = 0.01  # real agent integration step
    tick: float = 0.1  # planning period (paper: 10 Hz)
    prediction_dt: float = 0.05
    prediction_steps: int = 120  # horizon = prediction_steps * prediction_dt = 6 s
    hysteresis: float = 0.9  # a new leader must cost < hysteresis x the current leader
    w_path: float = 1.0
    w_goal: float = 2.0
    w_clearance: float = 0.02
    w_workspace: float = 10.0
    w_contact: float = 1.0e4
    workspace: BoxRegion = BoxRegion((-0.8, -0.9, 0.03), (1.0, 0.9, 1.2))
    manip_sigma: float = 0.25  # sigma_min (m/rad) below which the manipulability force acts
    # Arm-aware agents: the arm model follows each agent's predicted path (every arm_stride-th
    # point, arm_steps points) and its clearance and tracking error enter the agent's cost,
    # so the leader is an agent whose path the whole arm can follow. Off: point-only costs.
    arm_aware: bool = True
    arm_stride: int = 8
    arm_steps: int = 8
    w_arm_clearance: float = 0.02  # x 1 / the arm's minimum clearance (capped)
    w_arm_contact: float = 1.0e3  # if an arm sphere touches a voxel on the predicted path
    w_arm_tracking: float = 2.0  # x the end effector's distance from the path's last point
    gains: GainsConfig = field(default_factory=GainsConfig)

    def problems(self) -> Problems:
        out: Problems = []
        n = len(self.heuristics)
        _check(out, n == N_AGENTS, "heuristics", "must name 7 heuristics (one per agent)")
        _positive(self, out, "agent_radius", "max_speed", "max_accel", "reference_distance")
        _positive(self, out, "distance_floor", "dt", "tick", "prediction_dt", "prediction_steps")
        _non_negative(self, out, "approach_distance", "w_path", "w_goal", "w_clearance")
        _non_negative(self, out, "w_workspace", "w_contact", "manip_sigma", "w_arm_clearance")
        _non_negative(self, out, "w_arm_contact", "w_arm_tracking")
        _positive(self, out, "arm_stride", "arm_steps")
        _check(out, 0 < self.hysteresis <= 1, "hysteresis", "must lie in (0, 1]")
        _check(out, self.tick >= self.dt, "tick", "must be at least dt")
        _within(self, out, "dt", 1e-4, 0.1)  # steps per simulated second multiply work
        _within(self, out, "tick", 1e-3, 1.0)
        _within(self, out, "prediction_dt", 1e-3, 1.0)
        _within(self, out, "prediction_steps", 1, 10_000)
        _within(self, out, "max_speed", 0.0, 5.0)
        _within(self, out, "max_accel", 0.0, 1000.0)
        _within(self, out, "agent_radius", 0.0, 0.5)
        _within(self, out, "arm_stride", 1, 10_000)
        _within(self, out, "arm_steps", 1, 10_000)
        return out


@dataclass(frozen=True)
class RolloutConfig:
    """The simulated Panda tracking the planner (kinematic, damped least squares)."""

    control_dt: float = 0.02  # arm update and whole-arm contact check period
    time_limit: float = 12.0  # simulated seconds
    stop_distance: float = 0.015  # end effector this close to the goal ends the rollout
    ik_damping: float = 0.05
    null_space_gain: float = 0.2  # pull towards the start posture
    max_joint_speed: float = 2.0  # rad/s
    clearance_cap: float = 0.5  # m; clearances beyond this count as this in C_cl
    # Whole-arm avoidance in the tracking controller, against the voxels the planner sees:
    # velocity dampers on the arm's sphere model; a sphere within avoid_influence of a voxel
    # may approach it at most at avoid_speed * (d - avoid_stop) / (avoid_influence -
    # avoid_stop), and the end-effector task gets the nearest step that keeps every damper
    # (a small QP). arm_avoidance false: track the point alone.
    arm_avoidance: bool = True
    avoid_influence: float = 0.08  # m, surface to surface
    avoid_stop: float = 0.005  # m
    avoid_speed: float = 0.3  # m/s of approach allowed at the influence distance
    # A rollout whose end effector has come no nearer the goal by stall_progress for
    # stall_time simulated seconds has stalled and ends there (0: run to the time limit).
    stall_time: float = 0.0  # s; 3 s: 22 % less rollout time, 5 points less success (cells)
    stall_progress: float = 0.01  # m

    def problems(self) -> Problems:
        out: Problems = []
        _non_negative(self, out, "stall_time", "stall_progress")
        _positive(self, out, "control_dt", "time_limit", "stop_distance", "max_joint_speed")
        _positive(self, out, "clearance_cap")
        _non_negative(self, out, "ik_damping", "null_space_gain", "avoid_speed")
        _non_negative(self, out, "avoid_stop")
        ok = self.avoid_influence > self.avoid_stop
        _check(out, ok, "avoid_influence", "must exceed avoid_stop")
        _within(self, out, "control_dt", 1e-4, 0.5)
        _within(self, out, "time_limit", 0.0, 600.0)
        _within(self, out, "stop_distance", 0.0, 0.1)
        _within(self, out, "max_joint_speed", 0.0, 10.0)
        _within(self, out, "stall_time", 0.0, 600.0)
        return out


@dataclass(frozen=True)
class CostConfig:
    """Trajectory cost J = w_cl C_cl + w_pl C_pl + w_sm C_sm + w_gd C_gd (+ contact)."""

    w_cl: float = 0.03
    w_pl: float = 0.3
    w_sm: float = 0.01
    w_gd: float = 10.0
    contact_penalty: float = 10.0
    success_distance: float = 0.03

    def problems(self) -> Problems:
        out: Problems = []
        _non_negative(self, out, "w_cl", "w_pl", "w_sm", "w_gd", "contact_penalty")
        _positive(self, out, "success_distance")
        _within(self, out, "success_distance", 0.0, 0.1)  # beyond: a goal 'reached' far away
        return out


@dataclass(frozen=True)
class VerifyConfig:
    """How `plan --depth` and evaluate's verified methods try their candidates (sim.verify)."""

    # A candidate with another behind it gives way (the next is tried) once its end effector
    # has come no nearer the goal by rollout.stall_progress for this many simulated seconds;
    # the last candidate runs to the time limit. 0: every candidate runs to the limit.
    give_way_time: float = 3.0
    # The final whole-arm check of a path (and of the start) asks the fine sphere model
    # (4 x the spheres, tighter round the hand) wherever the planner's coarse one touches a
    # voxel: both cover the link meshes, so a body clear under either is clear.
    # false: the coarse model alone.
    fine_arm_check: bool = True
    # refuse: a path whose arm goes deeper than unseen_tolerance (m, sphere centre) into
    # space no ray reached is not called safe (the next candidate is tried; none: exit 1,
    # "unverified"); free: unseen space counts as free (the behaviour before; still reported).
    # The defaults (0.10 m, behind_arm continue) were chosen on 100 over-the-shoulder scenes
    # (docs/studies/unseen.md, scripts/study_unseen.py).
    unseen: Literal["refuse", "free"] = "refuse"
    unseen_tolerance: float = 0.10
    # unseen: the space behind the arm's own image stays unseen; continue: the rays of the
    # arm's pixels go on to the nearest surface seen round the arm's outline (that space
    # counts as seen free)
    behind_arm: Literal["unseen", "continue"] = "continue"

    def problems(self) -> Problems:
        out: Problems = []
        _non_negative(self, out, "give_way_time")
        _within(self, out, "unseen_tolerance", 0.0, 1.0)
        return out


@dataclass(frozen=True)
class LabelConfig:
    """HEBO labelling of the 36 gains per scene (bounds: docs/labelling.md)."""

    evals: int = 56  # rollouts per scene (paper: 56)
    batch: int = 8  # candidates per ask/tell round; the first round holds the default gains
    space: Literal["per_agent", "shared"] = "per_agent"  # 36-d (the paper's) or one per group
    optimizer: Literal["hebo", "random"] = "hebo"  # random: a baseline with the same budget
    seed: int = 0
    k_p: Range = (0.5, 20.0)  # log-scale bounds of each gain group
    k_v: Range = (0.5, 20.0)
    k_cf: Range = (0.3, 50.0)
    k_manip: Range = (0.01, 10.0)
    k_r: Range = (0.05, 20.0)
    r_d: Range = (0.15, 0.6)  # metres, linear
    gp_lr: float = 0.01
    gp_epochs: int = 100
    gp_noise_lb: float = 8e-4
    gp_optimizer: Literal["adam", "lbfgs", "psgld"] = "adam"  # HEBO's psgld diverges in 36-d
    # Generations of HEBO's evolutionary search of the acquisition (population 100). HEBO
    # 0.3.6 runs 100; 30 took HEBO's share of labelling from 39 % to 21 % with an equal or
    # lower J on the 10 scenes of scripts/bench_label.py (docs/labelling.md).
    acq_generations: int = 30
    # How that search runs: "arrays" (pymoo's NSGA-II on arrays, the same operators) or
    # "dicts" (HEBO's own, on pymoo's mixed-variable individuals: 70 % of the search in
    # Python bookkeeping). docs/labelling.md has both measured.
    acq_search: Literal["arrays", "dicts"] = "arrays"
    # The searcher is told min(J, fit_cap): the contact penalty (+10) would otherwise swamp
    # the GP's view of the small differences between successes. 0 = tell the raw J.
    fit_cap: float = 0.0

    def problems(self) -> Problems:
        out: Problems = []
        _positive(self, out, "batch", "gp_lr", "gp_epochs", "gp_noise_lb", "acq_generations")
        _check(out, self.evals >= self.batch, "evals", f"must be at least batch ({self.batch})")
        _check(out, self.evals <= 100_000, "evals", "must be at most 100,000")
        _ordered(self, out, "k_p", "k_v", "k_cf", "k_manip", "k_r", "r_d", low=1e-9)
        _non_negative(self, out, "fit_cap")
        _seed(self, out)
        _within(self, out, "batch", 1, 10_000)
        _within(self, out, "gp_epochs", 1, 100_000)
        _within(self, out, "acq_generations", 1, 10_000)
        return out


@dataclass(frozen=True)
class NetworkConfig:
    """PointNet++ architecture: the light single-scale variant by default (docs/training.md)."""

    sa1_points: int = 256
    sa1_radii: tuple[float, ...] = (0.1,)  # one radius: single scale; several: multi-scale
    sa1_samples: int = 32
    sa1_mlp: tuple[int, ...] = (32, 32, 64)
    sa2_points: int = 64
    sa2_radii: tuple[float, ...] = (0.25,)
    sa2_samples: int = 32
    sa2_mlp: tuple[int, ...] = (64, 64, 128)
    global_mlp: tuple[int, ...] = (128, 256, 512)
    head: tuple[int, ...] = (256, 128)
    dropout: float = 0.3
    task_dim: int = 6
    out_dim: int = 36

    def problems(self) -> Problems:
        out: Problems = []
        _positive(self, out, "sa1_points", "sa1_samples", "sa2_points", "sa2_samples")
        for name in ("sa1_radii", "sa2_radii", "sa1_mlp", "sa2_mlp", "global_mlp", "head"):
            values = getattr(self, name)
            _check(out, len(values) > 0 and min(values) > 0, name, "must be positive, not empty")
        _check(out, 0 <= self.dropout < 1, "dropout", "must lie in [0, 1)")
        _check(out, self.task_dim == 6, "task_dim", "must be 6 (start and goal positions)")
        _check(out, self.out_dim == 36, "out_dim", "must be 36 (the planner's gains)")
        return out


@dataclass(frozen=True)
class TrainConfig:
    """Training of the gain predictor."""

    epochs: int = 100
    batch: int = 16
    lr: float = 1e-3
    weight_decay: float = 1e-4
    patience: int = 15  # epochs without a better validation loss before stopping
    val_fraction: float = 0.2
    seed: int = 0
    successful_only: bool = True
    # What the network learns per scene: argmin (the label's best gains), robust (the
    # log-mean of the robust_k cheapest successful evaluations of its search) or leader (the
    # argmin, each agent's gains weighted in the loss by its share of the labelled rollout)
    # or critic (a network scoring gains for a scene, trained on every evaluation, choosing
    # from the training labels: learn/critic.py) or choice (the critic trained on a fixed
    # bank's outcomes on every training scene, `cfplan label-bank`, choosing among that
    # bank; --labels is then the outcomes file). robust by default: the four tie on
    # validation with 200 scenes, robust trains longest before stopping and scored best on
    # the test scenes (docs/studies/learning.md).
    target: Literal["argmin", "robust", "leader", "critic", "choice"] = "robust"
    robust_k: int = 5
    rotate_z: bool = True  # augmentation: rotate scene and task about the base z axis
    jitter: float = 0.005  # m, std. dev. of point jitter (augmentation)
    centre: Vec3 = (0.3, 0.0, 0.5)  # subtracted from points and task (base frame)
    network: NetworkConfig = field(default_factory=NetworkConfig)

    def problems(self) -> Problems:
        out: Problems = []
        _positive(self, out, "epochs", "lr", "patience", "robust_k")
        _check(out, self.batch >= 2, "batch", "must be at least 2 (batch norm)")
        _non_negative(self, out, "weight_decay", "jitter")
        _check(out, 0 < self.val_fraction < 1, "val_fraction", "must lie strictly in (0, 1)")
        _seed(self, out)
        _within(self, out, "epochs", 1, 100_000)
        _within(self, out, "batch", 2, 100_000)
        _within(self, out, "lr", 0.0, 10.0)
        return out


@dataclass(frozen=True)
class Config:
    """The whole pipeline's settings, one section per stage."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    scenes: ScenesConfig = field(default_factory=ScenesConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    perception: PerceptionConfig = field(default_factory=PerceptionConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    rollout: RolloutConfig = field(default_factory=RolloutConfig)
    cost: CostConfig = field(default_factory=CostConfig)
    verify: VerifyConfig = field(default_factory=VerifyConfig)
    label: LabelConfig = field(default_factory=LabelConfig)
    train: TrainConfig = field(default_factory=TrainConfig)


# --------------------------------------------------------------------------- loading


def load_config(path: str | Path | None = None, overrides: typing.Sequence[str] = ()) -> Config:
    """Build the config from defaults, an optional YAML file and `section.key=value` overrides."""
    raw: dict[str, Any] = {}
    if path is not None:
        raw = _read_yaml(Path(path))
    for item in overrides:
        _apply_override(raw, item)
    return _build(Config, raw, prefix="", base=Config())


def config_from_yaml(text: str) -> Config:
    """Rebuild a config from the YAML stored inside an output file."""
    try:
        data = yaml.safe_load(text) or {}
    except (yaml.YAMLError, TypeError, ValueError):
        raise ConfigError("stored config is not valid YAML") from None
    if not isinstance(data, dict):
        raise ConfigError("stored config is not a mapping")
    return _build(Config, data, prefix="", base=Config())


def config_to_yaml(cfg: Config) -> str:
    """The resolved config as YAML (tuples written as lists), stable key order."""
    return yaml.safe_dump(_to_plain(cfg), sort_keys=False)


# The sections that decide what a file holds: a resumed file (or a labels file's scenes) is
# checked against these alone, so an unrelated setting (say train.epochs) changed between two
# sessions does not strand a half-labelled dataset.
SCENE_SECTIONS = ("robot", "scenes", "camera", "perception")
LABEL_SECTIONS = ("robot", "planner", "rollout", "cost", "label")


# Keys added after datasets were made with these sections: left out of sections_yaml while
# they hold their defaults, so that files made before them (data/mixed) keep matching the
# scenes regenerated now. Each is one that does not change what gen-scenes, label or
# label-bank produce at its default.
LATER_KEYS = (
    "robot.limit_scale",
    "perception.min_valid_share",
    "perception.visibility_pitch",
    "perception.ray_stride",
    "perception.no_return",
    "camera.shoulder_share",
    "camera.shoulder_azimuth_deg",
    "camera.shoulder_distance",
    "camera.shoulder_height",
)


def sections_yaml(cfg: Config, sections: typing.Sequence[str]) -> str:
    """Some sections of the resolved config as YAML, in the given order (LATER_KEYS at
    their defaults left out)."""
    plain = _to_plain(cfg)
    defaults = _to_plain(Config())
    chosen = {name: dict(plain[name]) for name in sections}
    for dotted in LATER_KEYS:
        section, key = dotted.split(".")
        if section in chosen and chosen[section][key] == defaults[section][key]:
            del chosen[section][key]
    return yaml.safe_dump(chosen, sort_keys=False)


def replace_section(cfg: Config, section: str, **changes: Any) -> Config:
    """A copy of `cfg` with some fields of one section changed, checked like a loaded one."""
    sub = getattr(cfg, section)
    changed = _build(type(sub), changes, prefix=f"{section}.", base=sub)
    return dataclasses.replace(cfg, **{section: changed})


def _read_yaml(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text()
    except UnicodeDecodeError:
        raise ConfigError(f"config file {path} is not text (a binary file?)") from None
    except OSError as exc:
        raise ConfigError(f"cannot read config file {path}: {exc.strerror}") from None
    try:
        data = yaml.safe_load(text) or {}
    except yaml.YAMLError as exc:
        raise ConfigError(f"config file {path} is not valid YAML: {exc}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path} must hold a mapping of sections")
    return data


def _apply_override(raw: dict[str, Any], item: str) -> None:
    key, sep, value = item.partition("=")
    if not sep or not key.strip():
        raise ConfigError(f"override '{item}' must look like section.key=value")
    parts = key.strip().split(".")
    node = raw
    for part in parts[:-1]:
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise ConfigError(f"override '{item}': '{part}' is not a section")
        node = child
    try:
        node[parts[-1]] = yaml.safe_load(value)
    except yaml.YAMLError:
        raise ConfigError(f"override '{item}': value is not valid YAML") from None


def _build(cls: type, data: Any, prefix: str, base: Any) -> Any:
    """`base` with the fields named in `data` replaced (checked and coerced)."""
    where = prefix.rstrip(".") or "config"
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"unknown config key '{prefix}{unknown[0]}'")
    kwargs = {
        name: _coerce(hints[name], data[name], f"{prefix}{name}", getattr(base, name))
        for name in data
    }
    built = dataclasses.replace(base, **kwargs)
    check = getattr(built, "problems", None)
    for key, message in check() if check else []:
        value = getattr(built, key)
        shown = list(value) if isinstance(value, tuple) else value
        raise ConfigError(f"config key '{prefix}{key}' {message} (got {shown!r})")
    return built


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _coerce(tp: Any, value: Any, key: str, default: Any = None) -> Any:
    if dataclasses.is_dataclass(tp):
        if isinstance(value, tp):  # a section object given in code (replace_section)
            value = _to_plain(value)
        return _build(tp, value, prefix=f"{key}.", base=default)
    origin = typing.get_origin(tp)
    if origin is tuple:
        args = typing.get_args(tp)
        homogeneous = len(args) == 2 and args[1] is Ellipsis
        if homogeneous and _is_number(value) and isinstance(default, tuple) and default:
            # One number for a list of numbers fills every entry (e.g. all 7 agents' k_cf).
            value = [value] * len(default)
        if not isinstance(value, list | tuple):
            raise ConfigError(f"config key '{key}' must be a list, got {value!r}")
        if homogeneous:
            return tuple(_coerce(args[0], v, key) for v in value)
        if len(value) != len(args):
            raise ConfigError(f"config key '{key}' must have {len(args)} entries, got {len(value)}")
        return tuple(_coerce(a, v, key) for a, v in zip(args, value, strict=True))
    if origin is Literal:
        choices = typing.get_args(tp)
        if value not in choices:
            known = ", ".join(str(c) for c in choices)
            raise ConfigError(f"config key '{key}' must be one of {known}, got {value!r}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(args[0], value, key)
    if tp is float:
        value = _yaml11_float(value)
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"config key '{key}' must be a number, got {value!r}")
        if not math.isfinite(value):  # NaN passes every comparison check, inf most of them
            raise ConfigError(f"config key '{key}' must be a finite number, got {value!r}")
        return float(value)
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"config key '{key}' must be an integer, got {value!r}")
        if not -MAX_INT <= value <= MAX_INT:
            raise ConfigError(f"config key '{key}' must fit in 64 bits, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"config key '{key}' must be true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"config key '{key}' must be a string, got {value!r}")
        return value
    return value


def _yaml11_float(value: Any) -> Any:
    """PyYAML reads '1e-9' (no dot) as a string; as a float setting it is the number."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


def _to_plain(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj):
        return {f.name: _to_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [_to_plain(v) for v in obj]
    return obj
