"""The scenes section: workcell families, the mixed draw and the random start and goal."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

from cfplan.config.checks import (
    BoxRegion,
    Problems,
    Range,
    _check,
    _non_negative,
    _ordered,
    _positive,
    _within,
)

FAMILIES = ("paper", "shelf", "cubby", "cage", "bin", "table", "boards", "crate")
Family = Literal[
    "paper", "shelf", "cubby", "cage", "bin", "table", "boards", "crate", "mixed"
]


def _placement_problems(obj: Any, out: Problems) -> None:
    """A unit placed round the robot: azimuth (deg, about z from the base x axis) and
    distance (m, base z axis to the unit's front or centre)."""
    _ordered(obj, out, "azimuth_deg", low=None)
    _ordered(obj, out, "distance")
    _check(out, obj.distance[0] > 0, "distance", "must be positive")


def _goal_depth_problems(obj: Any, out: Problems) -> None:
    """goal_depth: how far in the goals lie, as shares of a unit's depth, within [0, 1]."""
    inside = 0 <= obj.goal_depth[0] and obj.goal_depth[1] <= 1
    _check(out, inside, "goal_depth", "must lie in [0, 1]")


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
    # where in a cell the goals lie, as shares of its depth from the open side ((0.6, 1):
    # at the back of the cell, where the field must reach in past the walls)
    goal_depth: Range = (0.0, 1.0)

    def problems(self) -> Problems:
        out: Problems = []
        _ordered(self, out, "rows", "columns", "cell_width", "cell_height", "depth")
        _ordered(self, out, "thickness", "goal_depth")
        _goal_depth_problems(self, out)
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
    # how far in from the near edge the goals under the top lie (m; at most the top's
    # length): (0.2, 0.5) puts them deep under it
    under_reach: Range = (0.0, 0.35)

    def problems(self) -> Problems:
        out: Problems = []
        _ordered(self, out, "length", "width", "thickness", "leg_size", "objects", "under_reach")
        _ordered(self, out, "top", low=None)
        _check(out, self.thickness[0] > 0, "thickness", "must be positive")
        _check(out, self.leg_size[0] > 0, "leg_size", "must be positive")
        _positive(self, out, "leg_length")
        _check(out, 0 <= self.under_probability <= 1, "under_probability", "must be in [0, 1]")
        _non_negative(self, out, "yaw_jitter_deg")
        _placement_problems(self, out)
        return out


@dataclass(frozen=True)
class BoardsConfig:
    """Boards: upright boards standing side by side on a table top, running away from the
    robot, a back board behind them; goals between two boards, part of the way in (reached
    from the open side facing the robot or from above: the field's agents stall in front)."""

    top: Range = (0.0, 0.2)  # z of the table top, base frame
    length: Range = (0.3, 0.45)  # radial: the boards' length
    height: Range = (0.3, 0.45)
    gap: Range = (0.16, 0.26)  # between two neighbouring boards
    boards: tuple[int, int] = (2, 4)
    thickness: Range = (0.01, 0.02)
    goal_depth: Range = (0.35, 0.8)  # how far in, as a share of the length from the open side
    azimuth_deg: Range = (-50.0, 50.0)
    distance: Range = (0.35, 0.5)  # base z axis to the boards' open side
    yaw_jitter_deg: float = 10.0

    def problems(self) -> Problems:
        out: Problems = []
        _ordered(self, out, "length", "height", "gap", "boards", "thickness", "goal_depth")
        _ordered(self, out, "top", low=None)
        _check(out, self.thickness[0] > 0, "thickness", "must be positive")
        _check(out, self.boards[0] >= 2, "boards", "needs at least 2 boards (one gap)")
        _goal_depth_problems(self, out)
        _non_negative(self, out, "yaw_jitter_deg")
        _placement_problems(self, out)
        return out


@dataclass(frozen=True)
class CrateConfig:
    """Crate: a cage of thin bars on a table top, open on the side facing the robot (bars on
    the back, the two sides and the top); goals inside it, part of the way in (seen and
    reached through the open side, the bars in the way of any other)."""

    top: Range = (0.0, 0.2)  # z of the table top, base frame
    length: Range = (0.3, 0.42)  # inner, radial
    width: Range = (0.3, 0.42)
    height: Range = (0.3, 0.4)
    bar_half: Range = (0.006, 0.012)  # half the side of a bar's square section
    bar_spacing: Range = (0.06, 0.1)  # between neighbouring bars, centre to centre
    goal_depth: Range = (0.4, 0.85)  # how far in, as a share of the length
    azimuth_deg: Range = (-50.0, 50.0)
    distance: Range = (0.35, 0.5)  # base z axis to the open side
    yaw_jitter_deg: float = 10.0
    # IK rest poses drawn for a goal inside (scenes.ik_random_seeds, where larger, wins):
    # from the start and home poses alone IK rarely finds a hand pose clear of the bars
    ik_random_seeds: int = 30

    def problems(self) -> Problems:
        out: Problems = []
        _within(self, out, "ik_random_seeds", 0, 1000)
        _ordered(self, out, "length", "width", "height", "bar_half", "bar_spacing", "goal_depth")
        _ordered(self, out, "top", low=None)
        _check(out, self.bar_half[0] > 0, "bar_half", "must be positive")
        _check(
            out,
            self.bar_spacing[0] > 4 * self.bar_half[1],
            "bar_spacing",
            "must leave a gap of at least two bar widths",
        )
        _goal_depth_problems(self, out)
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
    boards: float = 0.0  # 0: mixed scenes of earlier datasets regenerate as they were made
    crate: float = 0.0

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
    # IK rest poses drawn uniformly in the joint limits, tried per goal after the start and
    # home poses fail: goals deep under a table need an arm stretched below the top, which
    # IK from those two poses does not find (0: scenes made before stay as they were)
    ik_random_seeds: int = 0
    clutter: tuple[int, int] = (0, 3)
    shelf: ShelfConfig = field(default_factory=ShelfConfig)
    cubby: CubbyConfig = field(default_factory=CubbyConfig)
    cage: CageConfig = field(default_factory=CageConfig)
    bin: BinConfig = field(default_factory=BinConfig)
    table: TableConfig = field(default_factory=TableConfig)
    boards: BoardsConfig = field(default_factory=BoardsConfig)
    crate: CrateConfig = field(default_factory=CrateConfig)
    mixed: MixedConfig = field(default_factory=MixedConfig)
    # An obstacle that moves during the task (scenes.motion, drawn from its own random
    # stream, so static scenes stay as they were): none, one kind, or each kind in turn.
    motion: Literal["none", "cross", "drop", "block", "mixed"] = "none"
    mover_speed: Range = (0.1, 0.5)  # m/s
    block_time: Range = (1.0, 3.0)  # s a blocking mover stays in front of the goal

    def problems(self) -> Problems:
        out: Problems = []
        _ordered(self, out, "mover_speed", "block_time")
        _check(out, self.mover_speed[0] > 0, "mover_speed", "must be positive")
        _check(out, self.block_time[1] <= 60.0, "block_time", "must lie within 60 s")
        _ordered(self, out, "n_floating", "floating_half_extent", "floating_radius")
        _ordered(self, out, "floating_cylinder_half_length", "pillar_radius", "pillar_distance")
        _ordered(self, out, "wall_distance", "desk_front")
        _ordered(self, out, "desk_top", low=None)
        _positive(self, out, "pillar_height", "max_attempts")
        _within(self, out, "max_attempts", 1, 1_000_000)
        _non_negative(self, out, "blockers", "blocker_offset", "goal_clearance")
        _non_negative(self, out, "goal_min_distance", "start_q_noise", "start_clearance")
        _non_negative(self, out, "arm_clearance", "goal_arm_clearance", "ik_random_seeds")
        _within(self, out, "ik_random_seeds", 0, 1000)
        _ordered(self, out, "surface_distance", "clutter")
        _check(out, self.surface_distance[0] > 0, "surface_distance", "must be positive")
        for name in ("wall_size", "desk_size"):
            _check(out, min(getattr(self, name)) > 0, name, "sizes must be positive")
        return out
