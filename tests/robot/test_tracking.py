"""The controller's kernels: the small QP that keeps the velocity dampers."""

from __future__ import annotations

import numpy as np

from cfplan.robot.tracking import constrained_step


def test_constrained_step_ignores_a_row_no_joint_can_change():
    """A sphere on the fixed base link near a voxel gives a zero constraint row (seen beside
    a bin wall): the step must still solve the other rows, not divide by zero."""
    H = np.eye(7)
    g = np.zeros(7)
    g[0] = -1.0  # the task pulls joint 0 negative
    A = np.zeros((2, 7))
    A[1, 0] = 1.0  # ... but row 1 wants dq_0 >= 0
    bound = np.array([0.5, 0.0])  # row 0 (all zeros) cannot be met by any step
    dq = constrained_step(H, g, A, bound, np.array([True, True]), 0.01)
    assert np.all(np.isfinite(dq))
    assert dq[0] >= -1e-9
