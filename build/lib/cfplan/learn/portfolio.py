"""Portfolios of gain vectors: a short list whose members, tried in order until one is safe
(plan --depth --candidates K --pick first), cover as many scenes as possible. Chosen
greedily on training scenes from a matrix of which vector is safe on which scene (numpy).

Shapes: safe (V, S) bool, cost (V, S) float (J of each rollout), for V vectors, S scenes.
"""

from __future__ import annotations

import numpy as np


def greedy_portfolio(safe: np.ndarray, cost: np.ndarray, size: int, first: int = 0) -> list[int]:
    """Row indices of up to `size` vectors: `first` (the default gains), then each time the
    vector safe on the most scenes none chosen so far is safe on (ties: the lower median J
    over those scenes, then the lower index). Stops early when no vector adds a scene."""
    safe = np.asarray(safe, bool)
    cost = np.asarray(cost, float)
    chosen = [first]
    covered = safe[first].copy()
    while len(chosen) < size:
        gain = (safe & ~covered).sum(axis=1)
        gain[chosen] = -1
        best = int(gain.max())
        if best <= 0:
            break
        tied = np.flatnonzero(gain == best)
        medians = [np.median(cost[v][safe[v] & ~covered]) for v in tied]
        pick = int(tied[int(np.argmin(medians))])
        chosen.append(pick)
        covered |= safe[pick]
    return chosen


def coverage_curve(safe: np.ndarray, order: list[int]) -> np.ndarray:
    """Share of scenes (K,) on which at least one of the first k vectors of order is safe."""
    safe = np.asarray(safe, bool)
    return np.array([safe[order[: k + 1]].any(axis=0).mean() for k in range(len(order))])
