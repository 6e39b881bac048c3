"""The manipulability force from a 3x7 translational Jacobian (numpy)."""

from __future__ import annotations

import numpy as np


def smallest_singular(J: np.ndarray) -> tuple[float, np.ndarray]:
    """sigma_min and its left singular vector w_min (3,) of a (3, 7) Jacobian."""
    U, S, _ = np.linalg.svd(J)
    return float(S[-1]), U[:, -1].copy()


def joint_step_along(J: np.ndarray, direction: np.ndarray, step: float) -> np.ndarray:
    """Joint change (7,) that moves the point by `step` metres along `direction` (3,)."""
    return np.linalg.pinv(J) @ (step * direction)


def manipulability_direction(
    J: np.ndarray, sigma_plus: float, sigma_minus: float, sigma_threshold: float
) -> np.ndarray:
    """lambda * w_min (3,), the unscaled manipulability force (the agent multiplies by k_manip).

    w_min's sign is ambiguous; sigma_plus / sigma_minus are sigma_min after a small motion
    along +w_min / -w_min, and the force points the way that raises sigma_min. lambda rises
    linearly from 0 at sigma_threshold to 1 at a singular pose."""
    sigma, w = smallest_singular(J)
    lam = max(0.0, 1.0 - sigma / sigma_threshold)
    if lam == 0.0:
        return np.zeros(3)
    sign = 1.0 if sigma_plus >= sigma_minus else -1.0
    return lam * sign * w
