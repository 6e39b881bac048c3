"""Arm-to-voxel distances through the grid against brute force, and the dense path check."""

import numpy as np

from cfplan.robot import kinematics as kin
from cfplan.robot.clearance import FAR
from cfplan.robot.distance import CHECK_STEP, JOINT_REACH, VoxelGrid, arm_clearance, check_path

Q = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])


def test_a_voxel_between_two_waypoints_is_caught():
    """Both ends of a wide joint step are clear; the sweep between them is not."""
    a, b = Q.copy(), Q.copy()
    a[0], b[0] = -0.6, 0.6
    mid = Q.copy()
    elbow = kin.arm_spheres(mid)[kin.SPHERE_BODY == 6][0]
    voxel = np.array([[*elbow[:3], 0.03]])
    grid = VoxelGrid.build(voxel)
    assert arm_clearance(a, grid) > 0 and arm_clearance(b, grid) > 0
    result = check_path(np.stack([a, b]), grid)
    assert result.contact and result.first_contact_step == 0
    assert 0 < result.first_contact_fraction < 1
    assert result.first_contact_body.startswith("panda_")


def model_spheres(q, model):
    return kin.spheres_in_world(kin.frames(q), *model)


def test_no_sphere_moves_more_than_the_step_between_checks():
    rng = np.random.default_rng(1)
    for _ in range(50):
        q = Q + rng.uniform(-1, 1, 7)
        dq = rng.uniform(-0.05, 0.05, 7)
        for model in (kin.COARSE_MODEL, kin.FINE_MODEL):
            before, after = model_spheres(q, model), model_spheres(q + dq, model)
            moved = np.linalg.norm(after[:, :3] - before[:, :3], axis=1)
            assert moved.max() <= np.abs(dq) @ JOINT_REACH + 1e-12
    assert CHECK_STEP == 0.01


def per_body_clearance(q, voxels, model):
    arm = model_spheres(q, model)
    d = np.linalg.norm(arm[:, None, :3] - voxels[None, :, :3], axis=2)
    clear = np.minimum((d - arm[:, None, 3] - voxels[None, :, 3]).min(axis=1), FAR)
    return np.array([clear[model[0] == b].min() for b in range(kin.N_BODIES)])


def test_a_body_touches_only_where_both_sphere_models_touch():
    """The check's clearance is, per body, the coarse model's, or the larger of the two
    models' where the coarse one touches; the minimum over bodies."""
    rng = np.random.default_rng(5)
    checked_fine = 0
    for q in Q + rng.uniform(-0.5, 0.5, (30, 7)):
        arm = kin.arm_spheres(q)
        near = arm[rng.integers(len(arm), size=40)]
        offset = rng.normal(size=(40, 3)) * near[:, 3:4]
        voxels = np.column_stack([near[:, :3] + offset, np.full(40, 0.005)])
        coarse = per_body_clearance(q, voxels, kin.COARSE_MODEL)
        fine = per_body_clearance(q, voxels, kin.FINE_MODEL)
        want = np.where(coarse <= 0, np.maximum(coarse, fine), coarse).min()
        got = check_path(q[None], VoxelGrid.build(voxels))
        assert abs(got.clearance_min - want) < 1e-12
        assert got.contact == (want <= 0)
        assert check_path(q[None], VoxelGrid.build(voxels), fine=False).clearance_min == (
            coarse.min()
        )
        checked_fine += int(np.any((coarse <= 0) & (fine > 0)))
    assert checked_fine > 0  # some body was cleared by its fine spheres


