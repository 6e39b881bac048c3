"""A global guide for the field: a joint-space path (from a sampling planner) that the
planner's goal and the arm's posture follow where the local field alone stalls in front of
an obstacle (a goal between boards, at the back of a cubby, under a table).

The field keeps doing what it does: the agents avoid what is near and the arm's dampers
keep it clear; the guide only moves what they are attracted to. Each planning tick the
follower finds how far along the guide the end effector has come (never going back), and
hands out a sub-goal `lead` metres further along the guide's end-effector path, with the
guide's joint pose there as the posture the arm's null space is pulled to. The sub-goal
stays farther away than the field's approach distance, so the obstacle terms never fade
for it; within `lead` of the guide's end the sub-goal is the real goal. Pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

LEAD_BEYOND_APPROACH = 0.05  # m the sub-goal stays beyond the field's approach distance
SEARCH_AHEAD = 0.3  # m of guide ahead of the last progress point searched for the nearest one


@dataclass(frozen=True)
class Guide:
    """q (M, 7) joint poses along the path, points (M, 3) their end-effector positions
    (consecutive poses close enough that the points are a fine polyline); arc (M,) the
    length along the points from the first."""

    q: np.ndarray
    points: np.ndarray
    arc: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        q = np.asarray(self.q, float).reshape(-1, 7)
        points = np.asarray(self.points, float).reshape(-1, 3)
        if len(q) != len(points) or len(q) < 2:
            raise ValueError("a guide needs 2 or more poses, each with its end-effector point")
        steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
        object.__setattr__(self, "q", q)
        object.__setattr__(self, "points", points)
        object.__setattr__(self, "arc", np.concatenate([[0.0], np.cumsum(steps)]))

    @property
    def length(self) -> float:
        return float(self.arc[-1])

    def follower(self, goal: np.ndarray, approach_distance: float) -> GuideFollower:
        lead = approach_distance + LEAD_BEYOND_APPROACH
        return GuideFollower(self, np.asarray(goal, float), lead)


def densified(q: np.ndarray, max_step: float) -> np.ndarray:
    """The joint path q (T, 7) with poses inserted on each segment (linearly) so that no
    joint moves more than max_step (rad) between consecutive poses: (T', 7)."""
    q = np.asarray(q, float).reshape(-1, 7)
    out = [q[:1]]
    for a, b in zip(q[:-1], q[1:], strict=True):
        n = max(1, int(np.ceil(np.abs(b - a).max() / max_step)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.vstack(out)


@dataclass
class GuideFollower:
    """Where along a guide the end effector is, tick after tick; the sub-goal and posture."""

    guide: Guide
    goal: np.ndarray  # (3,) the real goal
    lead: float  # m of guide between the progress point and the sub-goal
    index: int = 0  # the progress point: the guide point nearest the end effector so far

    def step(self, ee: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """For the end effector at ee (3,): the sub-goal (3,), the posture (7,) and the way
        still to go (m: along the guide from the progress point, plus the distance to it)."""
        g = self.guide
        ahead = np.flatnonzero(
            (g.arc >= g.arc[self.index]) & (g.arc <= g.arc[self.index] + SEARCH_AHEAD)
        )
        gaps = np.linalg.norm(g.points[ahead] - ee, axis=1)
        self.index = int(ahead[np.argmin(gaps)])
        target = int(np.searchsorted(g.arc, g.arc[self.index] + self.lead))
        remaining = float(g.length - g.arc[self.index] + gaps.min())
        if target >= len(g.arc):  # the last stretch: the real goal and the guide's end pose
            return self.goal.copy(), g.q[-1].copy(), remaining
        return g.points[target].copy(), g.q[target].copy(), remaining
