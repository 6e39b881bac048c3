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
