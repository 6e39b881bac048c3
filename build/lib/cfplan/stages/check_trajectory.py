"""check-trajectory: the test a Panda applies to commanded joint positions, on a file."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfplan.errors import CfplanError
from cfplan.robot.timing import JointLimits, finite_difference_ratios, within_joint_limits
from cfplan.storage.run_outputs import read_trajectory_csv

KINDS = ("velocity", "acceleration", "jerk")


@dataclass(frozen=True)
class TrajectoryCheck:
    """ratios (3, 7): worst |v|, |a|, |j| over the datasheet limits per joint, at the file's
    own sampling, the robot holding still before the first and after the last sample."""

    ratios: np.ndarray
    rate: float
    duration: float
    problem: str  # '' when the robot would run it

    @property
    def ok(self) -> bool:
        return not self.problem


def run(path: Path) -> TrajectoryCheck:
    t, q = read_trajectory_csv(Path(path))
    if len(t) > 1 and np.any(np.diff(t) <= 0):
        raise CfplanError(f"{path}: the times in column t must increase")
    try:
        ratios = finite_difference_ratios(t, q, JointLimits.datasheet())
    except ValueError as exc:
        raise CfplanError(f"{path}: {exc}") from None
    rate = 1.0 / (t[1] - t[0]) if len(t) > 1 else 0.0
    inside, where = within_joint_limits(q)
    problem = "" if inside else where
    if not problem and ratios.max() > 1.0:
        kind, joint = np.unravel_index(int(np.argmax(ratios)), ratios.shape)
        problem = (
            f"joint {joint + 1} exceeds its {KINDS[kind]} limit {ratios[kind, joint]:.2f} x "
            f"(finite differences at {rate:g} Hz, at rest before and after)"
        )
    return TrajectoryCheck(ratios, rate, float(t[-1] - t[0]), problem)
