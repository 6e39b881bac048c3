"""Depth image -> point cloud -> 2,500 points and spherical voxels.

Takes (depth, intrinsics, base_T_camera) and nothing simulator-specific, so the same code
serves rendered scenes and real camera images. The per-pixel and per-point loops are
compiled with numba: one pass over a 640 x 480 image costs about a millisecond.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cfplan.config import PerceptionConfig
from cfplan.core.jit import kernel


@dataclass(frozen=True)
class Perception:
    """points (n_points, 3) sampled cloud; voxels (V, 4) centre xyz + radius; n_cloud: the
    number of valid base-frame points before subsampling."""

    points: np.ndarray
    voxels: np.ndarray
    n_cloud: int


def perceive(
    depth: np.ndarray,
    K: np.ndarray,
    base_T_camera: np.ndarray,
    cfg: PerceptionConfig,
    rng: np.random.Generator,
    keep: np.ndarray | None = None,
    focus: np.ndarray | None = None,
) -> Perception:
    """Run the whole perception chain on one depth image (H, W) in metres.

    `keep` (H, W) bool masks out pixels (the robot's own); zero, NaN and far pixels are
    dropped; focus (3,): the goal, round which the voxels are finer (cfg.focus_radius).
    Raises ValueError if no point of the image lies in the workspace.
    """
    cloud = depth_to_points(depth, K, base_T_camera, cfg, keep)
    if cloud.shape[0] == 0:
        raise ValueError("the depth image has no valid point inside the workspace")
    fine = cell_centroids(cloud, cfg.workspace.lo, cfg.workspace.hi, cfg.downsample_pitch, 1)
    points = sample_points(fine, cfg.n_points, rng)
    centres = cell_centroids(
        cloud, cfg.workspace.lo, cfg.workspace.hi, cfg.voxel_pitch, cfg.min_points_per_voxel
    )
    if cfg.occlusion_depth > 0:
        centres = fill_behind(centres, base_T_camera[:3, 3], cfg)
    voxels = np.hstack([centres, np.full((centres.shape[0], 1), cfg.voxel_radius)])
    if focus is not None and cfg.focus_radius > 0:
        voxels = focused(voxels, cloud, np.asarray(focus, float), cfg)
    return Perception(points, voxels, cloud.shape[0])


def focused(voxels: np.ndarray, cloud: np.ndarray, focus: np.ndarray, cfg) -> np.ndarray:
    """The voxels (N, 4) with those whose centre lies within cfg.focus_radius of focus (3,)
    replaced by finer ones (cfg.focus_pitch cells) from the cloud's points (P, 3) there."""
    ratio = cfg.focus_pitch / cfg.voxel_pitch
    near = np.linalg.norm(cloud - focus, axis=1) <= cfg.focus_radius
    min_count = max(1, int(np.ceil(cfg.min_points_per_voxel * ratio**2)))
    ws = cfg.workspace
    fine = cell_centroids(cloud[near], ws.lo, ws.hi, cfg.focus_pitch, min_count)
    far = np.linalg.norm(voxels[:, :3] - focus, axis=1) > cfg.focus_radius
    fine_voxels = np.hstack([fine, np.full((len(fine), 1), cfg.voxel_radius * ratio)])
    return np.vstack([voxels[far], fine_voxels])


def fill_behind(centres: np.ndarray, camera: np.ndarray, cfg: PerceptionConfig) -> np.ndarray:
    """Add voxels behind each seen surface voxel, along its viewing ray, every voxel pitch up
    to cfg.occlusion_depth: one camera sees only the near side of an object, and the far
    side is where the arm may come from. (M, 3) -> (M', 3), deduplicated on the grid."""
    rays = centres - camera
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    steps = np.arange(1, int(cfg.occlusion_depth / cfg.voxel_pitch) + 1) * cfg.voxel_pitch
    behind = centres[None] + steps[:, None, None] * rays[None]
    ws = cfg.workspace
    every = np.concatenate([centres, behind.reshape(-1, 3)])
    inside = np.all((every >= np.asarray(ws.lo)) & (every <= np.asarray(ws.hi)), axis=1)
    return cell_centroids(every[inside], ws.lo, ws.hi, cfg.voxel_pitch, 1)


def depth_to_points(
    depth: np.ndarray,
    K: np.ndarray,
    base_T_camera: np.ndarray,
    cfg: PerceptionConfig,
    keep: np.ndarray | None = None,
) -> np.ndarray:
    """Back-project valid pixels of depth (H, W) into the base frame, cropped to the
    workspace: (N, 3) float64, in image raster order."""
    depth = np.ascontiguousarray(depth, dtype=np.float32)
    if keep is None:
        keep = np.ones(depth.shape, dtype=np.bool_)
    return _backproject(
        depth,
        np.ascontiguousarray(keep, dtype=np.bool_),
        np.asarray(K, np.float64),
        np.asarray(base_T_camera, np.float64),
        cfg.max_depth,
        np.asarray(cfg.workspace.lo, np.float64),
        np.asarray(cfg.workspace.hi, np.float64),
    )


def cell_centroids(points: np.ndarray, lo, hi, pitch: float, min_count: int) -> np.ndarray:
    """Centroid (M, 3) of the points in each occupied cell of a regular grid over [lo, hi],
    keeping cells with at least min_count points; cells in first-occurrence order."""
    lo = np.asarray(lo, np.float64)
    dims = np.maximum(np.ceil((np.asarray(hi, np.float64) - lo) / pitch).astype(np.int64), 1)
    return _cell_centroids(np.ascontiguousarray(points, np.float64), lo, pitch, dims, min_count)


def sample_points(points: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """Exactly n points (n, 3): farthest-point sampling from a random seed point; if fewer
    than n are available, all of them plus random repeats."""
    m = points.shape[0]
    if m <= n:
        extra = rng.integers(0, m, size=n - m)
        return np.concatenate([points, points[extra]])
    start = int(rng.integers(0, m))
    return points[farthest_point_indices(points, n, start)]


FPS_CELL = 0.05  # m: the spatial index of farthest_point_indices


@kernel
def farthest_point_indices(points: np.ndarray, n: int, start: int) -> np.ndarray:
    """Indices (n,) of a farthest-point sample of points (M, 3), starting at `start`; ties
    go to the lowest index. Exact, but fast: the distances to the sample only shrink for
    points nearer the new pick than the current largest distance R, so only the grid cells
    within R of it are visited, and a segment tree over the occupied cells keeps the
    farthest point (R falls to the point spacing within a few hundred picks)."""
    m = points.shape[0]
    h = FPS_CELL
    lo = np.empty(3)
    dims = np.empty(3, np.int64)
    for a in range(3):
        lo[a] = points[:, a].min()
        dims[a] = int((points[:, a].max() - lo[a]) / h) + 1
    cell_of = np.empty(m, np.int64)
    counts = np.zeros(dims[0] * dims[1] * dims[2] + 1, np.int64)
    for i in range(m):
        ix = int((points[i, 0] - lo[0]) / h)
        iy = int((points[i, 1] - lo[1]) / h)
        iz = int((points[i, 2] - lo[2]) / h)
        cell_of[i] = (ix * dims[1] + iy) * dims[2] + iz
        counts[cell_of[i] + 1] += 1
    cell_start = np.cumsum(counts)
    fill = cell_start[:-1].copy()
    order = np.empty(m, np.int64)  # point indices by cell, ascending within a cell
    for i in range(m):
        order[fill[cell_of[i]]] = i
        fill[cell_of[i]] += 1
    # occupied cells and the segment tree over them (value, point index; ties: lower index)
    n_cells = dims[0] * dims[1] * dims[2]
    slot_of = np.full(n_cells, -1, np.int64)
    occupied = 0
    for c in range(n_cells):
        if cell_start[c + 1] > cell_start[c]:
            slot_of[c] = occupied
            occupied += 1
    size = 1
    while size < occupied:
        size *= 2
    tree_val = np.full(2 * size, -1.0)
    tree_idx = np.full(2 * size, m, np.int64)
    best = np.full(m, np.inf)
    chosen = np.empty(n, np.int64)
    current, reach2 = start, np.inf
    for k in range(n):
        chosen[k] = current
        cx, cy, cz = points[current, 0], points[current, 1], points[current, 2]
        if reach2 == np.inf:
            lo0 = lo1 = lo2 = 0
            hi0, hi1, hi2 = dims[0] - 1, dims[1] - 1, dims[2] - 1
        else:
            r = math.sqrt(reach2)
            lo0 = max(int(math.floor((cx - r - lo[0]) / h)), 0)
            lo1 = max(int(math.floor((cy - r - lo[1]) / h)), 0)
            lo2 = max(int(math.floor((cz - r - lo[2]) / h)), 0)
            hi0 = min(int(math.floor((cx + r - lo[0]) / h)), dims[0] - 1)
            hi1 = min(int(math.floor((cy + r - lo[1]) / h)), dims[1] - 1)
            hi2 = min(int(math.floor((cz + r - lo[2]) / h)), dims[2] - 1)
        for ix in range(lo0, hi0 + 1):
            for iy in range(lo1, hi1 + 1):
                for iz in range(lo2, hi2 + 1):
                    c = (ix * dims[1] + iy) * dims[2] + iz
                    if slot_of[c] < 0:
                        continue
                    cell_val, cell_idx = -1.0, m
                    for slot in range(cell_start[c], cell_start[c + 1]):
                        i = order[slot]
                        dx, dy, dz = points[i, 0] - cx, points[i, 1] - cy, points[i, 2] - cz
                        d = dx * dx + dy * dy + dz * dz
                        if d < best[i]:
                            best[i] = d
                        if best[i] > cell_val:  # ascending i: ties keep the lower index
                            cell_val, cell_idx = best[i], i
                    node = size + slot_of[c]
                    tree_val[node], tree_idx[node] = cell_val, cell_idx
                    node //= 2
                    while node >= 1:
                        a, b = 2 * node, 2 * node + 1
                        if tree_val[a] > tree_val[b] or (
                            tree_val[a] == tree_val[b] and tree_idx[a] < tree_idx[b]
                        ):
                            tree_val[node], tree_idx[node] = tree_val[a], tree_idx[a]
                        else:
                            tree_val[node], tree_idx[node] = tree_val[b], tree_idx[b]
                        node //= 2
        current, reach2 = tree_idx[1], tree_val[1]
    return chosen


@kernel
def _backproject(depth, keep, K, T, max_depth, lo, hi):
    h, w = depth.shape
    out = np.empty((h * w, 3))
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    n = 0
    for v in range(h):
        for u in range(w):
            z = depth[v, u]
            if not keep[v, u] or not (z > 0.0) or z >= max_depth:
                continue  # `not (z > 0)` also rejects NaN
            xc = (u - cx) / fx * z
            yc = (v - cy) / fy * z
            px = T[0, 0] * xc + T[0, 1] * yc + T[0, 2] * z + T[0, 3]
            py = T[1, 0] * xc + T[1, 1] * yc + T[1, 2] * z + T[1, 3]
            pz = T[2, 0] * xc + T[2, 1] * yc + T[2, 2] * z + T[2, 3]
            if lo[0] <= px <= hi[0] and lo[1] <= py <= hi[1] and lo[2] <= pz <= hi[2]:
                out[n, 0], out[n, 1], out[n, 2] = px, py, pz
                n += 1
    return out[:n].copy()


@kernel
def _cell_centroids(points, lo, pitch, dims, min_count):
    slot = np.full(dims[0] * dims[1] * dims[2], -1, np.int64)
    sums = np.zeros((points.shape[0], 3))
    counts = np.zeros(points.shape[0], np.int64)
    used = 0
    for i in range(points.shape[0]):
        ix = min(max(int((points[i, 0] - lo[0]) / pitch), 0), dims[0] - 1)
        iy = min(max(int((points[i, 1] - lo[1]) / pitch), 0), dims[1] - 1)
        iz = min(max(int((points[i, 2] - lo[2]) / pitch), 0), dims[2] - 1)
        cell = (ix * dims[1] + iy) * dims[2] + iz
        s = slot[cell]
        if s < 0:
            s = used
            slot[cell] = s
            used += 1
        sums[s, 0] += points[i, 0]
        sums[s, 1] += points[i, 1]
        sums[s, 2] += points[i, 2]
        counts[s] += 1
    keep = 0
    out = np.empty((used, 3))
    for s in range(used):
        if counts[s] >= min_count:
            for k in range(3):
                out[keep, k] = sums[s, k] / counts[s]
            keep += 1
    return out[:keep].copy()


def dilate_cross(mask: np.ndarray, iterations: int) -> np.ndarray:
    """mask (H, W) bool grown by `iterations` steps of the 4-neighbour cross (pixels within
    L1 distance `iterations`): scipy.ndimage.binary_dilation's default, without scipy's
    import time."""
    out = mask.copy()
    for _ in range(iterations):
        grown = out.copy()
        grown[1:] |= out[:-1]
        grown[:-1] |= out[1:]
        grown[:, 1:] |= out[:, :-1]
        grown[:, :-1] |= out[:, 1:]
        out = grown
    return out


def minimum_filter_square(image: np.ndarray, size: int) -> np.ndarray:
    """The minimum over the size x size window (size odd) round each pixel of image (H, W),
    borders mirrored: scipy.ndimage.minimum_filter(image, size)."""
    half = size // 2
    padded = np.pad(image, half, mode="symmetric")
    h, w = image.shape
    rows = padded[:, half : half + w].copy()
    for k in range(size):
        np.minimum(rows, padded[:, k : k + w], out=rows)
    out = rows[half : half + h].copy()
    for k in range(size):
        np.minimum(out, rows[k : k + h], out=out)
    return out
