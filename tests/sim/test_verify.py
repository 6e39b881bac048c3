"""Verified candidates: the cheapest safe plan wins, whatever the order of the candidates."""

import numpy as np
import pytest

from cfplan.config import load_config, replace_section
from cfplan.planner.gains import default_gains
from cfplan.sim.verify import verify_candidates

CFG = load_config(None)
START = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])


def test_the_safe_success_is_chosen_over_a_cheap_failure():
    voxels = np.array([[0.2, 0.45, 0.9, 0.03], [0.25, 0.45, 0.9, 0.03]])  # out of the way
    goal = np.array([0.45, 0.25, 0.4])
    good = default_gains(CFG.planner)
    lazy = good.copy()
    lazy[:7] = 0.02  # k_p: the attractor barely pulls, the goal is never reached in time
    for options in ([lazy, good], [good, lazy]):
        best, tried = verify_candidates(options, voxels, START, goal, CFG)
        assert [v.safe_success for v in tried].count(True) == 1
        assert tried[best].safe_success
        np.testing.assert_array_equal(tried[best].gains, good)


def test_without_a_safe_candidate_the_cheapest_is_returned_unsafe():
    voxels = np.zeros((0, 4))
    goal = np.array([1.5, 0.0, 0.4])  # beyond reach: nothing succeeds
    g = default_gains(CFG.planner)
    slow = g.copy()
    slow[:7] = 0.5
    best, tried = verify_candidates([g, slow], voxels, START, goal, CFG)
    assert not any(v.safe_success for v in tried)
    assert tried[best].rollout.cost.J == min(v.rollout.cost.J for v in tried)


def test_pick_first_stops_at_the_first_safe_success_in_the_given_order():
    voxels = np.array([[0.2, 0.45, 0.9, 0.03], [0.25, 0.45, 0.9, 0.03]])
    goal = np.array([0.45, 0.25, 0.4])
    good = default_gains(CFG.planner)
    lazy = good.copy()
    lazy[:7] = 0.02
    brisk = good.copy()
    brisk[:7] *= 1.5
    best, tried = verify_candidates([lazy, good, brisk], voxels, START, goal, CFG, pick="first")
    assert len(tried) == 2  # the third is never planned
    assert best == 1 and tried[best].safe_success
    _, everything = verify_candidates([lazy, good, brisk], voxels, START, goal, CFG)
    assert len(everything) == 3
    np.testing.assert_array_equal(tried[1].rollout.q, everything[1].rollout.q)


def test_an_unknown_pick_is_refused():
    with pytest.raises(ValueError, match="pick"):
        verify_candidates(
            [default_gains(CFG.planner)],
            np.zeros((0, 4)),
            START,
            np.array([0.4, 0.0, 0.4]),
            CFG,
            pick="best",
        )


def test_a_stalled_candidate_gives_way_and_the_last_runs_to_the_limit():
    """A goal beyond reach stalls every plan: each candidate but the last ends after
    verify.give_way_time without progress; the last runs to the time limit (it has no one
    to give way to). With give_way_time 0 all run to the limit."""
    goal = np.array([1.3, 0.0, 0.5])
    g = default_gains(CFG.planner)
    cfg = replace_section(CFG, "rollout", time_limit=8.0)
    _, tried = verify_candidates([g, g.copy(), g.copy()], np.zeros((0, 4)), START, goal, cfg)
    ends = [v.rollout.t[-1] for v in tried]
    assert [v.rollout.stalled for v in tried] == [True, True, False]
    assert max(ends[:2]) < 8.0 - 1.0 and ends[2] == pytest.approx(8.0)
    patient = replace_section(cfg, "verify", give_way_time=0.0)
    _, tried = verify_candidates([g, g.copy()], np.zeros((0, 4)), START, goal, patient)
    assert [v.rollout.t[-1] for v in tried] == pytest.approx([8.0, 8.0])


def test_giving_way_leaves_a_successful_plan_unchanged():
    voxels = np.array([[0.2, 0.45, 0.9, 0.03], [0.25, 0.45, 0.9, 0.03]])
    goal = np.array([0.45, 0.25, 0.4])
    good = default_gains(CFG.planner)
    patient = replace_section(CFG, "verify", give_way_time=0.0)
    _, quick = verify_candidates([good, good.copy()], voxels, START, goal, CFG)
    _, slow = verify_candidates([good, good.copy()], voxels, START, goal, patient)
    assert quick[0].safe_success
    np.testing.assert_array_equal(quick[0].rollout.q, slow[0].rollout.q)


def _guide_over_the_top(goal):
    """A guide from START up over a point 0.3 m above the straight line, then to goal."""
    from cfplan.baselines.rrt import guide_of
    from cfplan.robot.kinematics import ee_position
    from cfplan.robot.panda import PLAN_Q_LOWER, PLAN_Q_UPPER
    from cfplan.sim.rollout import Controller

    ik = Controller(None, CFG.rollout, null_gain=0.0)
    poses, q = [START], START.copy()
    for target in (0.5 * (ee_position(START) + goal) + [0.0, 0.0, 0.3], goal):
        for _ in range(400):
            q = np.clip(ik.step(q, target, q), PLAN_Q_LOWER, PLAN_Q_UPPER)
        poses.append(q.copy())
    return guide_of(np.array(poses))


def test_the_guide_is_planned_only_as_the_policy_says_and_its_candidate_follows_it():
    from cfplan.robot.kinematics import ee_position

    voxels = np.array([[0.2, 0.45, 0.9, 0.03]])
    goal = np.array([0.45, 0.25, 0.4])
    good = default_gains(CFG.planner)
    lazy = good.copy()
    lazy[:7] = 0.02  # never reaches the goal in time
    asked = []

    def guide():
        asked.append(True)
        return _guide_over_the_top(goal)

    def policy(name):
        return replace_section(CFG, "verify", guide=name)

    _, tried = verify_candidates([good], voxels, START, goal, policy("fallback"), guide=guide)
    assert not asked and len(tried) == 1  # a safe success: no guide planned
    _, tried = verify_candidates([good], voxels, START, goal, policy("never"), guide=guide)
    assert not asked
    best, tried = verify_candidates([good], voxels, START, goal, policy("always"), guide=guide)
    assert len(asked) == 1 and [v.guided for v in tried] == [True, False]  # guided first
    assert tried[best].safe_success
    straight_top = max(ee_position(START)[2], goal[2])
    # the guided path goes up towards the guide's top, the unguided one does not
    assert tried[0].rollout.ee[:, 2].max() > straight_top + 0.1
    _, unguided = verify_candidates([good], voxels, START, goal, CFG)
    assert unguided[0].rollout.ee[:, 2].max() < straight_top + 0.05
    best, tried = verify_candidates([lazy], voxels, START, goal, policy("fallback"), guide=guide)
    # the lazy gains fail with the guide too; then the guide's own path is checked, and chosen
    assert len(asked) == 2 and [v.guided for v in tried] == [False, True, True]
    assert [v.guide_path for v in tried] == [False, False, True]
    assert tried[best].guide_path and tried[best].safe_success
