"""Perception: a depth image to points and voxel spheres (depth), the robot masked out at
its joint state (robot_mask), and the map of seen, free and unseen space (visibility).
Pure numpy/numba; no I/O."""
