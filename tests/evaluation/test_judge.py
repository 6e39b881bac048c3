"""How evaluate judges a path: RRT-Connect's straight segments densified before re-timing,
limits and duration of the re-timed path, metrics by name."""

import numpy as np

from cfplan.config import load_config
from cfplan.evaluation.judge import RRT_STEP, _densified, _metrics, _timed
from cfplan.storage.results import METRICS


def test_densified_segments_keep_the_corners_and_the_step():
    q = np.array([np.zeros(7), np.full(7, 0.1), np.r_[np.full(6, 0.1), -0.3]])
    dense = _densified(q, RRT_STEP)
    for corner in q:
        assert np.min(np.abs(dense - corner).max(axis=1)) < 1e-12
    assert np.abs(np.diff(dense, axis=0)).max() <= RRT_STEP + 1e-12


def test_a_sampled_path_is_re_timed_within_the_limits():
    home = np.array(load_config().robot.home_q)
    q = home + np.array([np.zeros(7), np.full(7, 0.4), np.r_[np.full(6, 0.4), -0.4]])
    timed = _timed(q, None, load_config())
    assert timed["within_limits"] == 1.0 and 0.2 < timed["duration"] < 10.0


def test_metrics_are_named_and_a_claimed_safe_contact_is_a_false_success():
    ee = np.linspace([0.3, 0.0, 0.5], [0.5, 0.0, 0.5], 20)
    clear = np.full(20, 0.1)
    cfg = load_config()
    touching = _metrics(ee, clear, 0.05, ee[-1], True, cfg, 0.1, claimed=True)
    unclaimed = _metrics(ee, clear, 0.05, ee[-1], True, cfg, 0.1)
    clean = _metrics(ee, clear, 0.05, ee[-1], False, cfg, 0.1, claimed=True)
    assert set(touching) <= set(METRICS) and touching["contact"] == 1.0
    assert touching["false_success"] == 1.0 and clean["false_success"] == 0.0
    assert np.isnan(unclaimed["false_success"]) and clean["success"] == 1.0


def test_the_closed_loop_is_judged_on_the_path_it_executed(smoke_scenes, smoke_cfg):
    from cfplan.api import fixed_gains
    from cfplan.evaluation.judge import run_closed_loop
    from cfplan.evaluation.methods import ClosedLoop
    from cfplan.planner.gains import default_gains
    from cfplan.sim.world import SimWorld
    from cfplan.storage.scenes import ScenesFile

    with ScenesFile(smoke_scenes) as sf:
        rec = sf.read(sf.indices[0]).with_voxel_radius(smoke_cfg.perception.voxel_radius)
    spec = ClosedLoop(fixed_gains(default_gains(smoke_cfg.planner)), smoke_cfg)
    with SimWorld() as world:
        world.set_obstacles(rec.primitives)
        run = run_closed_loop(world, rec, spec, smoke_cfg)
    m = run.metrics
    assert m["refused"] == 0.0 and not np.isnan(m["false_success"])
    assert m["false_success"] <= m["contact"] and m["wall_time"] > 0
    assert np.allclose(run.ee[0], rec.start_ee, atol=1e-6)
    # what it commanded at 1 kHz keeps the limits: its duration is the time it ran
    assert m["within_limits"] == 1.0 and m["duration"] > 0


def test_a_path_is_checked_against_a_moving_box_where_it_is(world):
    from cfplan.core.geometry import BOX, make_primitive
    from cfplan.evaluation.judge import moving_contact
    from cfplan.robot.kinematics import ee_position
    from cfplan.scenes.motion import Mover

    home = np.array(load_config().robot.home_q)
    hand = ee_position(home)
    world.set_obstacles(make_primitive(BOX, (3.0, 3.0, 3.0), (0.01, 0.01, 0.01)))
    far, near = hand + [0.0, 0.6, 0.0], hand
    mover = Mover("drop", np.full(3, 0.04), np.array([0.0, 1.0]), np.array([far, near]))
    world.add_mover(make_primitive(BOX, far, mover.half))
    path, times = np.array([home, home]), np.array([0.0, 0.5])
    assert not moving_contact(world, mover, path, times)  # gone before it arrives
    assert moving_contact(world, mover, np.array([home]), np.array([1.0]))  # there when it is
    np.testing.assert_allclose(world.primitive_args[1][-1], far)  # put back at its start


def _box_mover_at_the_hand(world, t, p):
    """A 4 cm box moving through the points p (K, 3) at times t (K,), added where it starts;
    the arm at home (its hand is p's reference)."""
    from cfplan.core.geometry import BOX, make_primitive
    from cfplan.scenes.motion import Mover

    world.set_obstacles(make_primitive(BOX, (3.0, 3.0, 3.0), (0.01, 0.01, 0.01)))
    mover = Mover("cross", np.full(3, 0.04), np.asarray(t, float), np.asarray(p, float))
    world.add_mover(make_primitive(BOX, mover.p[0], mover.half))
    return mover


def test_what_stands_still_is_checked_without_the_mover_where_it_started(world):
    from cfplan.evaluation.judge import _static_recheck
    from cfplan.robot.kinematics import ee_position
    from cfplan.sim.check import recheck_contact

    home = np.array(load_config().robot.home_q)
    hand = ee_position(home)
    # the box starts at the hand and is gone 0.5 s later: a path that reaches the hand
    # at 1 s meets nothing, though it meets the box left where it starts
    mover = _box_mover_at_the_hand(world, [0.0, 0.5], [hand, hand + [0.0, 0.6, 0.0]])
    assert recheck_contact(world, home[None])[0]
    assert not _static_recheck(world, home[None])[0]
    np.testing.assert_allclose(world.primitive_args[1][-1], hand)  # put back where it was
    from cfplan.evaluation.judge import moving_contact

    assert not moving_contact(world, mover, np.array([home, home]), np.array([1.0, 2.0]))


def test_a_mover_that_passes_the_arm_between_two_samples_is_met(world):
    from cfplan.evaluation.judge import moving_arm_clearance, moving_contact
    from cfplan.robot.kinematics import ee_position

    home = np.array(load_config().robot.home_q)
    hand = ee_position(home)
    side = np.array([0.0, 0.6, 0.0])
    # 1.2 m/s through the hand: 0.6 m away at both samples, at the hand half-way between
    mover = _box_mover_at_the_hand(world, [0.0, 1.0], [hand - side, hand + side])
    path, times = np.array([home, home]), np.array([0.0, 1.0])
    assert moving_contact(world, mover, path, times)
    assert moving_arm_clearance(world, mover, path, times) > 0.3  # at the samples: far
    assert moving_arm_clearance(world, mover, home[None], np.array([0.5])) < 0.0
    np.testing.assert_allclose(world.primitive_args[1][-1], hand - side)  # back at its start
