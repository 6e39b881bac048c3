"""Workcell scene families (numpy only): shelves, cubbies, cages, bins, tables, boards and
crates.

Each family draws a `Layout` from a seeded Generator: the cell's fixed primitives, the
regions where its goals are drawn (inside cells, between boards, above a bin floor, above and
under a table top) and the point a camera on a shell looks at. The checks that need the
robot (start clear, goal reachable with every link clear) live in `cfplan.stages.gen_scenes`.

A unit (shelf, cubby, bin, table) is built in its own frame: x away from the robot (into the
unit), y across it, z up, origin on the unit's near face at base height, turned by `yaw`
about the base z axis. Lengths in metres, base frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cfplan.config import (
    FAMILIES,
    BinConfig,
    BoardsConfig,
    CageConfig,
    CrateConfig,
    CubbyConfig,
    ScenesConfig,
    ShelfConfig,
    TableConfig,
)
from cfplan.core.geometry import BOX, CYLINDER, Primitives, make_primitive


@dataclass(frozen=True)
class Region:
    """An oriented box (centre (3,), half extents (3,), yaw about z) where goals are drawn."""

    centre: np.ndarray
    half: np.ndarray
    yaw: float

    def sample(self, rng: np.random.Generator) -> np.ndarray:
        local = rng.uniform(-self.half, self.half)
        return self.centre + _yaw_matrix(self.yaw) @ local


@dataclass(frozen=True)
class Layout:
    """A workcell: its primitives, goal regions with weights (G,), the point a camera looks
    at (3,) and the azimuth (rad, about z) round which camera poses are drawn."""

    family: str
    primitives: Primitives
    regions: tuple[Region, ...]
    weights: np.ndarray
    focus: np.ndarray
    view_azimuth: float

    def sample_goal(self, rng: np.random.Generator) -> np.ndarray:
        k = int(rng.choice(len(self.regions), p=self.weights / self.weights.sum()))
        return self.regions[k].sample(rng)


def _yaw_matrix(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _yaw_quaternion(yaw: float) -> np.ndarray:
    return np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])


class _Frame:
    """Collects a unit's boxes, cylinders and goal regions given in its own frame."""

    def __init__(self, origin: np.ndarray, yaw: float):
        self.origin = np.asarray(origin, float)
        self.yaw = float(yaw)
        self.R = _yaw_matrix(self.yaw)
        self.parts: list[Primitives] = []
        self.regions: list[Region] = []
        self.weights: list[float] = []

    def to_base(self, local) -> np.ndarray:
        return self.origin + self.R @ np.asarray(local, float)

    def box(self, centre, half, yaw: float = 0.0) -> None:
        q = _yaw_quaternion(self.yaw + yaw)
        self.parts.append(make_primitive(BOX, self.to_base(centre), half, q))

    def upright_cylinder(self, centre, radius: float, half_length: float) -> None:
        self.parts.append(make_primitive(CYLINDER, self.to_base(centre), (radius, half_length, 0)))

    def region(self, lo, hi, weight: float = 1.0) -> None:
        lo, hi = np.asarray(lo, float), np.asarray(hi, float)
        if np.all(hi > lo):
            self.regions.append(Region(self.to_base((lo + hi) / 2), (hi - lo) / 2, self.yaw))
            self.weights.append(weight)

    def layout(self, family: str, focus_local, view_azimuth: float | None = None) -> Layout:
        """view_azimuth None: the camera sits on the robot's side of the unit."""
        prims = Primitives.empty()
        for part in self.parts:
            prims = prims.concat(part)
        focus = self.to_base(focus_local)
        if view_azimuth is None:
            view_azimuth = float(np.arctan2(-focus[1], -focus[0]))
        return Layout(
            family, prims, tuple(self.regions), np.array(self.weights), focus, view_azimuth
        )


def _u(rng: np.random.Generator, bounds) -> float:
    return float(rng.uniform(bounds[0], bounds[1]))


def _i(rng: np.random.Generator, bounds) -> int:
    return int(rng.integers(bounds[0], bounds[1] + 1))


def _placed_frame(rng: np.random.Generator, cfg, base_z: float) -> _Frame:
    """A unit's frame at a drawn azimuth and distance, facing the robot (with jitter)."""
    azimuth = np.deg2rad(_u(rng, cfg.azimuth_deg))
    distance = _u(rng, cfg.distance)
    jitter = np.deg2rad(_u(rng, (-cfg.yaw_jitter_deg, cfg.yaw_jitter_deg)))
    origin = (distance * np.cos(azimuth), distance * np.sin(azimuth), base_z)
    return _Frame(np.array(origin), azimuth + jitter)


