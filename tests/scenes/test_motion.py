"""Moving obstacles: where each kind goes and when, and how it is drawn for a scene."""

import numpy as np
import pytest

from cfplan.scenes.motion import MOTIONS, STAY_CLEAR, sample_mover, swept_points

START, GOAL = np.array([0.45, 0.0, 0.45]), np.array([0.5, 0.4, 0.3])


@pytest.mark.parametrize("kind", MOTIONS)
def test_each_kind_moves_at_its_speed_and_ends_where_it_says(kind):
    rng = np.random.default_rng(3)
    m = sample_mover(kind, rng, START, GOAL, (0.2, 0.2), (2.0, 2.0))
    assert m.kind == kind and np.all(np.diff(m.t) >= 0) and np.all(m.half > 0)
    for a, b, ta, tb in zip(m.p[:-1], m.p[1:], m.t[:-1], m.t[1:], strict=True):
        if tb > ta and np.linalg.norm(b - a) > 0:  # a blocker's stay does not move
            assert np.isclose(np.linalg.norm(b - a) / (tb - ta), 0.2)
    np.testing.assert_allclose(m.position_at(m.t[0] - 5.0), m.p[0])  # waits before
    np.testing.assert_allclose(m.position_at(m.t[-1] + 5.0), m.p[-1])  # and after


def test_a_crossing_mover_crosses_the_way_and_a_blocker_leaves():
    rng = np.random.default_rng(4)
    cross = sample_mover("cross", rng, START, GOAL, (0.3, 0.3), (1.0, 1.0))
    way = (GOAL - START) / np.linalg.norm(GOAL - START)
    mid = cross.position_at(0.5 * (cross.t[0] + cross.t[-1]))
    off = (mid - START) - np.dot(mid - START, way) * way  # its distance off the way there
    assert np.linalg.norm(off) < 1e-9
    block = sample_mover("block", rng, START, GOAL, (0.3, 0.3), (1.5, 1.5))
    sits = block.position_at(block.t[1] + 0.1)
    assert np.isclose(np.linalg.norm(sits - GOAL), STAY_CLEAR)
    assert np.linalg.norm(block.position_at(block.t[-1]) - GOAL) > 0.4  # it left
    pts = swept_points(block, 0.02)
    assert np.linalg.norm(np.diff(pts, axis=0), axis=1).max() <= 0.02 + 1e-12


def test_generated_movers_never_touch_the_arm_at_rest_and_are_stored(tmp_path, smoke_cfg):
    from cfplan.config import replace_section
    from cfplan.core.geometry import BOX, clearance, make_primitive
    from cfplan.robot.kinematics import arm_spheres
    from cfplan.stages.gen_scenes import run as generate_scenes
    from cfplan.storage.scenes import ScenesFile

    cfg = replace_section(smoke_cfg, "scenes", motion="mixed")
    generate_scenes(cfg, 3, 9, tmp_path / "s.h5")
    with ScenesFile(tmp_path / "s.h5") as sf:
        recs = [sf.read(k) for k in sf.indices]
    assert {r.mover.kind for r in recs} <= set(MOTIONS)
    for r in recs:
        arm = arm_spheres(r.start_q)
        for c in swept_points(r.mover):
            box = make_primitive(BOX, c, r.mover.half)
            assert (clearance(arm[:, :3], box) - arm[:, 3]).min() > 0.02
