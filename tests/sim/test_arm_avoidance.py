"""Whole-arm avoidance: the controller's velocity dampers on the sphere model, and the
arm-aware agents, on hand-built cells whose obstacles the planner sees as voxel spheres."""

import numpy as np

from cfplan.config import load_config
from cfplan.core.geometry import BOX, Primitives, make_primitive
from cfplan.planner.gains import default_gains
from cfplan.robot import kinematics as kin
from cfplan.robot.distance import VoxelGrid, arm_clearance, check_path
from cfplan.sim.rollout import Controller, run_rollout
from cfplan.sim.world import SimWorld

Q_READY = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
WHOLE_ARM = load_config()
POINT_ONLY = load_config(None, ["planner.arm_aware=false", "rollout.arm_avoidance=false"])


def solid_voxels(prims: list[tuple[tuple, tuple]], pitch: float = 0.03) -> np.ndarray:
    """Boxes (centre, half extents) filled with spheres (N, 4) on a grid of `pitch`."""
    out = []
    for centre, half in prims:
        axes = [
            np.arange(c - h + pitch / 2, c + h, pitch) if 2 * h > pitch else np.array([c])
            for c, h in zip(centre, half, strict=True)
        ]
        grid = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        out.append(np.column_stack([grid, np.full(len(grid), 0.87 * pitch)]))
    return np.vstack(out)


def boxes(prims) -> Primitives:
    out = Primitives.empty()
    for centre, half in prims:
        out = out.concat(make_primitive(BOX, centre, half))
    return out


def roll(cfg, cell, start_q, goal, gains=None):
    prims = boxes(cell)
    voxels = solid_voxels(cell)
    with SimWorld() as world:
        world.set_obstacles(prims)
        p = default_gains(cfg.planner) if gains is None else gains
        return run_rollout(world, prims, voxels, start_q, goal, p, cfg), voxels


def test_a_post_in_the_forearms_sweep_stops_the_point_planner_not_the_whole_arm():
    """The end effector's straight path passes under the post; the forearm sweeps into it."""
    post = [((0.3, 0.0, 0.72), (0.02, 0.02, 0.16))]
    start, end = Q_READY.copy(), Q_READY.copy()
    start[0], end[0] = -0.7, 0.7
    goal = kin.ee_position(end)
    point, _ = roll(POINT_ONLY, post, start, goal)
    assert point.contact and not point.cost.success
    arm, voxels = roll(WHOLE_ARM, post, start, goal)
    assert arm.cost.success and not arm.contact
    assert not check_path(arm.q, VoxelGrid.build(voxels)).contact


SHELF = [
    ((0.71, 0.0, 0.34), (0.15, 0.35, 0.01)),  # board below the goal (top face 0.35)
    ((0.71, 0.0, 0.76), (0.15, 0.35, 0.01)),  # board above
    ((0.71, 0.0, 0.04), (0.15, 0.35, 0.01)),
    ((0.71, 0.36, 0.44), (0.15, 0.01, 0.32)),  # side walls
    ((0.71, -0.36, 0.44), (0.15, 0.01, 0.32)),
    ((0.87, 0.0, 0.44), (0.01, 0.37, 0.32)),  # back panel
]


def test_a_goal_inside_a_shelf_cell_is_reached_from_the_front_without_link_contact():
    goal = np.array([0.68, 0.0, 0.43])  # 8 cm above the lower board, 13 cm inside the cell
    start = Q_READY.copy()
    start[1], start[3] = -0.6, -2.4  # end effector 27 cm in front of the shelf
    r, voxels = roll(WHOLE_ARM, SHELF, start, goal)
    assert r.cost.success and not r.contact
    assert not check_path(r.q, VoxelGrid.build(voxels)).contact


def wall_beside_the_arm(q: np.ndarray, clearance: float, side: float = 1.0) -> np.ndarray:
    """Voxels of a wall y = const beside the elbow at q, on the side sign(side), placed so
    the arm's sphere model is `clearance` from them."""
    elbow = kin.arm_spheres(q)[kin.SPHERE_BODY == 4][0]

    def wall(offset: float) -> np.ndarray:
        centre = (elbow[0], elbow[1] + np.sign(side) * offset, elbow[2])
        return solid_voxels([(centre, (0.12, 0.015, 0.12))])

    lo, hi = 0.0, 0.5
    for _ in range(40):  # bisection on the wall's offset
        mid = (lo + hi) / 2
        if arm_clearance(q, VoxelGrid.build(wall(mid))) < clearance:
            lo = mid
        else:
            hi = mid
    return wall(hi)


def hold_target(q, rest, grid, pull: float, steps: int = 100) -> list[np.ndarray]:
    """Joint configurations of the tracking controller with its target held still and a
    pull of gain `pull` towards `rest`, avoiding the voxels of grid (None: no avoidance)."""
    controller = Controller(grid, WHOLE_ARM.rollout, null_gain=pull)
    target = kin.ee_position(q)
    qs = [q]
    for _ in range(steps):
        q = controller.step(q, target, rest)
        qs.append(q)
    return qs


def test_avoidance_never_reduces_the_clearance_while_the_target_is_held():
    """Inside the dampers' stop distance, with the target held and no other motion asked
    for, the controller only moves the arm away: the clearance never shrinks."""
    cfg = WHOLE_ARM.rollout
    q = Q_READY.copy()
    voxels = wall_beside_the_arm(q, 0.5 * cfg.avoid_stop)
    grid = VoxelGrid.build(voxels)
    clearances = [arm_clearance(c, grid) for c in hold_target(q, q, grid, 0.0)]
    assert np.all(np.diff(clearances) >= -1e-9), np.diff(clearances).min()
    assert clearances[-1] >= cfg.avoid_stop - 1e-4


def test_dampers_halt_a_pull_into_a_wall_that_alone_would_hit_it():
    cfg = WHOLE_ARM.rollout
    q = Q_READY.copy()
    rest = q.copy()
    rest[2] = 1.0  # the posture pull swings the elbow sideways (the arm's self-motion)
    swing = hold_target(q, rest, None, 1.0, steps=20)
    side = (
        kin.arm_spheres(swing[-1])[kin.SPHERE_BODY == 4][0, 1]
        - kin.arm_spheres(q)[kin.SPHERE_BODY == 4][0, 1]
    )
    voxels = wall_beside_the_arm(q, 0.03, side)
    grid = VoxelGrid.build(voxels)
    held = [arm_clearance(c, grid) for c in hold_target(q, rest, grid, 1.0)]
    free = [arm_clearance(c, grid) for c in hold_target(q, rest, None, 1.0)]
    assert min(free) < 0  # without dampers: into the wall
    assert min(held) > 0.5 * cfg.avoid_stop
