"""Re-timing keeps the verified geometry, starts and ends at rest and keeps the Panda's
limits as the robot measures them (finite differences at 1 kHz)."""

import numpy as np
import pytest

from cfplan.robot.panda import MAX_ACCELERATION, MAX_JERK, MAX_VELOCITY
from cfplan.robot.timing import (
    JointLimits,
    _moving_waypoints,
    _path_values,
    _spline_second_derivatives,
    finite_difference_ratios,
    limit_problem,
    retime,
)

HOME = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])


def planner_like_path(n=200, dt=0.02, seed=0):
    """A joint path as the controller writes one: smooth, with step-to-step jitter, slowing
    down to the goal."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * dt
    u = 1 - np.exp(-t / 1.0)
    q = HOME + np.outer(u, [0.6, 0.4, -0.3, 0.5, 0.2, -0.3, 0.4])
    q += np.cumsum(rng.normal(0, 2e-4, (n, 7)), axis=0)  # the QP's small corrections
    return t, q


def test_the_retimed_trajectory_keeps_the_limits_and_rests_at_both_ends():
    t, q = planner_like_path()
    tr = retime(q, t, JointLimits.datasheet(0.8), 1000.0)
    assert tr.worst_ratio <= 0.8 + 1e-9  # against the datasheet, at 1 kHz
    assert np.allclose(tr.q[0], q[0]) and np.allclose(tr.q[-1], q[-1], atol=1e-9)
    assert np.abs(tr.qd[[0, -1]]).max() == 0.0 and np.abs(tr.qdd[[0, -1]]).max() == 0.0
    assert np.all(np.diff(tr.t) > 0) and tr.rate == 1000.0
    assert limit_problem(tr) == ""


def test_the_path_passes_through_every_waypoint():
    t, q = planner_like_path()
    _, points = _moving_waypoints(q, t)
    knots = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    m = _spline_second_derivatives(knots, points)
    assert np.abs(_path_values(knots, points, m, knots) - points).max() <= 1e-9


def test_the_duration_is_near_the_time_optimal_one_under_the_same_limits():
    """toppra (the reference TOPP-RA implementation, velocity and acceleration only, no
    jerk: a lower bound) on the same spline and limits."""
    toppra = pytest.importorskip("toppra")
    import toppra.algorithm as algo
    import toppra.constraint as constraint

    toppra.setup_logging("WARNING")
    t, q = planner_like_path()
    limits = JointLimits.datasheet(0.8)
    ours = retime(q, t, limits, 1000.0)
    _, points = _moving_waypoints(q, t)
    knots = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    path = toppra.SplineInterpolator(knots, points, bc_type="natural")
    fine = np.linspace(0, knots[-1], 1000)
    cons = [
        constraint.JointVelocityConstraint(limits.velocity),
        constraint.JointAccelerationConstraint(limits.acceleration),
    ]
    optimum = algo.TOPPRA(cons, path, gridpoints=fine).compute_trajectory(0, 0).duration
    assert ours.duration <= 1.5 * optimum, (ours.duration, optimum)


def test_the_robot_check_finds_what_it_would_refuse():
    t = np.arange(0, 1.0, 0.001)
    q = np.tile(HOME, (len(t), 1))
    q[:, 0] += 0.5 * t  # 0.5 rad/s from the first sample: an acceleration jump from rest
    ratios = finite_difference_ratios(t, q, JointLimits.datasheet())
    assert ratios[1, 0] > 1 and ratios[0, 0] == pytest.approx(0.5 / MAX_VELOCITY[0])
    assert MAX_ACCELERATION[0] == 15 and MAX_JERK[1] == 3750
    with pytest.raises(ValueError, match="evenly"):
        finite_difference_ratios(np.r_[t[:10], 0.02], q[:11], JointLimits.datasheet())


def test_a_path_that_does_not_move_is_a_trajectory_at_rest():
    tr = retime(np.tile(HOME, (5, 1)), np.arange(5) * 0.02, JointLimits.datasheet(0.8), 50.0)
    assert tr.duration == 0.0 and np.array_equal(tr.q[0], HOME)


def test_a_path_whose_profile_stops_one_point_early_is_timed_in_finite_time():
    """A default-gains rollout (fresh mixed scenes, seed 7100, scene 2) whose forward pass
    clipped the point before the end to rest: two neighbours at rest took ~1e297 s between
    them (14.8 TiB of samples) before the interior stop was lifted."""
    from pathlib import Path

    from cfplan.robot.timing import limit_problem

    data = np.load(Path(__file__).parent / "data" / "stop_near_end.npz")
    tr = retime(data["q"], data["t"], JointLimits.datasheet(0.8), 1000.0)
    assert tr.duration < 20.0 and not limit_problem(tr)
    np.testing.assert_allclose(tr.q[-1], data["q"][-1], atol=1e-6)
