"""Workcell layouts: each family's structure, goal regions and determinism (numpy only)."""

import numpy as np
import pytest

from cfplan.config import FAMILIES, load_config
from cfplan.core.geometry import BOX, clearance
from cfplan.scenes import families

CFG = load_config(None).scenes
CELLS = [f for f in FAMILIES if f != "paper"]


def layouts(family: str, n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    return [families.sample_layout(family, rng, CFG) for _ in range(n)]


@pytest.mark.parametrize("family", CELLS)
def test_layouts_are_seeded_and_have_goal_regions(family):
    first, again = layouts(family, 5), layouts(family, 5)
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a.primitives.position, b.primitives.position)
        assert a.family == family and len(a.primitives) >= 4
        assert len(a.regions) == len(a.weights) >= 1 and np.all(a.weights >= 0)
        assert np.all(np.isfinite(a.primitives.size)) and np.all(a.primitives.size >= 0)


@pytest.mark.parametrize("family", CELLS)
def test_goal_draws_include_pre_grasp_points_near_a_surface(family):
    """Within the regions, a useful share of points lies 3-10 cm from the nearest surface
    (the generator keeps those), and none of them is far outside the structure."""
    rng = np.random.default_rng(1)
    shares = []
    for layout in layouts(family, 8):
        goals = np.array([layout.sample_goal(rng) for _ in range(300)])
        gap = clearance(goals, layout.primitives)
        shares.append(np.mean((gap >= 0.03) & (gap <= 0.10)))
        assert gap.max() < 0.5
    assert np.mean(shares) > 0.15, shares


def test_shelf_boards_follow_the_config():
    """Boards are the flat boxes as wide as the shelf: their count is in scenes.shelf.boards."""
    lo, hi = CFG.shelf.boards
    for layout in layouts("shelf", 20):
        p = layout.primitives
        flat = (p.kind == BOX) & (p.size[:, 2] <= CFG.shelf.thickness[1] / 2 + 1e-9)
        flat &= p.size[:, 1] >= CFG.shelf.width[0] / 2 - 1e-9
        assert lo <= flat.sum() <= hi
        assert len(layout.regions) == flat.sum() - 1  # one cell between two boards


def test_bins_reach_below_the_base_and_tables_have_goals_underneath():
    floors = [lay.regions[0].centre[2] - lay.regions[0].half[2] for lay in layouts("bin", 30)]
    assert min(floors) < 0.0 < max(floors)
    for layout in layouts("table", 5):
        top = layout.primitives.position[0, 2] + layout.primitives.size[0, 2]
        under = [r for r in layout.regions if r.centre[2] < top - 0.03]
        assert len(under) == 1 and under[0].centre[2] + under[0].half[2] < top


def test_mixed_draws_families_by_weight():
    rng = np.random.default_rng(3)
    mixed = load_config(None, ["scenes.family=mixed", "scenes.mixed.cage=0"]).scenes
    drawn = [families.draw_family(rng, mixed) for _ in range(600)]
    assert "cage" not in drawn
    # boards and crate: weight 0 unless set
    assert set(drawn) == set(FAMILIES) - {"cage", "boards", "crate"}
    shelf = load_config(None, ["scenes.family=shelf"]).scenes
    assert families.draw_family(rng, shelf) == "shelf"


def test_boards_goals_lie_in_a_slot_between_two_boards_below_their_tops():
    """In each board's own frame (the unit turned by its yaw): a goal sample has a board on
    either side within the slot's width, and lies below the boards' top."""
    for layout in layouts("boards", 8, seed=4):
        rng = np.random.default_rng(0)
        thin = layout.primitives.size[:, 1] < 0.011  # the boards: half thickness <= 1 cm
        boards = layout.primitives.position[thin]
        tops = boards[:, 2] + layout.primitives.size[thin, 2]
        assert len(boards) >= 2
        for _ in range(20):
            goal = layout.sample_goal(rng)
            assert goal[2] < tops.min()
            region = layout.regions[0]
            c, s_ = np.cos(region.yaw), np.sin(region.yaw)
            across = -s_ * (boards[:, 0] - goal[0]) + c * (boards[:, 1] - goal[1])
            assert (across > 0.04).any() and (across < -0.04).any()  # a board on each side


def test_deep_options_put_goals_far_in_and_leave_the_default_scenes_as_they_were():
    import dataclasses

    deep_table = dataclasses.replace(CFG.table, under_reach=(0.2, 0.5))
    deep_cubby = dataclasses.replace(CFG.cubby, goal_depth=(0.6, 1.0))
    for seed in range(5):
        plain = families.table(np.random.default_rng(seed), CFG.table)
        deep = families.table(np.random.default_rng(seed), deep_table)
        np.testing.assert_array_equal(plain.primitives.position, deep.primitives.position)
        length = 2 * plain.primitives.size[0, 0]
        top = plain.primitives.position[0, 2] + plain.primitives.size[0, 2]
        (under,) = [r for r in deep.regions if r.centre[2] < top - 0.03]
        assert under.half[0] == pytest.approx((min(length, 0.5) - 0.2) / 2)
        (shallow,) = [r for r in plain.regions if r.centre[2] < top - 0.03]
        assert shallow.half[0] == pytest.approx(min(length, 0.35) / 2)
        assert np.linalg.norm(under.centre[:2]) > np.linalg.norm(shallow.centre[:2])  # farther in
        cells = families.cubby(np.random.default_rng(seed), CFG.cubby)
        back = families.cubby(np.random.default_rng(seed), deep_cubby)
        for a, b in zip(cells.regions, back.regions, strict=True):
            assert b.half[0] == pytest.approx(0.4 * a.half[0])  # the back 40 % of each cell


def test_crate_goals_lie_inside_bars_on_every_side_but_the_open_one():
    """Seen from a goal, bars stand behind it, on both sides and above; towards the robot
    (the open side) the way out is free of bars."""
    for layout in layouts("crate", 6, seed=2):
        (region,) = layout.regions
        goal = region.centre
        yaw = region.yaw
        inward = np.array([np.cos(yaw), np.sin(yaw), 0.0])
        side = np.array([-np.sin(yaw), np.cos(yaw), 0.0])
        local = (layout.primitives.position - goal) @ np.column_stack([inward, side, [0, 0, 1]])
        bars = local[1:]  # the first primitive is the table top
        assert (bars[:, 0] > 0.02).any()  # behind
        assert (bars[:, 1] > 0.05).any() and (bars[:, 1] < -0.05).any()  # both sides
        assert (bars[:, 2] > 0.05).any()  # above
        # the open side: the straight line from the goal out towards the robot meets no bar
        ray = goal[None] - inward[None] * np.linspace(0.0, 0.6, 61)[:, None]
        assert clearance(ray, layout.primitives.select(slice(1, None))).min() > 0
