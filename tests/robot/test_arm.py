"""The simulator-free arm: the same kinematics as PyBullet, and a silhouette that covers
what PyBullet's segmentation mask calls the robot."""

import numpy as np
import pytest

from cfplan.config import load_config
from cfplan.core.geometry import Primitives
from cfplan.planner.gains import default_gains
from cfplan.robot.arm import KinematicArm, sphere_silhouette
from cfplan.sim.camera import Camera
from cfplan.sim.rollout import run_rollout

POSES = [
    (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785),
    (0.6, 0.3, -0.4, -1.6, 0.5, 1.4, 0.0),
    (-1.0, -0.8, 0.9, -2.6, -0.7, 2.8, 1.5),
]


@pytest.mark.parametrize("placement", ["fixed", "shell"])
def test_sphere_silhouette_covers_the_rendered_arm(world, placement):
    cfg = load_config(None, [f"camera.placement={placement}"]).camera
    rng = np.random.default_rng(5)
    for q in POSES:
        camera = Camera.from_config(cfg, rng)
        world.set_q(np.array(q))
        image = camera.render(world)
        robot = image.body == world.robot
        drawn = sphere_silhouette(
            np.array(q), camera.K, camera.base_T_camera, cfg.width, cfg.height
        )
        covered = np.isfinite(drawn)
        assert robot.sum() > 500
        assert (robot & covered).sum() / robot.sum() >= 0.995
        assert covered.sum() < 2.5 * robot.sum()  # conservative, not the whole image
        # Where it covers the arm, the drawn front lies at or before the true surface.
        assert np.all(drawn[robot & covered] <= image.depth[robot & covered] + 1e-3)


def test_kinematic_arm_follows_like_the_simulator(world):
    """The same rollout on an empty world: the numba arm and PyBullet's give one path."""
    cfg = load_config(None)
    voxels = np.array([[0.45, 0.05, 0.45, 0.03], [0.45, -0.05, 0.45, 0.03]])
    start_q, goal = np.array(POSES[0]), np.array([0.45, 0.3, 0.35])
    runs = [
        run_rollout(arm, Primitives.empty(), voxels, start_q, goal, default_gains(cfg.planner), cfg)
        for arm in (world, KinematicArm())
    ]
    assert len(runs[0].q) == len(runs[1].q)
    np.testing.assert_allclose(runs[0].q, runs[1].q, atol=1e-5)
    assert runs[1].reached
