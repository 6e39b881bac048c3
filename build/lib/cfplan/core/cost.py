"""Trajectory cost of a whole rollout (numpy).

J = w_cl C_cl + w_pl C_pl + w_sm C_sm + w_gd C_gd + contact_penalty * contact, with
C_cl the mean of 1/clearance over time, C_pl the path length, C_sm the mean squared second
difference of the path and C_gd the final distance to the goal (paper, Sec. VI-B).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class CostTerms:
    J: float
    clearance: float  # C_cl
    path_length: float  # C_pl
    smoothness: float  # C_sm
    goal_distance: float  # C_gd
    contact: bool
    success: bool


def trajectory_cost(
    path: np.ndarray,
    clearance: np.ndarray,
    goal: np.ndarray,
    contact: bool,
    weights: tuple[float, float, float, float],
    contact_penalty: float,
    success_distance: float,
    clearance_cap: float,
    clearance_floor: float = 1e-3,
) -> CostTerms:
    """Cost of an end-effector path (T, 3) with its clearance (T,) to the true obstacles.

    A contact adds contact_penalty and is never a success; success also needs the final
    point within success_distance of the goal."""
    path = np.asarray(path, float)
    clear = np.clip(np.asarray(clearance, float), clearance_floor, clearance_cap)
    c_cl = float(np.mean(1.0 / clear))
    steps = np.diff(path, axis=0)
    c_pl = float(np.linalg.norm(steps, axis=1).sum())
    c_sm = float(np.mean(np.sum(np.diff(path, 2, axis=0) ** 2, axis=1))) if len(path) > 2 else 0.0
    c_gd = float(np.linalg.norm(path[-1] - goal))
    w_cl, w_pl, w_sm, w_gd = weights
    J = w_cl * c_cl + w_pl * c_pl + w_sm * c_sm + w_gd * c_gd + (contact_penalty if contact else 0)
    success = (not contact) and c_gd <= success_distance
    return CostTerms(float(J), c_cl, c_pl, c_sm, c_gd, bool(contact), bool(success))
