"""The arm against obstacles: grid clearances, surface normals and cell floors against brute force,
the distance to true primitives against numpy's signed distance."""

from __future__ import annotations

import numpy as np

from cfplan.robot import kinematics as kin
from cfplan.robot.clearance import (
    arm_primitive_clearance,
    primitive_args,
    sphere_clearances,
    surface_normals,
)
from cfplan.robot.distance import VoxelGrid, arm_clearance
from cfplan.robot.panda import Q_LOWER, Q_UPPER

Q = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])


def test_arm_to_primitive_clearance_equals_the_numpy_signed_distance():
    from cfplan.core.geometry import (
        BOX,
        CYLINDER,
        SPHERE,
        Primitives,
        make_primitive,
        random_quaternion,
        signed_distance,
    )

    rng = np.random.default_rng(2)
    prims = Primitives.empty()
    for kind in (BOX, SPHERE, CYLINDER, BOX, CYLINDER):
        size = rng.uniform(0.02, 0.2, 3)
        position = rng.uniform([-0.2, -0.5, 0.0], [0.7, 0.5, 0.8])
        prims = prims.concat(make_primitive(kind, position, size, random_quaternion(rng)))
    for q in random_configurations(10, seed=4):
        arm = kin.arm_spheres(q)
        expected = (signed_distance(arm[:, :3], prims) - arm[:, 3:]).min()
        got = arm_primitive_clearance(arm, primitive_args(prims))
        np.testing.assert_allclose(got, expected, atol=1e-12)
    assert arm_primitive_clearance(arm, primitive_args(Primitives.empty())) == np.inf


def brute_force(q, voxels):
    arm = kin.arm_spheres(q)
    d = np.linalg.norm(arm[:, None, :3] - voxels[None, :, :3], axis=2)
    return (d - arm[:, None, 3] - voxels[None, :, 3]).min()


def brute_force_normals(arm, voxels, horizon, tau):
    """Per arm sphere: min(horizon, clearance) and the exp(-(d - d_min) / tau)-weighted mean
    direction from the voxels within horizon (surface_normals' definition)."""
    gap = arm[:, None, :3] - voxels[None, :, :3]
    dc = np.linalg.norm(gap, axis=2)
    d = dc - arm[:, None, 3] - voxels[None, :, 3]
    clear = np.minimum(d.min(axis=1), horizon)
    near = d < horizon
    w = np.where(near, np.exp(-(d - clear[:, None]) / tau) / dc, 0.0)
    m = (w[:, :, None] * gap).sum(axis=1)
    norm = np.linalg.norm(m, axis=1, keepdims=True)
    return clear, np.divide(m, norm, out=np.zeros_like(m), where=norm > 0)


def test_grid_clearance_equals_brute_force():
    rng = np.random.default_rng(0)
    voxels = np.column_stack([rng.uniform(-0.8, 0.8, (1500, 3)), np.full(1500, 0.03)])
    grid = VoxelGrid.build(voxels)
    for q in Q + rng.uniform(-0.5, 0.5, (20, 7)):
        exact = brute_force(q, voxels)
        got = arm_clearance(q, grid, horizon=2.0)
        assert abs(got - exact) < 1e-12


def test_cell_floors_bound_the_distance_to_every_sphere_from_anywhere_in_the_cell():
    """The floor lets a query skip a cell's neighbourhood: it must never exceed the true
    distance from a point of the cell to the nearest sphere surface."""
    rng = np.random.default_rng(1)
    # a wall and a few blobs, as voxels of a cell are laid out
    wall = np.column_stack([np.full(400, 0.5), rng.uniform(-0.3, 0.3, (400, 2))])
    blobs = rng.normal([0.1, 0.2, 0.3], 0.05, (200, 3))
    voxels = np.column_stack([np.vstack([wall, blobs]), rng.uniform(0.015, 0.03, 600)])
    grid = VoxelGrid.build(voxels)
    points = rng.uniform(grid.grid_lo, grid.grid_lo + grid.dims * grid.cell_size, (5000, 3))
    cells = np.floor((points - grid.grid_lo) / grid.cell_size).astype(int)
    flat = (cells[:, 0] * grid.dims[1] + cells[:, 1]) * grid.dims[2] + cells[:, 2]
    true = (np.linalg.norm(points[:, None] - voxels[None, :, :3], axis=2) - voxels[:, 3]).min(1)
    assert np.all(grid.floor[flat] <= np.maximum(true, 0.0) + 1e-12)  # inside a sphere: 0
    assert np.mean(grid.floor[flat] > 0.05) > 0.2  # and it is not trivially 0


def test_cell_floors_equal_the_minimum_over_every_box_bit_for_bit():
    """The pruned floors are the plain minimum over every occupied cell's box of the
    squared gaps summed x, y, z, bit for bit (20 random grids, three cell sizes)."""
    from cfplan.core.grid import grid_of
    from cfplan.robot.clearance import cell_floors
    from cfplan.robot.distance import cell_boxes

    rng = np.random.default_rng(4)
    for _ in range(20):
        n = int(rng.integers(1, 600))
        centres = rng.uniform(-0.8, 0.8, (n, 3)) * rng.uniform(0.2, 1.0, 3)
        radii = rng.uniform(0.005, 0.05, n)
        size = float(rng.choice([0.05, 0.1, 0.13]))
        start, order, lo, dims = grid_of(centres, size)
        box = cell_boxes(centres, radii, start, order)
        full = box[box[:, 0] <= box[:, 3]]
        index = np.indices(dims).reshape(3, -1).T  # (C, 3), the flat order of the grid
        cell_lo = lo + index * size
        gaps = [np.maximum(0.0, np.maximum(full[None, :, a] - (cell_lo[:, a, None] + size),
                                           cell_lo[:, a, None] - full[None, :, a + 3])) ** 2
                for a in range(3)]  # fmt: skip
        want = np.sqrt((gaps[0] + gaps[1] + gaps[2]).min(axis=1))
        assert np.array_equal(cell_floors(box, lo, dims, size), want)


def test_culled_clearances_and_normals_equal_brute_force_at_short_range():
    """At the dampers' short horizon the grid lookup must find every voxel within it,
    voxels straddling it included, and weigh the normals as the definition says."""
    rng = np.random.default_rng(3)
    horizon = 0.08
    for q in Q + rng.uniform(-0.4, 0.4, (10, 7)):
        arm = kin.arm_spheres(q)
        # voxels around the arm, many of them within a few mm of some sphere's horizon
        base = arm[rng.integers(len(arm), size=1200)]
        direction = rng.normal(size=(1200, 3))
        direction /= np.linalg.norm(direction, axis=1, keepdims=True)
        reach = base[:, 3] + 0.02 + horizon + rng.uniform(-0.01, 0.005, 1200)
        voxels = np.column_stack([base[:, :3] + direction * reach[:, None], np.full(1200, 0.02)])
        grid = VoxelGrid.build(voxels).args()
        want_clear, want_normals = brute_force_normals(arm, voxels, horizon, 0.01)
        got = sphere_clearances(arm, grid, horizon)
        assert np.abs(got - want_clear).max() < 1e-12
        got_clear, got_normals = surface_normals(arm, grid, horizon, 0.01)
        assert np.abs(got_clear - want_clear).max() < 1e-12
        assert np.abs(got_normals - want_normals).max() < 1e-9


def random_configurations(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(Q_LOWER, Q_UPPER, size=(n, 7))
