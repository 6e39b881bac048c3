"""The seen/free/unseen map: rays clear the space they cross, end in surfaces, and leave
unseen what lies behind surfaces and behind the arm."""

import numpy as np

from cfplan.core.geometry import look_at
from cfplan.perception.visibility import (
    FREE,
    OCCUPIED,
    UNSEEN,
    _distance_to_seen,
    behind_arm_depth,
    build_visibility,
)

LO, HI, PITCH = (-1.0, -1.0, -1.0), (1.0, 1.0, 1.9), 0.05
W = H = 64
K = np.array([[40.0, 0, 31.5], [0, 40.0, 31.5], [0, 0, 1]])
T = look_at((0.0, 0.0, 2.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))  # looking down -z


def _state(vis, z):
    """The state of the cell on the camera's axis at height z."""
    i = int((0.0 - LO[0]) / PITCH)
    m = int((z - LO[2]) / PITCH)
    return vis.state[i, i, m]


def test_a_floor_clears_the_space_above_it_and_hides_the_space_below():
    depth = np.full((H, W), 2.0, np.float32)  # a floor at z = 0
    vis = build_visibility(depth, np.zeros((H, W), bool), K, T, LO, HI, PITCH, 5.0, 1)
    assert _state(vis, 0.5) == FREE and _state(vis, 0.001) == OCCUPIED
    assert _state(vis, -0.5) == UNSEEN
    below = vis.unseen_depth_at(np.array([[0.0, 0.0, -0.3], [0.0, 0.0, -0.6], [0, 0, 0.5]]))
    assert 0.2 < below[0] < below[1] and below[2] == 0.0


def test_behind_the_arm_is_unseen_unless_the_surface_round_it_carries_on():
    depth = np.full((H, W), 2.0, np.float32)
    arm = np.zeros((H, W), bool)
    arm[24:40, 24:40] = True
    depth[arm] = 1.0  # the arm, 1 m below the camera, hides the floor under it
    hidden = build_visibility(depth, arm, K, T, LO, HI, PITCH, 5.0, 1, no_return_free=False)
    assert _state(hidden, 0.5) == UNSEEN and _state(hidden, 1.5) == FREE
    behind = behind_arm_depth(depth, arm, 1)
    assert np.allclose(behind[arm], 2.0) and np.isnan(behind[~arm]).all()
    carried = build_visibility(depth, arm, K, T, LO, HI, PITCH, 5.0, 1, behind)
    assert _state(carried, 0.5) == FREE
    assert _state(hidden, 1.0) != OCCUPIED  # a ray that ends at the arm marks nothing


def test_pixels_without_a_return_clear_their_rays_only_when_told_to():
    depth = np.zeros((H, W), np.float32)
    nothing = np.zeros((H, W), bool)
    free = build_visibility(depth, nothing, K, T, LO, HI, PITCH, 3.0, 1, no_return_free=True)
    unknown = build_visibility(depth, nothing, K, T, LO, HI, PITCH, 3.0, 1, no_return_free=False)
    assert _state(free, 0.0) == FREE and _state(unknown, 0.0) == UNSEEN
    assert not (free.state == OCCUPIED).any()


def test_the_arm_at_the_image_pose_holds_no_obstacle():
    depth = np.zeros((H, W), np.float32)
    sphere = np.array([[0.5, 0.5, 0.5, 0.1]])
    vis = build_visibility(
        depth, np.zeros((H, W), bool), K, T, LO, HI, PITCH, 3.0, 1, None, sphere, False
    )
    assert vis.unseen_depth_at(sphere[:, :3])[0] == 0.0


def test_the_distance_to_seen_space_is_the_euclidean_one():
    rng = np.random.default_rng(0)
    state = (rng.uniform(size=(9, 7, 8)) < 0.05).astype(np.uint8)
    got = _distance_to_seen(state, 1.0)
    seen = np.argwhere(state > 0)
    cells = np.argwhere(np.ones_like(state))
    want = np.sqrt(((cells[:, None] - seen[None]) ** 2).sum(-1)).min(1).reshape(state.shape)
    np.testing.assert_allclose(got, want, rtol=1e-6)