def test_a_point_on_the_hand_mesh_touches_and_one_the_coarse_model_swells_over_does_not():
    import xml.etree.ElementTree as ET

    from scripts.tools.fit_spheres import URDF, collision_geometry

    hand = collision_geometry(ET.parse(URDF).getroot())["panda_hand"]
    F = kin.frames(Q)[kin.HAND]
    on_mesh = hand[len(hand) // 2] @ F[:3, :3].T + F[:3, 3]
    touching = check_path(Q[None], VoxelGrid.build(np.array([[*on_mesh, 0.001]])))
    assert touching.contact
    coarse, fine = model_spheres(Q, kin.COARSE_MODEL), model_spheres(Q, kin.FINE_MODEL)
    rng = np.random.default_rng(0)
    centre = coarse[kin.SPHERE_BODY == kin.HAND][0]
    for _ in range(2000):  # a point inside the coarse hand, well off every fine sphere
        p = centre[:3] + rng.uniform(-1, 1, 3) * centre[3]
        inside_coarse = np.linalg.norm(coarse[:, :3] - p, axis=1) < coarse[:, 3] - 0.003
        off_fine = np.linalg.norm(fine[:, :3] - p, axis=1) - fine[:, 3]
        if inside_coarse.any() and off_fine.min() > 0.005:
            break
    else:
        raise AssertionError("no point of the coarse hand lies off the fine model")
    grid = VoxelGrid.build(np.array([[*p, 0.001]]))
    assert check_path(Q[None], grid, fine=False).contact
    assert not check_path(Q[None], grid).contact


def test_an_empty_scene_is_clear():
    grid = VoxelGrid.build(np.zeros((0, 4)))
    assert not check_path(np.stack([Q, Q + 0.1]), grid).contact


def test_a_motion_is_clear_exactly_where_the_dense_path_check_finds_no_contact():
    """motion_checker (one compiled call per sampler edge) against check_path on [a, b]:
    the same states, the same two-model rule, for motions that graze a wall of voxels."""
    from cfplan.robot.distance import motion_checker

    hand = kin.ee_position(Q)
    ys, zs = np.meshgrid(np.linspace(-0.08, 0.08, 5), np.linspace(-0.08, 0.08, 5))
    x = np.full(25, hand[0] + 0.05)
    wall = np.column_stack([x, hand[1] + ys.ravel(), hand[2] + zs.ravel()])
    grid = VoxelGrid.build(np.column_stack([wall, np.full(25, 0.02)]))
    clear = motion_checker(grid)
    rng = np.random.default_rng(4)
    seen = {True: 0, False: 0}
    for _ in range(60):
        a = Q + rng.normal(0, 0.15, 7)
        if check_path(a[None], grid).contact:
            continue
        b = a + rng.normal(0, 0.3, 7)
        expected = not check_path(np.stack([a, b]), grid).contact
        assert clear(a, b) == expected
        seen[expected] += 1
    assert seen[True] >= 5 and seen[False] >= 5  # both answers were exercised


def test_a_motion_into_unseen_space_deeper_than_the_tolerance_is_refused():
    from cfplan.perception.visibility import VisibilityMap
    from cfplan.robot.distance import motion_checker

    a, b = Q.copy(), Q.copy()
    b[0] = 0.8  # the hand swings round joint 1
    hand_b = kin.ee_position(b)
    pitch, lo = 0.04, np.array([-1.0, -1.0, -0.5])
    dims = (50, 50, 40)
    depth = np.zeros(dims, np.float32)
    cell = np.floor((hand_b - lo) / pitch).astype(int)
    depth[cell[0] - 1 : cell[0] + 2, cell[1] - 1 : cell[1] + 2, cell[2] - 1 : cell[2] + 2] = 0.1
    state = np.ones(dims, np.uint8)
    seen = VisibilityMap(state, depth, lo, pitch)
    empty = VoxelGrid.build(np.zeros((0, 4)))
    assert not motion_checker(empty, seen, 0.05)(a, b)  # b's hand lies 0.1 m deep
    assert motion_checker(empty, seen, 0.2)(a, b)
    assert motion_checker(empty, seen, 0.05)(a, a + 0.01)  # near a: all seen
    assert motion_checker(empty)(a, b)
