"""Franka Emika Panda joint data, as in the URDF that ships with pybullet_data
(franka_panda/panda.urdf), which the simulator loads."""

from __future__ import annotations

import numpy as np

N_JOINTS = 7
# rad; the URDF's limits (slightly wider than Franka's datasheet, which a real robot enforces)
Q_LOWER = np.array([-2.9671, -1.8326, -2.9671, -3.1416, -2.9671, -0.0873, -2.9671])
Q_UPPER = np.array([2.9671, 1.8326, 2.9671, 0.0, 2.9671, 3.8223, 2.9671])
