"""The classic monitor-and-replan baseline for the closed loop: RRT-Connect against the living
map, followed along its path, re-planned from where the arm is whenever the rest of the path
touches what the map now holds (or passes through unseen space).

`ReplanningRRT` is a ReactivePlanner with another planner inside: the same map, the same
online limiter and the same check of each command with the stop after it, so that the two
loops differ only in how they choose where to go. Its ticks wait for the sampler when it
re-plans (up to `iterations` of RRT-Connect): evaluate reports the tick latency that costs.
"""

from __future__ import annotations

import numpy as np

from cfplan.baselines.rrt import (
    MAP_MAX_STEP,
    goal_pose,
    perceived_motion,
    perceived_validity,
    plan_rrt_connect,
)
from cfplan.config import Config
from cfplan.control.reactive import ReactivePlanner
from cfplan.robot.distance import check_path
from cfplan.robot.panda import PLAN_Q_LOWER, PLAN_Q_UPPER
from cfplan.sim.rollout import NO_VOXELS

PATH_SPEED = 1.0  # rad/s: how fast the target moves along the path (joint-space length)
PATH_STEP = 0.02  # rad: the followed path is sampled this finely


class ReplanningRRT(ReactivePlanner):
    """reset(goal, q) per task; step(depth, camera, q, t) per frame, as ReactivePlanner."""

    follows_guides = False  # it is a sampler's path itself

    def __init__(self, cfg: Config, iterations: int):
        super().__init__(None, cfg)
        self.iterations = iterations
        self.replans = 0
        self._path: np.ndarray | None = None  # (P, 7), PATH_STEP apart
        self._at = 0.0  # how far along it (rad) the target is

    def reset(self, goal, q) -> None:
        super().reset(goal, q)
        self._path, self._at, self.replans = None, 0.0, 0
        noise = np.random.default_rng(0).normal(0.0, 0.3, (4, 7))
        start = np.asarray(q, float)
        self._seeds = np.clip(
            np.vstack([start, self.cfg.robot.home_q, start + noise]), PLAN_Q_LOWER, PLAN_Q_UPPER
        )

    def step(self, depth, camera, q, t: float):
        command = super().step(depth, camera, q, t)
        if command.status.startswith("stopped"):  # the way it followed is not safe: anew
            self._path = None
        return command

    def _first_frame(self, depth, camera, q, ee, timings: dict) -> None:
        pass  # no gains and no first plan: the sampler plans from the first frame on

    def _target(self, q, ee, voxels, grid) -> np.ndarray | None:
        grid = grid if grid is not None else NO_VOXELS  # nothing seen yet
        if self._path is None or self._blocked(grid):
            self._path = self._plan(self.limiter.q, grid)
            self._at = 0.0
            if self._path is None:
                return None
        end = PATH_STEP * (len(self._path) - 1)
        self._at = min(self._at + PATH_SPEED * self.cfg.planner.tick, end)
        return self._path[int(round(self._at / PATH_STEP))]

    def _plan(self, q: np.ndarray, grid) -> np.ndarray | None:
        """A path (P, 7) from q to a goal pose, both valid on the map; None if none."""
        self.replans += 1
        seen = self.map.visibility() if self.cfg.verify.unseen == "refuse" else None
        valid = perceived_validity(grid, seen, self.cfg.verify.unseen_tolerance)
        if not valid(q):
            return None
        goal_q = goal_pose(self.goal, self._seeds, valid, self.cfg.rollout)
        if goal_q is None:
            return None
        motion = perceived_motion(grid, seen, self.cfg.verify.unseen_tolerance)
        result = plan_rrt_connect(
            valid, q, goal_q, self.iterations, valid_motion=motion, max_step=MAP_MAX_STEP
        )
        return _resampled(result.q, PATH_STEP) if result.solved else None

    def _blocked(self, grid) -> bool:
        """Whether the rest of the path touches the map's occupied cells (its unseen space
        is checked with every command)."""
        rest = self._path[int(self._at / PATH_STEP) :]
        return bool(len(rest) > 1 and check_path(rest, grid).contact)


def _resampled(q: np.ndarray, step: float) -> np.ndarray:
    """The straight segments of q (T, 7) sampled every `step` rad of joint-space length."""
    lengths = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))]
    at = np.arange(0.0, lengths[-1] + 1e-12, step)
    if at[-1] < lengths[-1]:
        at = np.r_[at, lengths[-1]]
    return np.stack([np.interp(at, lengths, q[:, j]) for j in range(q.shape[1])], axis=1)
