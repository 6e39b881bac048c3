"""Obstacle spheres for the planner: a spatial grid for culling and per-sphere neighbours.

Obstacles are spheres (centre, radius): the voxel spheres of perception, or a few large
spheres in hand-built tests. Spheres closer than one agent diameter (surface to surface) are
one obstacle for the agent (it cannot pass between them); the obstacle heuristic looks for
the nearest sphere of a *different* such cluster.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cfplan.core.grid import cells_within, grid_of
from cfplan.core.jit import kernel


@dataclass(frozen=True)
class ObstacleSet:
    """centres (N, 3), radii (N,), topology (N, 6): the vector from each sphere to the nearest
    sphere of another cluster (zeros when there is none) and its cluster's centroid;
    grid: cell_start (C+1,), cell_order (N,), grid_lo (3,), dims (3,) int, cell_size (float)."""

    centres: np.ndarray
    radii: np.ndarray
    topology: np.ndarray
    cell_start: np.ndarray
    cell_order: np.ndarray
    grid_lo: np.ndarray
    dims: np.ndarray
    cell_size: float

    def __len__(self) -> int:
        return int(self.centres.shape[0])

    def kernel_args(self) -> tuple:
        """The arrays as one tuple, the form the field kernels take them in."""
        return (
            self.centres,
            self.radii,
            self.topology,
            self.cell_start,
            self.cell_order,
            self.grid_lo,
            self.dims,
            self.cell_size,
        )

    @property
    def max_radius(self) -> float:
        return float(self.radii.max()) if len(self) else 0.0


def build_obstacles(spheres: np.ndarray, agent_radius: float, cell_size: float) -> ObstacleSet:
    """ObstacleSet from spheres (N, 4) = centre xyz, radius. cell_size: the grid pitch (m)."""
    spheres = np.asarray(spheres, float).reshape(-1, 4)
    centres = np.ascontiguousarray(spheres[:, :3])
    radii = np.ascontiguousarray(spheres[:, 3])
    topology = sphere_topology(centres, radii, agent_radius)
    start, order, lo, dims = grid_of(centres, cell_size)
    return ObstacleSet(centres, radii, topology, start, order, lo, dims, float(cell_size))


# The topology of the last few sphere sets: every rollout of a labelling search and every
# verified candidate plans on the same voxels, and clustering them is most of a planner's
# set-up (17 ms for a test scene's 2,068 voxels beside two labelling workers, against 0.1 ms
# for the grid).
_TOPOLOGY_CACHE: dict[bytes, np.ndarray] = {}
_TOPOLOGY_CACHE_SIZE = 4


def sphere_topology(centres: np.ndarray, radii: np.ndarray, agent_radius: float) -> np.ndarray:
    """(N, 6): per sphere, the vector to the nearest sphere of another cluster and its own
    cluster's centroid (ObstacleSet.topology), clusters with gaps below one agent diameter.
    A fresh copy each call (remembered for the last few sets of centres, radii, radius)."""
    key = centres.tobytes() + radii.tobytes() + np.float64(agent_radius).tobytes()
    if key not in _TOPOLOGY_CACHE:
        labels = cluster_labels(centres, radii, 2.0 * agent_radius)
        topology = np.hstack(
            [neighbour_vectors(centres, labels), cluster_centroids(centres, labels)]
        )
        if len(_TOPOLOGY_CACHE) >= _TOPOLOGY_CACHE_SIZE:
            del _TOPOLOGY_CACHE[next(iter(_TOPOLOGY_CACHE))]  # the oldest
        _TOPOLOGY_CACHE[key] = topology
    return _TOPOLOGY_CACHE[key].copy()




def cluster_labels(centres: np.ndarray, radii: np.ndarray, gap: float) -> np.ndarray:
    """Cluster id (N,) per sphere: spheres whose surfaces are closer than `gap` share one.
    Ids count from 0 in the order of each cluster's first sphere."""
    if len(centres) == 0:
        return np.zeros(0, np.int64)
    reach = 2.0 * float(radii.max()) + gap  # the farthest two centres can be and touch
    start, order, lo, dims = grid_of(centres, reach)
    return _connected(centres, radii, gap, reach, start, order, lo, dims)


@kernel
def _root(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]  # path halving
        i = parent[i]
    return i


