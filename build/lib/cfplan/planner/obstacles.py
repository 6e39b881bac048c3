"""Obstacle spheres for the planner: a spatial grid for culling and per-sphere neighbours.

Obstacles are spheres (centre, radius): the voxel spheres of perception, or a few large
spheres in hand-built tests. Spheres closer than one agent diameter (surface to surface) are
one obstacle for the agent (it cannot pass between them); the obstacle heuristic looks for
the nearest sphere of a *different* such cluster.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from cfplan.core.grid import grid_of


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
    """Cluster id (N,) per sphere: spheres whose surfaces are closer than `gap` share one."""
    n = len(centres)
    if n == 0:
        return np.zeros(0, np.int64)
    tree = cKDTree(centres)
    pairs = tree.query_pairs(2.0 * float(radii.max()) + gap, output_type="ndarray")
    if len(pairs):
        surface = np.linalg.norm(centres[pairs[:, 0]] - centres[pairs[:, 1]], axis=1)
        surface -= radii[pairs[:, 0]] + radii[pairs[:, 1]]
        pairs = pairs[surface < gap]
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def cluster_centroids(centres: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """(N, 3): the centroid of each sphere's cluster."""
    if len(centres) == 0:
        return np.zeros((0, 3))
    counts = np.bincount(labels)
    sums = np.stack([np.bincount(labels, weights=centres[:, a]) for a in range(3)], axis=1)
    return (sums / counts[:, None])[labels]


def neighbour_vectors(centres: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """(N, 3): from each sphere centre to the nearest centre of another cluster (0 if none)."""
    out = np.zeros_like(centres)
    for lab in np.unique(labels):
        inside, outside = labels == lab, labels != lab
        if not outside.any():
            continue
        others = centres[outside]
        _, idx = cKDTree(others).query(centres[inside])
        out[inside] = others[idx] - centres[inside]
    return out