def _object_on(frame: _Frame, rng, x_range, y_range, floor_z: float, max_height: float) -> None:
    """A small box or upright cylinder standing on a surface at local height floor_z."""
    height = min(_u(rng, (0.03, 0.09)), max_height)
    if height <= 0.01:
        return
    x, y = _u(rng, x_range), _u(rng, y_range)
    if rng.random() < 0.5:
        half = (_u(rng, (0.015, 0.045)), _u(rng, (0.015, 0.045)), height / 2)
        frame.box((x, y, floor_z + height / 2), half, yaw=_u(rng, (0, np.pi)))
    else:
        frame.upright_cylinder((x, y, floor_z + height / 2), _u(rng, (0.015, 0.04)), height / 2)


# --------------------------------------------------------------------------- families


def shelf(rng: np.random.Generator, cfg: ShelfConfig) -> Layout:
    """Boards between side walls and a back panel; goals between the boards."""
    width, depth = _u(rng, cfg.width), _u(rng, cfg.depth)
    spacing, t = _u(rng, cfg.spacing), _u(rng, cfg.thickness)
    bottom = _u(rng, cfg.bottom)
    fitting = int(np.floor((cfg.max_top - bottom) / spacing)) + 1
    n_boards = max(2, min(_i(rng, cfg.boards), fitting))
    frame = _placed_frame(rng, cfg, 0.0)
    tops = bottom + spacing * np.arange(n_boards)
    for top in tops:
        frame.box((depth / 2, 0, top - t / 2), (depth / 2, width / 2, t / 2))
    z_lo, z_hi = bottom - t, tops[-1]
    z_mid, z_half = (z_lo + z_hi) / 2, (z_hi - z_lo) / 2
    for side in (-1, 1):
        frame.box((depth / 2, side * (width / 2 + t / 2), z_mid), (depth / 2, t / 2, z_half))
    frame.box((depth + t / 2, 0, z_mid), (t / 2, width / 2 + t, z_half))
    free = spacing - t
    for top in tops[:-1]:
        for _ in range(_i(rng, cfg.objects_per_board)):
            _object_on(
                frame,
                rng,
                (0.05, depth - 0.05),
                (-width / 2 + 0.05, width / 2 - 0.05),
                top,
                free - 0.06,
            )
        frame.region((0.0, -width / 2, top), (depth, width / 2, top + free))
    return frame.layout("shelf", (depth / 2, 0, (z_lo + z_hi) / 2))


def cubby(rng: np.random.Generator, cfg: CubbyConfig) -> Layout:
    """A grid of open cells (rows x columns) with walls and a back panel; goals in cells."""
    rows, cols = _i(rng, cfg.rows), _i(rng, cfg.columns)
    cw, ch = _u(rng, cfg.cell_width), _u(rng, cfg.cell_height)
    depth, t = _u(rng, cfg.depth), _u(rng, cfg.thickness)
    bottom = _u(rng, cfg.bottom)
    frame = _placed_frame(rng, cfg, 0.0)
    width = cols * cw + (cols + 1) * t
    floors = bottom + np.arange(rows + 1) * (ch + t)
    for floor in floors:  # board k spans [floor - t, floor]
        frame.box((depth / 2, 0, floor - t / 2), (depth / 2, width / 2, t / 2))
    z_lo, z_hi = bottom - t, floors[-1]
    z_mid, z_half = (z_lo + z_hi) / 2, (z_hi - z_lo) / 2
    walls = -width / 2 + t / 2 + np.arange(cols + 1) * (cw + t)
    for y in walls:
        frame.box((depth / 2, y, z_mid), (depth / 2, t / 2, z_half))
    frame.box((depth + t / 2, 0, z_mid), (t / 2, width / 2, z_half))
    for floor in floors[:-1]:
        for y_left, y_right in zip(walls[:-1] + t / 2, walls[1:] - t / 2, strict=True):
            if rng.random() < cfg.object_probability:
                _object_on(
                    frame,
                    rng,
                    (0.05, depth - 0.05),
                    (y_left + 0.04, y_right - 0.04),
                    floor,
                    ch - 0.06,
                )
            near, far = depth * cfg.goal_depth[0], depth * cfg.goal_depth[1]
            frame.region((near, y_left, floor), (far, y_right, floor + ch - t))
    return frame.layout("cubby", (depth / 2, 0, (z_lo + z_hi) / 2))


