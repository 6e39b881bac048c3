"""The Panda without a simulator: joint data, kinematics and the sphere model (numpy/numba)."""
