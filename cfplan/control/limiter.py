"""The closed loop's online limiter: every command the ReactivePlanner hands a robot program
passes through it, so that the commanded joint positions at 1 kHz keep robot.limit_scale x
the datasheet's velocity, acceleration and jerk limits (the finite-difference test of
robot.timing) and continue the previous command without a jump in position, velocity or
acceleration.

Ruckig (Berscheid & Kroeger, 2021) gives, from the commanded state (q, q-dot, q-ddot), the
time-optimal jerk-limited motion to a target state. Each planning period the target is the
end of the planner's new stretch, at rest: the next period moves it on, so the arm slows down
there only when the planner stops handing over a way, and what a period executes is the
start of a motion that could stop at its target. A stop is the shortest jerk-limited motion
to zero velocity from the commanded state (ruckig's velocity interface).

The samples are what is checked against the map (not the planner's targets), so a motion
that leaves the planner's stretch while it follows it is checked where it goes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from ruckig import ControlInterface, InputParameter, Result, Ruckig
from ruckig import Trajectory as RuckigTrajectory

from cfplan.robot.panda import COMMAND_RATE
from cfplan.robot.timing import JointLimits, Trajectory, finite_difference_ratios

DOF = 7


@dataclass(frozen=True)
class Samples:
    """Commanded states every 1 / COMMAND_RATE s after the state they start from (which is
    not among them): q, dq, ddq (n, 7) in rad, rad/s, rad/s^2."""

    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray

    def last(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.q[-1], self.dq[-1], self.ddq[-1]

    def every(self, k: int) -> np.ndarray:
        """Every k-th position (the last included): joint targets at a k times lower rate."""
        n = len(self.q)
        picks = np.r_[np.arange(k - 1, n - 1, k), n - 1] if n else np.zeros(0, int)
        return self.q[np.unique(picks)]


class MotionLimiter:
    """The commanded state and the jerk-limited motions from it, at 1 kHz."""

    def __init__(self, limits: JointLimits, rate: float = COMMAND_RATE):
        self.limits, self.dt = limits, 1.0 / rate
        self._otg = Ruckig(DOF)
        self.q, self.dq, self.ddq = np.zeros(DOF), np.zeros(DOF), np.zeros(DOF)

    def reset(self, q: np.ndarray, dq: np.ndarray | None = None) -> None:
        """The commanded state: at q (7,), moving at dq (7,) (clipped to the velocity
        limits; at rest if None), not accelerating."""
        self.q = np.asarray(q, float).copy()
        speed = np.zeros(DOF) if dq is None else np.asarray(dq, float)
        self.dq = np.clip(speed, -self.limits.velocity, self.limits.velocity)
        self.ddq = np.zeros(DOF)

    @property
    def moving(self) -> bool:
        return not _at_rest(self.dq, self.ddq)

    def toward(self, target: np.ndarray, duration: float) -> Samples:
        """The first `duration` s of the time-optimal motion from the commanded state to
        target (7,) at rest (the state does not change: commit() what is sent)."""
        inp = self._input(self.q, self.dq, self.ddq)
        inp.target_position = np.asarray(target, float).tolist()
        return self._sample(inp, max(1, int(round(duration / self.dt))))

    def stopping(self, after: Samples | None = None) -> Samples:
        """The shortest jerk-limited stop from the commanded state (or from the last of
        `after`), until at rest (one sample, the state itself, if it is at rest)."""
        q, dq, ddq = (self.q, self.dq, self.ddq) if after is None else after.last()
        if _at_rest(dq, ddq):
            return Samples(q[None].copy(), np.zeros((1, DOF)), np.zeros((1, DOF)))
        inp = self._input(q, dq, ddq)
        inp.control_interface = ControlInterface.Velocity
        return self._sample(inp, None)

    def commit(self, samples: Samples) -> None:
        """The samples were sent: the commanded state is their last."""
        self.q, self.dq, self.ddq = (v.copy() for v in samples.last())

    def _input(self, q, dq, ddq) -> InputParameter:
        inp = InputParameter(DOF)
        inp.current_position = np.asarray(q, float).tolist()
        inp.current_velocity = np.asarray(dq, float).tolist()
        inp.current_acceleration = np.asarray(ddq, float).tolist()
        inp.target_velocity = [0.0] * DOF
        inp.target_acceleration = [0.0] * DOF
        inp.max_velocity = self.limits.velocity.tolist()
        inp.max_acceleration = self.limits.acceleration.tolist()
        inp.max_jerk = self.limits.jerk.tolist()
        return inp

    def _sample(self, inp: InputParameter, count: int | None) -> Samples:
        """count samples of the motion ruckig plans for inp (None: until it ends)."""
        trajectory = RuckigTrajectory(DOF)
        result = self._otg.calculate(inp, trajectory)
        if result not in (Result.Working, Result.Finished):
            raise RuntimeError(f"ruckig found no motion from the commanded state ({result})")
        if count is None:
            count = max(1, int(np.ceil(trajectory.duration / self.dt - 1e-9)))
        out = np.empty((3, count, DOF))
        for k in range(count):
            t = min((k + 1) * self.dt, trajectory.duration)
            position, velocity, acceleration = trajectory.at_time(t)
            out[:, k] = position, velocity, acceleration
        if (count * self.dt) >= trajectory.duration:  # arrived: exactly at rest there
            out[1:, -1] = 0.0
        return Samples(out[0], out[1], out[2])


def _at_rest(dq: np.ndarray, ddq: np.ndarray) -> bool:
    return bool(np.abs(dq).max() <= 1e-9 and np.abs(ddq).max() <= 1e-9)


def sent_trajectory(sent: list[Samples], t0: float = 0.0) -> Trajectory:
    """The samples of the commands sent (in order), one after another every 1 / COMMAND_RATE
    s from t0, with the ratios a robot measures (a joint state that pulled the limiter off
    its commands shows up there as a jump)."""
    q, qd, qdd = (np.vstack([getattr(s, name) for s in sent]) for name in ("q", "dq", "ddq"))
    t = t0 + np.arange(len(q)) / COMMAND_RATE
    ratios = finite_difference_ratios(t, q, JointLimits.datasheet())
    return Trajectory(t, q, qd, qdd, COMMAND_RATE, ratios, 0.0)