@kernel
def _connected(centres, radii, gap, reach, cell_start, cell_order, grid_lo, dims):
    """Union-find over the pairs closer than gap (surface to surface), found in the grid."""
    n = centres.shape[0]
    parent = np.arange(n)
    for i in range(n):
        lo0, lo1, lo2, hi0, hi1, hi2 = cells_within(centres[i], reach, grid_lo, dims, reach)
        for ix in range(lo0, hi0 + 1):
            for iy in range(lo1, hi1 + 1):
                for iz in range(lo2, hi2 + 1):
                    cell = (ix * dims[1] + iy) * dims[2] + iz
                    for k in range(cell_start[cell], cell_start[cell + 1]):
                        j = cell_order[k]
                        if j <= i:
                            continue
                        dx = centres[i, 0] - centres[j, 0]
                        dy = centres[i, 1] - centres[j, 1]
                        dz = centres[i, 2] - centres[j, 2]
                        if math.sqrt(dx * dx + dy * dy + dz * dz) - radii[i] - radii[j] < gap:
                            a, b = _root(parent, i), _root(parent, j)
                            if a != b:
                                parent[max(a, b)] = min(a, b)
    labels = np.empty(n, np.int64)
    ids = np.full(n, -1)
    count = 0
    for i in range(n):
        r = _root(parent, i)
        if ids[r] < 0:
            ids[r] = count
            count += 1
        labels[i] = ids[r]
    return labels


def cluster_centroids(centres: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """(N, 3): the centroid of each sphere's cluster."""
    if len(centres) == 0:
        return np.zeros((0, 3))
    counts = np.bincount(labels)
    sums = np.stack([np.bincount(labels, weights=centres[:, a]) for a in range(3)], axis=1)
    return (sums / counts[:, None])[labels]


def neighbour_vectors(centres: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """(N, 3): from each sphere centre to the nearest centre of another cluster (0 if none);
    of equally near centres, the one listed first. labels: ids 0..C-1 as cluster_labels."""
    if len(centres) == 0:
        return np.zeros((0, 3))
    return _nearest_of_other_clusters(np.ascontiguousarray(centres, np.float64), labels)


@kernel
def _nearest_of_other_clusters(centres, labels):
    """A cluster's spheres are scanned only where its bounding box is nearer than the best
    so far; starting from the cluster that held the previous sphere's answer (neighbouring
    spheres mostly share it) prunes most of them."""
    n = centres.shape[0]
    n_clusters = labels.max() + 1
    box_lo = np.full((n_clusters, 3), np.inf)
    box_hi = np.full((n_clusters, 3), -np.inf)
    first = np.zeros(n_clusters + 1, np.int64)
    for i in range(n):
        first[labels[i] + 1] += 1
        for a in range(3):
            box_lo[labels[i], a] = min(box_lo[labels[i], a], centres[i, a])
            box_hi[labels[i], a] = max(box_hi[labels[i], a], centres[i, a])
    first = np.cumsum(first)
    members = np.empty(n, np.int64)
    fill = first[:-1].copy()
    for i in range(n):  # members of each cluster in index order
        members[fill[labels[i]]] = i
        fill[labels[i]] += 1
    out = np.zeros((n, 3))
    hint = 0
    for i in range(n):
        best, best_j = np.inf, -1
        for step in range(n_clusters + 1):
            c = hint if step == 0 else step - 1
            if c == labels[i] or (step > 0 and c == hint):
                continue
            gap2 = 0.0
            for a in range(3):
                d = max(box_lo[c, a] - centres[i, a], 0.0, centres[i, a] - box_hi[c, a])
                gap2 += d * d
            if gap2 > best:
                continue
            for k in range(first[c], first[c + 1]):
                j = members[k]
                dx = centres[j, 0] - centres[i, 0]
                dy = centres[j, 1] - centres[i, 1]
                dz = centres[j, 2] - centres[i, 2]
                d2 = dx * dx + dy * dy + dz * dz
                if d2 < best or (d2 == best and j < best_j):
                    best, best_j = d2, j
        if best_j >= 0:
            hint = labels[best_j]
            for a in range(3):
                out[i, a] = centres[best_j, a] - centres[i, a]
    return out
