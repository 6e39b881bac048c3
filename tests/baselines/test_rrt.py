"""RRT-Connect (OMPL) in joint space: a collision-free path between the two poses."""

import numpy as np

from cfplan.baselines.rrt import plan_rrt_connect
from cfplan.config import load_config
from cfplan.core.geometry import BOX, make_primitive
from cfplan.robot import kinematics as kin
from cfplan.robot.kinematics import ee_position
from cfplan.sim.check import recheck_contact
from cfplan.sim.world import world_validity

HOME = np.array(load_config().robot.home_q)


def test_a_path_round_a_box_between_the_poses(world):
    a, b = HOME.copy(), HOME.copy()
    a[0], b[0] = -0.7, 0.7
    world.set_obstacles(make_primitive(BOX, kin.ee_position(HOME), (0.04, 0.04, 0.04)))
    result = plan_rrt_connect(world_validity(world), a, b, iterations=20_000, seed=1)
    assert result.solved
    np.testing.assert_allclose(result.q[0], a) and np.testing.assert_allclose(result.q[-1], b)
    contact, _, _ = recheck_contact(world, result.q)
    assert not contact


def test_against_what_was_seen_the_path_keeps_off_the_voxels_and_the_goal_pose_is_found():
    from cfplan.baselines.rrt import goal_pose, perceived_motion, perceived_validity
    from cfplan.robot.distance import VoxelGrid, check_path

    a, b = HOME.copy(), HOME.copy()
    a[0], b[0] = -0.7, 0.7
    hand = ee_position(HOME)  # a wall of voxel spheres where the hand passes at joint 1 = 0
    ys, zs = np.meshgrid(np.linspace(-0.06, 0.06, 4), np.linspace(-0.06, 0.06, 4))
    wall = np.column_stack([np.full(16, hand[0]), hand[1] + ys.ravel(), hand[2] + zs.ravel()])
    grid = VoxelGrid.build(np.column_stack([wall, np.full(16, 0.02)]))
    valid = perceived_validity(grid)
    assert valid(a) and valid(b)
    result = plan_rrt_connect(valid, a, b, iterations=20_000, seed=1)
    assert result.solved and not check_path(result.q, grid).contact
    # each motion checked in one call, as densely as check_path: the path passes it
    motion = perceived_motion(grid)
    assert motion(a, a)  # compiled here
    result = plan_rrt_connect(valid, a, b, iterations=20_000, seed=1, valid_motion=motion)
    assert result.solved and not check_path(result.q, grid).contact
    np.testing.assert_allclose(result.q[[0, -1]], np.stack([a, b]))
    target = ee_position(b)
    q = goal_pose(target, np.array([a]), valid, load_config().rollout)
    assert q is not None and np.linalg.norm(ee_position(q) - target) <= 0.01 and valid(q)


def test_the_guide_policy_follows_whether_ompl_is_there(monkeypatch):
    import importlib.util

    import pytest

    from cfplan.baselines import rrt
    from cfplan.config import replace_section
    from cfplan.errors import CfplanError

    cfg = load_config()
    assert cfg.verify.guide == "auto" and rrt.guide_policy(cfg) == "fallback"  # OMPL here
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda n: None if n == "ompl" else real(n))
    assert rrt.guide_policy(cfg) == "never"
    assert rrt.map_guide(None, None, HOME, HOME[:3], cfg) is None
    rrt.check_guide_available(cfg)  # auto without OMPL: no guide, no error
    for asked in ("fallback", "always"):
        with pytest.raises(CfplanError, match="pip install 'cfplan\\[baselines\\]'"):
            rrt.check_guide_available(replace_section(cfg, "verify", guide=asked))


def test_a_query_gives_the_same_path_whatever_the_process_planned_before():
    """OMPL seeds its generators from one process-wide sequence: without a child per query a
    query's path would depend on the queries before it (evaluate's rows on the number of
    workers). The budget is in iterations, so a busy machine plans the same path too."""
    import pytest

    from cfplan.baselines.rrt import perceived_validity
    from cfplan.errors import CfplanError
    from cfplan.robot.distance import VoxelGrid

    a, b = HOME.copy(), HOME.copy()
    a[0], b[0] = -0.7, 0.7
    hand = ee_position(HOME)
    grid = VoxelGrid.build(np.array([[*hand, 0.06]]))
    valid = perceived_validity(grid)
    first = plan_rrt_connect(valid, a, b, iterations=20_000, seed=3)
    other = plan_rrt_connect(valid, b, a, iterations=20_000, seed=3)  # another query between
    again = plan_rrt_connect(valid, a, b, iterations=20_000, seed=3)
    assert first.solved and other.solved and again.solved
    np.testing.assert_array_equal(first.q, again.q)
    assert first.iterations == again.iterations
    reseeded = plan_rrt_connect(valid, a, b, iterations=20_000, seed=4)
    assert reseeded.q.shape != first.q.shape or not np.array_equal(reseeded.q, first.q)

    def broken(q):
        raise CfplanError("the checker failed")

    with pytest.raises(CfplanError, match="the checker failed"):  # raised in the child
        plan_rrt_connect(broken, a, b, iterations=10)
    with pytest.raises(CfplanError, match="at least 1 iteration"):
        plan_rrt_connect(valid, a, b, iterations=0)
