"""The online limiter: jerk-limited motions from the commanded state, at 1 kHz, within the
limits a Panda checks, continuing each other, and stops that end at rest."""

import numpy as np

from cfplan.control.limiter import MotionLimiter
from cfplan.robot.timing import JointLimits, finite_difference_ratios

HOME = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
LIMITS = JointLimits.datasheet(0.8)


def ratios(*pieces) -> np.ndarray:
    q = np.vstack(pieces)
    return finite_difference_ratios(np.arange(len(q)) * 1e-3, q, JointLimits.datasheet())


def test_targets_that_jump_about_give_one_motion_within_the_limits():
    limiter, rng = MotionLimiter(LIMITS), np.random.default_rng(0)
    limiter.reset(HOME)
    sent, target = [HOME[None]], HOME.copy()
    for _ in range(20):  # each period a new target, some far off, some behind
        target = target + rng.normal(0.0, 0.2, 7)
        motion = limiter.toward(target, 0.1)
        assert len(motion.q) == 100
        limiter.commit(motion)
        sent.append(motion.q)
    stop = limiter.stopping()
    sent.append(stop.q)
    assert ratios(*sent).max() <= 0.8 + 1e-6
    np.testing.assert_array_equal(stop.dq[-1], 0.0)


def test_a_near_target_is_reached_at_rest_and_held():
    limiter = MotionLimiter(LIMITS)
    limiter.reset(HOME)
    target = HOME + 0.01
    motion = limiter.toward(target, 0.5)
    np.testing.assert_allclose(motion.q[-1], target, atol=1e-9)
    np.testing.assert_array_equal(motion.dq[-1], 0.0)
    limiter.commit(motion)
    assert not limiter.moving
    assert len(limiter.stopping().q) == 1  # at rest: the stop is the state itself


def test_the_stop_after_a_motion_is_planned_without_moving_the_limiter():
    limiter = MotionLimiter(LIMITS)
    limiter.reset(HOME)
    motion = limiter.toward(HOME + 1.0, 0.3)  # at speed after 0.3 s
    stop = limiter.stopping(motion)
    np.testing.assert_array_equal(limiter.q, HOME)  # neither is committed
    assert np.abs(motion.dq[-1]).max() > 0.5 and len(stop.q) > 50
    assert ratios(HOME[None], motion.q, stop.q).max() <= 0.8 + 1e-6
    np.testing.assert_array_equal(stop.dq[-1], 0.0)  # and the ratios count the rest after it


def test_velocity_beyond_the_limits_is_clipped_on_reset():
    limiter = MotionLimiter(LIMITS)
    limiter.reset(HOME, np.full(7, 10.0))
    np.testing.assert_allclose(limiter.dq, LIMITS.velocity)


def test_targets_every_control_period_keep_the_last_sample():
    limiter = MotionLimiter(LIMITS)
    limiter.reset(HOME)
    motion = limiter.toward(HOME + 0.3, 0.1)
    targets = motion.every(20)
    assert len(targets) == 5
    np.testing.assert_array_equal(targets[-1], motion.q[-1])
    np.testing.assert_array_equal(targets[0], motion.q[19])
