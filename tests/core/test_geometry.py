import numpy as np
import pytest

from cfplan.core.geometry import (
    BOX,
    CYLINDER,
    SPHERE,
    Primitives,
    clearance,
    look_at,
    make_primitive,
    quat_to_matrix,
    signed_distance,
    transform_points,
)


def test_sphere_distance():
    s = make_primitive(SPHERE, (1, 0, 0), (0.5, 0, 0))
    d = signed_distance(np.array([[3, 0, 0], [1, 0, 0]]), s)[:, 0]
    np.testing.assert_allclose(d, [1.5, -0.5])


def test_box_distance_outside_edge_and_inside():
    b = make_primitive(BOX, (0, 0, 0), (1, 2, 3))
    pts = np.array([[2, 0, 0], [2, 3, 0], [0, 0, 0]])
    np.testing.assert_allclose(signed_distance(pts, b)[:, 0], [1.0, np.sqrt(2), -1.0])


def test_rotated_cylinder_distance():
    # A cylinder along x (rotated 90 deg about y): radius 0.1, half length 0.5.
    q = (0.0, np.sin(np.pi / 4), 0.0, np.cos(np.pi / 4))
    c = make_primitive(CYLINDER, (0, 0, 0), (0.1, 0.5, 0), q)
    pts = np.array([[0, 0, 1.0], [1.0, 0, 0], [0.4, 0, 0]])
    np.testing.assert_allclose(signed_distance(pts, c)[:, 0], [0.9, 0.5, -0.1], atol=1e-12)


def test_clearance_is_min_over_primitives():
    prims = make_primitive(SPHERE, (1, 0, 0), (0.1, 0, 0)).concat(
        make_primitive(SPHERE, (-2, 0, 0), (0.1, 0, 0))
    )
    np.testing.assert_allclose(clearance(np.zeros((1, 3)), prims), [0.9])


def test_quaternion_matrix_is_rotation():
    R = quat_to_matrix(np.array([0.1, 0.2, 0.3, 0.9]))
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)


def test_look_at_points_optical_axis_at_target():
    T = look_at((2, 0, 1), (0, 0, 0), (0, 0, 1))
    ahead = transform_points(T, np.array([[0, 0, np.sqrt(5)]]))[0]
    np.testing.assert_allclose(ahead, [0, 0, 0], atol=1e-12)
    assert T[2, 1] < 0  # image y (down) points downwards in the world


def test_clearance_to_voxel_spheres_is_bit_identical_to_the_general_formula():
    """Unturned spheres take a compiled path (plan --depth's 2,000 voxels); turned boxes
    skip no rotation. Both must give signed_distance's numbers exactly."""
    rng = np.random.default_rng(5)
    n = 1500
    size = np.zeros((n, 3))
    size[:, 0] = rng.uniform(0.005, 0.05, n)
    voxels = Primitives(
        np.full(n, SPHERE), rng.uniform(-1, 1, (n, 3)), np.tile([0, 0, 0, 1.0], (n, 1)), size
    )
    points = rng.uniform(-1, 1, (300, 3))
    np.testing.assert_array_equal(
        clearance(points, voxels), signed_distance(points, voxels).min(axis=1)
    )
    turned = Primitives(
        np.array([BOX, BOX]),
        np.zeros((2, 3)),
        np.array([[0, 0, 0, 1.0], [0, 0, np.sin(0.4), np.cos(0.4)]]),
        np.full((2, 3), 0.1),
    )
    d = signed_distance(np.array([[0.12, 0.0, 0.0]]), turned)[0]
    assert d[0] == pytest.approx(0.02) and d[1] < 0  # the turned box's corner covers it


def test_a_rotation_matrix_gives_back_its_quaternion():
    from cfplan.core.geometry import matrix_to_quat, quat_to_matrix, random_quaternion

    rng = np.random.default_rng(7)
    turns = [random_quaternion(rng) for _ in range(500)]
    turns += [np.array(q, float) for q in ([1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0])]  # 180 deg
    for q in turns:
        back = matrix_to_quat(quat_to_matrix(q))
        assert back[3] >= 0 and abs(np.linalg.norm(back) - 1) < 1e-12
        np.testing.assert_allclose(back, q if q[3] >= 0 else -q, atol=1e-9)
