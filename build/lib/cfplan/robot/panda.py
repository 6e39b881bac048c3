"""Franka Emika Panda joint data, as in the URDF that ships with pybullet_data
(franka_panda/panda.urdf), which the simulator loads."""

from __future__ import annotations

import math

import numpy as np

N_JOINTS = 7
# rad; the URDF's limits (slightly wider than Franka's datasheet, which a real robot enforces)
Q_LOWER = np.array([-2.9671, -1.8326, -2.9671, -3.1416, -2.9671, -0.0873, -2.9671])
Q_UPPER = np.array([2.9671, 1.8326, 2.9671, 0.0, 2.9671, 3.8223, 2.9671])

# Franka Emika's datasheet limits, which the robot itself enforces (it stops with a reflex
# when commanded joint positions at 1 kHz break them): "Robot and interface
# specifications", Franka Control Interface documentation (libfranka's limits).
DATASHEET_Q_LOWER = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
DATASHEET_Q_UPPER = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
MAX_VELOCITY = np.array([2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61])  # rad/s
MAX_ACCELERATION = np.array([15.0, 7.5, 10.0, 12.5, 15.0, 20.0, 20.0])  # rad/s^2
MAX_JERK = np.array([7500.0, 3750.0, 5000.0, 6250.0, 7500.0, 10000.0, 10000.0])  # rad/s^3
COMMAND_RATE = 1000.0  # Hz: the rate at which the robot takes joint commands
# The range the controller keeps each joint in (and RRT-Connect samples): the datasheet's,
# JOINT_MARGIN inside, so that a re-timed path, which follows a spline through the
# controller's waypoints, stays within what the robot accepts.
JOINT_MARGIN = 0.02  # rad
PLAN_Q_LOWER = DATASHEET_Q_LOWER + JOINT_MARGIN
PLAN_Q_UPPER = DATASHEET_Q_UPPER - JOINT_MARGIN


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
