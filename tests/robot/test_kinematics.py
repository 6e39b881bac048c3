"""The numba Panda against PyBullet: frames, end effector, Jacobian; the sphere model covers
every collision-mesh surface sample."""

import numpy as np
import pytest

from cfplan.robot import kinematics as kin
from cfplan.robot.panda import Q_LOWER, Q_UPPER

PYBULLET_LINK_OF_BODY = {b: b - 1 for b in range(1, 8)} | {kin.HAND: 8}


def random_configurations(n: int, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(Q_LOWER, Q_UPPER, size=(n, 7))


def test_body_frames_equal_pybullet(world):
    for q in random_configurations(20):
        world.set_q(q)
        F = kin.frames(q)
        for body, link in PYBULLET_LINK_OF_BODY.items():
            state = world.client.getLinkState(world.robot, link, computeForwardKinematics=True)
            R = np.asarray(world.client.getMatrixFromQuaternion(state[5])).reshape(3, 3)
            np.testing.assert_allclose(F[body, :3, 3], state[4], atol=1e-6)
            np.testing.assert_allclose(F[body, :3, :3], R, atol=1e-6)
        np.testing.assert_allclose(kin.ee_position(q), world.ee_position(), atol=1e-6)


def test_jacobian_equals_pybullet(world):
    for q in random_configurations(10, seed=1):
        world.set_q(q)
        np.testing.assert_allclose(kin.ee_jacobian(q), world.jacobian(q), atol=1e-6)


def test_point_jacobian_is_the_derivative_of_the_sphere_centres():
    q = random_configurations(1, seed=2)[0]
    eps = 1e-6
    centres = kin.arm_spheres(q)[:, :3]
    F = kin.frames(q)
    for s in range(0, kin.N_SPHERES, 7):
        J = kin.point_jacobian(F, kin.SPHERE_BODY[s], centres[s])
        for j in range(7):
            dq = np.zeros(7)
            dq[j] = eps
            numeric = (kin.arm_spheres(q + dq)[s, :3] - centres[s]) / eps
            np.testing.assert_allclose(J[:, j], numeric, atol=1e-5)


@pytest.mark.parametrize("table", ["coarse", "fine"])
def test_sphere_model_covers_every_collision_mesh_sample(table):
    """Every vertex of the URDF's collision meshes, and points on every triangle <= 4 mm
    apart, lies inside the union of spheres (in each body's frame: FK moves both rigidly):
    for the planner's model and the final check's fine one alike."""
    import xml.etree.ElementTree as ET

    from cfplan.robot.sphere_table import BODIES
    from scripts.tools.fit_spheres import URDF, collision_geometry

    bodies = collision_geometry(ET.parse(URDF).getroot())
    spheres = kin.SPHERE_TABLE if table == "coarse" else kin.FINE_SPHERES
    for name, points in bodies.items():
        index = list(BODIES).index(name)
        sph = spheres[spheres[:, 0] == index, 1:]
        gap = np.linalg.norm(points[:, None] - sph[None, :, :3], axis=2) - sph[None, :, 3]
        assert gap.min(axis=1).max() <= 1e-9, name
    assert len(spheres) <= (60 if table == "coarse" else 240)
