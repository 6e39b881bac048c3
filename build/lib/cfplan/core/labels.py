"""One scene's label as plain data: what the labelling loop returns and the labels file holds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LabelRecord:
    """One scene's label: gains (36,) the best found (lowest J, successes first), its cost and
    success; history_* (E, ...) every evaluation in order; default_*: evaluation 0 (the
    config's default gains); gp_fallbacks: HEBO surrogate failures; seconds spent searching
    and rolling out. Written by the label stage, read back by training and evaluation."""

    index: int
    gains: np.ndarray
    cost: float
    success: bool
    history_gains: np.ndarray
    history_cost: np.ndarray
    history_success: np.ndarray
    default_cost: float
    default_success: bool
    gp_fallbacks: int
    search_seconds: float = 0.0
    rollout_seconds: float = 0.0


def robust_gains(
    history_gains: np.ndarray, history_cost: np.ndarray, history_success: np.ndarray, k: int
) -> np.ndarray | None:
    """The log-mean (36,) of the k cheapest successful evaluations of one scene's search
    (history_gains (E, 36), history_cost (E,), history_success (E,)), or None without a
    success. Many gain vectors are nearly equally good; their centre is a steadier target
    than the single argmin, which moves between HEBO seeds nearly as much as between scenes."""
    ok = np.flatnonzero(np.asarray(history_success, bool))
    if not len(ok):
        return None
    best = ok[np.argsort(np.asarray(history_cost)[ok], kind="stable")[:k]]
    return np.exp(np.log(np.maximum(np.asarray(history_gains)[best], 1e-6)).mean(axis=0))
