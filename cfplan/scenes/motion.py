"""Obstacles that move: a box that crosses the straight way to the goal, one that slides
into the way and stays, one that blocks the goal for a while and leaves.

A mover is a box (half extents (3,)) whose centre follows straight segments between
waypoints p (M, 3) reached at times t (M,) s from the start of the task; before t[0] it
waits at p[0], after t[-1] at p[-1]. Movers are drawn so that they never touch the arm at
its start pose (a robot that stays at rest is not hit) and stay at least STAY_CLEAR from
the goal and the start's end effector where they stop; speeds are scenes.mover_speed.
Pure numpy; no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

MOTIONS = ("cross", "drop", "block")
STAY_CLEAR = 0.12  # m: a mover that stops keeps its centre this far from goal and start
OFF_PATH = 0.55  # m: where a mover comes from, sideways of the straight way


@dataclass(frozen=True)
class Mover:
    """kind (one of MOTIONS), half (3,) box half extents, t (M,) s, p (M, 3) m."""

    kind: str
    half: np.ndarray
    t: np.ndarray
    p: np.ndarray

    def position_at(self, t: float) -> np.ndarray:
        """The box centre (3,) at time t (s)."""
        return np.array([np.interp(t, self.t, self.p[:, a]) for a in range(3)])


def _sideways(start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """A unit vector across the straight way, horizontal where the way is not vertical."""
    way = (goal - start) / max(np.linalg.norm(goal - start), 1e-9)
    side = np.cross(way, [0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-6:
        side = np.cross(way, [1.0, 0.0, 0.0])
    return side / np.linalg.norm(side)


def sample_mover(
    kind: str, rng: np.random.Generator, start: np.ndarray, goal: np.ndarray, speed, hold
) -> Mover:
    """One mover of `kind` for the way start (3,) -> goal (3,) (end-effector points);
    speed: (lo, hi) m/s; hold: (lo, hi) s a blocking mover stays."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    side = _sideways(start, goal) * rng.choice([-1.0, 1.0])
    v = float(rng.uniform(*speed))
    half = np.full(3, float(rng.uniform(0.03, 0.05)))
    if kind == "cross":  # through the way at 40-70 % of it, some time in the first 2 s
        at = start + rng.uniform(0.4, 0.7) * (goal - start)
        t_cross = float(rng.uniform(0.5, 2.0))
        t = np.array([t_cross - OFF_PATH / v, t_cross + OFF_PATH / v])
        p = np.array([at - OFF_PATH * side, at + OFF_PATH * side])
    elif kind == "drop":  # slides into the way at 50-70 % of it and stays
        at = start + rng.uniform(0.5, 0.7) * (goal - start)
        t_in = float(rng.uniform(0.5, 1.5))
        t = np.array([t_in - OFF_PATH / v, t_in])
        p = np.array([at + OFF_PATH * side, at])
    elif kind == "block":  # sits in front of the goal for hold s, then leaves
        way = (goal - start) / max(np.linalg.norm(goal - start), 1e-9)
        at = goal - STAY_CLEAR * way
        t_in, stay = float(rng.uniform(0.3, 1.0)), float(rng.uniform(*hold))
        t = np.array([t_in - OFF_PATH / v, t_in, t_in + stay, t_in + stay + OFF_PATH / v])
        p = np.array([at + OFF_PATH * side, at, at, at + OFF_PATH * side])
    else:
        raise ValueError(f"unknown motion {kind!r} (known: {', '.join(MOTIONS)})")
    return Mover(kind, half, t, p)


def swept_points(mover: Mover, step: float = 0.02) -> np.ndarray:
    """Box centres (N, 3) along the mover's whole path, no more than `step` m apart."""
    out = [mover.p[:1]]
    for a, b in zip(mover.p[:-1], mover.p[1:], strict=True):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / step)))
        out.append(a + np.linspace(0.0, 1.0, n + 1)[1:, None] * (b - a))
    return np.vstack(out)