def cage(rng: np.random.Generator, cfg: CageConfig) -> Layout:
    """Posts and rails round the workspace, a top frame and cross bars; goals near bars.
    Some posts and rails are left out: the cage's openings."""
    front, back = _u(rng, cfg.front), _u(rng, cfg.back)
    half_w, height = _u(rng, cfg.half_width), _u(rng, cfg.height)
    r = _u(rng, cfg.bar_radius)
    frame = _Frame(np.zeros(3), 0.0)
    post_half = (height - cfg.floor) / 2
    post_z = (height + cfg.floor) / 2
    corners = [(front, -half_w), (front, half_w), (back, half_w), (back, -half_w)]
    bars: list[tuple[np.ndarray, np.ndarray]] = []  # (centre, half) of every straight bar

    def bar(centre, half) -> None:
        frame.box(centre, half)
        bars.append((np.asarray(centre, float), np.asarray(half, float)))

    for a, b in zip(corners, corners[1:] + corners[:1], strict=True):
        a, b = np.array(a), np.array(b)
        span = np.linalg.norm(b - a)
        along_x = abs(b[0] - a[0]) > abs(b[1] - a[1])
        mid = (a + b) / 2
        half = (span / 2 + r, r, r) if along_x else (r, span / 2 + r, r)
        bar((mid[0], mid[1], height), half)  # the top frame: always there
        n_posts = max(1, int(span / _u(rng, cfg.post_spacing)))
        for k in range(n_posts):  # the corner a and the posts between a and b
            if k > 0 and rng.random() < cfg.gap_probability:
                continue
            p = a + (b - a) * k / n_posts
            frame.upright_cylinder((p[0], p[1], post_z), r, post_half)
            bars.append((np.array([p[0], p[1], post_z]), np.array([r, r, post_half])))
        for _ in range(_i(rng, cfg.rails)):
            if rng.random() < cfg.gap_probability:
                continue
            bar((mid[0], mid[1], _u(rng, (0.1, height - 0.15))), half)
    for _ in range(_i(rng, cfg.cross_bars)):
        z = _u(rng, (0.6, height - 0.05))
        if rng.random() < 0.5:
            bar((_u(rng, (0.25, front - 0.1)), 0.0, z), (r, half_w, r))
        else:
            bar(
                ((front + back) / 2, _u(rng, (-half_w + 0.1, half_w - 0.1)), z),
                ((front - back) / 2, r, r),
            )
    reach_lo, reach_hi = np.array([0.15, -0.75, -0.1]), np.array([0.85, 0.75, 1.0])
    for centre, half in bars:
        lo = np.maximum(centre - half - 0.1, reach_lo)
        hi = np.minimum(centre + half + 0.1, reach_hi)
        frame.region(lo, hi)
    return frame.layout("cage", ((front + back) / 2 + 0.2, 0.0, height / 2), view_azimuth=0.0)


def open_bin(rng: np.random.Generator, cfg: BinConfig) -> Layout:
    """An open-top box whose inner floor may lie below the base; goals above its floor."""
    length, width = _u(rng, cfg.length), _u(rng, cfg.width)
    wall, t = _u(rng, cfg.wall_height), _u(rng, cfg.thickness)
    floor = _u(rng, cfg.floor)
    frame = _placed_frame(rng, cfg, floor)  # origin: the inner floor's centre
    frame.box((0, 0, -t / 2), (length / 2 + t, width / 2 + t, t / 2))
    for side in (-1, 1):
        frame.box((side * (length / 2 + t / 2), 0, wall / 2), (t / 2, width / 2 + t, wall / 2))
        frame.box((0, side * (width / 2 + t / 2), wall / 2), (length / 2, t / 2, wall / 2))
    for _ in range(_i(rng, cfg.objects)):
        _object_on(
            frame,
            rng,
            (-length / 2 + 0.05, length / 2 - 0.05),
            (-width / 2 + 0.05, width / 2 - 0.05),
            0.0,
            wall - 0.02,
        )
    frame.region((-length / 2, -width / 2, 0.0), (length / 2, width / 2, wall + 0.05))
    return frame.layout("bin", (0, 0, wall / 2))


def table(rng: np.random.Generator, cfg: TableConfig) -> Layout:
    """A top on four legs, objects on it; goals just above it and just under it."""
    top = _u(rng, cfg.top)
    length, width = _u(rng, cfg.length), _u(rng, cfg.width)
    t, leg = _u(rng, cfg.thickness), _u(rng, cfg.leg_size)
    frame = _placed_frame(rng, cfg, top)  # origin: the near edge of the top surface
    frame.box((length / 2, 0, -t / 2), (length / 2, width / 2, t / 2))
    leg_half = cfg.leg_length / 2
    for x in (leg / 2 + 0.02, length - leg / 2 - 0.02):
        for y in (-width / 2 + leg / 2 + 0.02, width / 2 - leg / 2 - 0.02):
            frame.box((x, y, -t - leg_half), (leg / 2, leg / 2, leg_half))
    for _ in range(_i(rng, cfg.objects)):
        _object_on(
            frame, rng, (0.05, length - 0.05), (-width / 2 + 0.05, width / 2 - 0.05), 0.0, 0.2
        )
    above, under = 1.0 - cfg.under_probability, cfg.under_probability
    frame.region((0.0, -width / 2, 0.0), (length, width / 2, 0.12), above)
    near, far = cfg.under_reach[0], min(length, cfg.under_reach[1])
    frame.region((near, -width / 2, -t - 0.12), (far, width / 2, -t), under)
    return frame.layout("table", (length / 2, 0, 0.1))


