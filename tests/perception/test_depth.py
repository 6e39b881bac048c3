import dataclasses

import numpy as np
import pytest

from cfplan.config import PerceptionConfig, load_config
from cfplan.core.geometry import BOX, look_at, make_primitive, signed_distance
from cfplan.perception.depth import (
    cell_centroids,
    depth_to_points,
    farthest_point_indices,
    focused,
    perceive,
    sample_points,
)

W, H = 64, 48
K = np.array([[50.0, 0, (W - 1) / 2], [0, 50.0, (H - 1) / 2], [0, 0, 1]])
CFG = PerceptionConfig()


def plane_depth(T: np.ndarray, normal, offset) -> np.ndarray:
    """Exact z-depth of the plane normal . p = offset seen by a camera at base_T_camera T."""
    u, v = np.meshgrid(np.arange(W), np.arange(H))
    rays = np.stack([(u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1], np.ones_like(u, float)], -1)
    n = np.asarray(normal, float)
    z = (offset - n @ T[:3, 3]) / (rays @ (T[:3, :3].T @ n))
    return np.where(z > 0, z, 0).astype(np.float32)


def test_points_of_a_tilted_plane_land_on_the_plane():
    T = look_at((1.5, 0.4, 1.2), (0.3, 0.0, 0.0), (0, 0, 1))
    depth = plane_depth(T, (0, 0, 1), 0.05)
    pts = depth_to_points(depth, K, T, CFG)
    assert pts.shape[0] > W * H // 2  # the rest lies outside the workspace box
    np.testing.assert_allclose(pts[:, 2], 0.05, atol=1e-5)  # float32 depth rounding


def test_box_face_points_match_geometry_within_a_pixel():
    # A camera looking straight down at a box's top face at z = 0.2 from z = 1.2.
    T = look_at((0.3, 0.0, 1.2), (0.3, 0.0, 0.0), (1, 0, 0))
    box = make_primitive(BOX, (0.3, 0.0, 0.1), (0.1, 0.1, 0.1))
    depth = plane_depth(T, (0, 0, 1), 0.2)
    pts_all = depth_to_points(depth, K, T, CFG)
    on_top = np.abs(pts_all[:, 0] - 0.3) <= 0.1
    on_top &= np.abs(pts_all[:, 1]) <= 0.1
    d = signed_distance(pts_all[on_top], box)[:, 0]
    pixel = 1.0 / K[0, 0]  # footprint of one pixel at 1 m range
    assert np.all(np.abs(d) <= pixel)


