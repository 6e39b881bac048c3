"""Franka Emika Panda joint data, as in the URDF that ships with pybullet_data
(franka_panda/panda.urdf), which the simulator loads."""

from __future__ import annotations

import math

import numpy as np

N_JOINTS = 7
# rad; the URDF's limits (slightly wider than Franka's datasheet, which a real robot enforces)
Q_LOWER = np.array([-2.9671, -1.8326, -2.9671, -3.1416, -2.9671, -0.0873, -2.9671])
Q_UPPER = np.array([2.9671, 1.8326, 2.9671, 0.0, 2.9671, 3.8223, 2.9671])


def origin_transform(xyz, rpy) -> np.ndarray:
    """The 4 x 4 transform of a URDF <origin xyz=... rpy=...> (fixed-axis roll, pitch, yaw)."""
    r, p, y = (float(v) for v in rpy)
    cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    T = np.eye(4)
    T[:3, :3] = [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
        [-sp, cp * sr, cp * cr],
    ]
    T[:3, 3] = [float(v) for v in xyz]
    return T