def boards(rng: np.random.Generator, cfg: BoardsConfig) -> Layout:
    """Upright boards side by side on a table top, running away from the robot, a back board
    behind them; goals between two neighbouring boards, part of the way in."""
    top, length = _u(rng, cfg.top), _u(rng, cfg.length)
    height, t = _u(rng, cfg.height), _u(rng, cfg.thickness)
    gaps = [_u(rng, cfg.gap) for _ in range(_i(rng, cfg.boards) - 1)]
    frame = _placed_frame(rng, cfg, top)  # origin: the open side, on the table top
    width = sum(gaps) + t * (len(gaps) + 1)
    frame.box((length / 2 + 0.05, 0, -0.015), (length / 2 + 0.1, width / 2 + 0.1, 0.015))
    frame.box((length + t / 2, 0, height / 2), (t / 2, width / 2, height / 2))  # the back
    y = -width / 2 + t / 2
    lo_in, hi_in = cfg.goal_depth[0] * length, cfg.goal_depth[1] * length
    for k in range(len(gaps) + 1):
        frame.box((length / 2, y, height / 2), (length / 2, t / 2, height / 2))
        if k < len(gaps):  # the slot to the next board, a hand's clearance off each side
            inner = y + t / 2
            frame.region((lo_in, inner + 0.05, 0.06), (hi_in, inner + gaps[k] - 0.05, 0.5 * height))
            y += gaps[k] + t
    return frame.layout("boards", (length / 2, 0, height / 2))


def crate(rng: np.random.Generator, cfg: CrateConfig) -> Layout:
    """A cage of square bars on a table top, open on the side facing the robot: corner posts
    and a top frame, bars across the back, the two sides and the top; goals inside."""
    top, length, width = _u(rng, cfg.top), _u(rng, cfg.length), _u(rng, cfg.width)
    height, b = _u(rng, cfg.height), _u(rng, cfg.bar_half)
    spacing = _u(rng, cfg.bar_spacing)
    frame = _placed_frame(rng, cfg, top)  # origin: the open side, on the table top
    frame.box((length / 2 + 0.05, 0, -0.015), (length / 2 + 0.1, width / 2 + 0.1, 0.015))
    half_w = width / 2
    for y in (-half_w, half_w):  # the corner posts and the top frame's long edges
        for x in (0.0, length):
            frame.box((x, y, height / 2), (b, b, height / 2))
        frame.box((length / 2, y, height), (length / 2 + b, b, b))
    for x in (0.0, length):  # the top frame's short edges
        frame.box((x, 0, height), (b, half_w + b, b))
    across = _between(-half_w, half_w, spacing)
    along = _between(0.0, length, spacing)
    for y in across:  # the back
        frame.box((length, y, height / 2), (b, b, height / 2))
    for x in along:  # the sides and the top
        for y in (-half_w, half_w):
            frame.box((x, y, height / 2), (b, b, height / 2))
        frame.box((x, 0, height), (b, half_w + b, b))
    near, far = cfg.goal_depth[0] * length, cfg.goal_depth[1] * length
    frame.region((near, -half_w + 0.06, 0.06), (far, half_w - 0.06, height - 0.06))
    return frame.layout("crate", (length / 2, 0, height / 2))


def _between(lo: float, hi: float, spacing: float) -> np.ndarray:
    """Bar positions strictly between lo and hi, evenly spread, at most `spacing` apart."""
    n = max(1, int(np.ceil((hi - lo) / spacing)))
    return lo + (hi - lo) * np.arange(1, n) / n


def sample_layout(family: str, rng: np.random.Generator, cfg: ScenesConfig) -> Layout:
    """The layout of one workcell of `family` (not 'paper' or 'mixed')."""
    builders = {
        "shelf": (shelf, cfg.shelf),
        "cubby": (cubby, cfg.cubby),
        "cage": (cage, cfg.cage),
        "bin": (open_bin, cfg.bin),
        "table": (table, cfg.table),
        "boards": (boards, cfg.boards),
        "crate": (crate, cfg.crate),
    }
    build, section = builders[family]
    return build(rng, section)


def draw_family(rng: np.random.Generator, cfg: ScenesConfig) -> str:
    """The family of one scene: cfg.family, or a weighted draw for 'mixed'."""
    if cfg.family != "mixed":
        return cfg.family
    w = np.asarray(cfg.mixed.weights(), float)
    return FAMILIES[int(rng.choice(len(FAMILIES), p=w / w.sum()))]