def test_masked_zero_nan_and_far_pixels_are_dropped():
    T = look_at((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (1, 0, 0))
    depth = np.full((H, W), 1.0, np.float32)
    depth[0, :] = 0.0
    depth[1, :] = np.nan
    depth[2, :] = 10.0
    keep = np.ones((H, W), bool)
    keep[3, :] = False
    pts = depth_to_points(depth, K, T, CFG, keep)
    assert pts.shape[0] == (H - 4) * W
    assert np.all(np.isfinite(pts))


def test_cell_centroids_average_points_per_cell():
    pts = np.array([[0.01, 0.01, 0.01], [0.03, 0.03, 0.03], [0.11, 0.0, 0.0]])
    c = cell_centroids(pts, (0, 0, 0), (1, 1, 1), 0.1, 1)
    np.testing.assert_allclose(c, [[0.02, 0.02, 0.02], [0.11, 0.0, 0.0]])
    assert cell_centroids(pts, (0, 0, 0), (1, 1, 1), 0.1, 2).shape == (1, 3)


def test_farthest_point_sampling_spreads_and_is_exact_size():
    rng = np.random.default_rng(0)
    pts = np.vstack([rng.normal(0, 0.01, (500, 3)), [[5, 0, 0]], [[-5, 0, 0]]])
    idx = farthest_point_indices(pts, 3, 0)
    assert len(set(idx.tolist())) == 3
    assert {500, 501} <= set(idx.tolist())
    out = sample_points(pts, 2500, np.random.default_rng(1))
    assert out.shape == (2500, 3)


def test_perceive_is_seeded_and_sized():
    T = look_at((1.5, 0.4, 1.2), (0.3, 0.0, 0.0), (0, 0, 1))
    depth = plane_depth(T, (0, 0, 1), 0.05)
    cfg = load_config().perception
    a = perceive(depth, K, T, cfg, np.random.default_rng(5))
    b = perceive(depth, K, T, cfg, np.random.default_rng(5))
    np.testing.assert_array_equal(a.points, b.points)
    assert a.points.shape == (cfg.n_points, 3)
    assert a.voxels.shape[1] == 4 and len(a.voxels) > 0
    np.testing.assert_allclose(a.voxels[:, 2], 0.05, atol=1e-4)  # centroids sit on the surface
    assert np.all(a.voxels[:, 3] == cfg.voxel_radius)


def test_empty_image_is_an_error():
    T = look_at((0.0, 0.0, 1.0), (0.0, 0.0, 0.0), (1, 0, 0))
    with pytest.raises(ValueError, match="no valid point"):
        perceive(np.zeros((H, W), np.float32), K, T, CFG, np.random.default_rng(0))


def test_fill_behind_extends_voxels_away_from_the_camera():
    from dataclasses import replace

    from cfplan.perception.depth import fill_behind

    cfg = replace(load_config().perception, occlusion_depth=0.08, voxel_pitch=0.04)
    camera = np.array([2.0, 0.0, 0.5])
    seen = np.array([[0.5, 0.0, 0.5]])
    out = fill_behind(seen, camera, cfg)
    assert len(out) == 3
    np.testing.assert_allclose(np.sort(out[:, 0]), [0.42, 0.46, 0.5], atol=1e-9)


def reference_farthest_points(points: np.ndarray, n: int, start: int) -> np.ndarray:
    """Farthest-point sampling by the book: O(n M), ties to the lowest index."""
    best = np.full(len(points), np.inf)
    chosen, current = [], start
    for _ in range(n):
        chosen.append(current)
        best = np.minimum(best, ((points - points[current]) ** 2).sum(axis=1))
        current = int(np.argmax(best))  # argmax: the first of equal maxima
    return np.array(chosen)


@pytest.mark.parametrize("lattice", [False, True])
def test_fast_farthest_point_sampling_equals_the_book(lattice):
    from cfplan.perception.depth import farthest_point_indices

    rng = np.random.default_rng(3)
    for _ in range(5):
        pts = rng.uniform(-1.0, 1.0, (int(rng.integers(800, 1500)), 3))
        if lattice:  # many equal distances: the tie-breaking must match too
            pts = np.round(pts * 10) / 10
        start = int(rng.integers(0, len(pts)))
        np.testing.assert_array_equal(
            farthest_point_indices(pts, 600, start), reference_farthest_points(pts, 600, start)
        )


def test_image_filters_equal_scipys():
    """The robot mask's dilation and minimum filter, written in numpy to spare scipy's
    import in plan --depth, give scipy.ndimage's answers (borders included)."""
    from scipy.ndimage import binary_dilation, minimum_filter

    from cfplan.perception.depth import dilate_cross, minimum_filter_square

    rng = np.random.default_rng(0)
    mask = rng.random((37, 53)) < 0.02
    mask[0, 10] = mask[36, 52] = True
    np.testing.assert_array_equal(dilate_cross(mask, 4), binary_dilation(mask, iterations=4))
    image = np.where(rng.random((37, 53)) < 0.1, rng.uniform(0.5, 2.0, (37, 53)), np.inf)
    np.testing.assert_array_equal(minimum_filter_square(image, 9), minimum_filter(image, size=9))


def test_round_the_goal_the_voxels_are_finer_and_smaller_elsewhere_unchanged():
    cfg = dataclasses.replace(CFG, focus_radius=0.2, focus_pitch=0.02)
    ys, zs = np.meshgrid(np.arange(-0.5, 0.5, 0.005), np.arange(0.0, 0.4, 0.005))
    wall = np.column_stack([np.full(ys.size, 0.6), ys.ravel(), zs.ravel()])  # a dense wall
    coarse_centres = cell_centroids(wall, cfg.workspace.lo, cfg.workspace.hi, 0.04, 3)
    coarse = np.column_stack([coarse_centres, np.full(len(coarse_centres), cfg.voxel_radius)])
    focus = np.array([0.55, 0.0, 0.2])
    out = focused(coarse, wall, focus, cfg)
    near = np.linalg.norm(out[:, :3] - focus, axis=1) <= cfg.focus_radius
    assert np.all(out[near, 3] == pytest.approx(cfg.voxel_radius * 0.5))  # the finer ones
    far = np.linalg.norm(coarse[:, :3] - focus, axis=1) > cfg.focus_radius
    np.testing.assert_array_equal(out[out[:, 3] == cfg.voxel_radius], coarse[far])
    # about four fine voxels per coarse one replaced: the wall's area, at half the pitch
    assert 3.0 < near.sum() / (~far).sum() < 5.0


def test_perceive_focuses_only_when_asked():
    T = look_at((1.5, 0.4, 1.2), (0.3, 0.0, 0.0), (0, 0, 1))
    depth = plane_depth(T, (0, 0, 1), 0.05)
    goal = np.array([0.3, 0.0, 0.15])
    cfg = dataclasses.replace(load_config().perception, focus_radius=0.2)
    plain = perceive(depth, K, T, cfg, np.random.default_rng(5)).voxels
    focus = perceive(depth, K, T, cfg, np.random.default_rng(5), None, goal).voxels
    assert np.all(plain[:, 3] == cfg.voxel_radius) and len(focus) > len(plain)
    assert (focus[:, 3] < cfg.voxel_radius).any()
    off = dataclasses.replace(cfg, focus_radius=0.0)
    unfocused = perceive(depth, K, T, off, np.random.default_rng(5), None, goal).voxels
    np.testing.assert_array_equal(unfocused, plain)
