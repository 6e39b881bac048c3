"""A uniform grid over sphere centres, the spatial index of every obstacle query.

The planner's culling (planner/obstacles) and the arm's clearance checks (robot/clearance)
both look obstacle spheres up in it: cell_start (C+1,) and cell_order (N,) list the spheres
of each cell, lo (3,) is the grid's corner and dims (3,) its size in cells. Pure numpy/numba.
"""

from __future__ import annotations

import math

import numpy as np

from cfplan.core.jit import kernel


def grid_of(centres: np.ndarray, cell_size: float):
    """The uniform culling grid of centres (N, 3): cell_start (C+1,), cell_order (N,), the
    grid's corner lo (3,) and its size in cells dims (3,)."""
    lo = centres.min(axis=0) - 1e-6 if len(centres) else np.zeros(3)
    hi = centres.max(axis=0) + 1e-6 if len(centres) else np.zeros(3)
    dims = np.maximum(np.ceil((hi - lo) / cell_size).astype(np.int64), 1)
    start, order = build_grid(centres, lo, cell_size, dims)
    return start, order, lo, dims


@kernel
def build_grid(centres, lo, h, dims):
    n = centres.shape[0]
    n_cells = dims[0] * dims[1] * dims[2]
    cell = np.empty(n, np.int64)
    counts = np.zeros(n_cells + 1, np.int64)
    for i in range(n):
        ix = min(int((centres[i, 0] - lo[0]) / h), dims[0] - 1)
        iy = min(int((centres[i, 1] - lo[1]) / h), dims[1] - 1)
        iz = min(int((centres[i, 2] - lo[2]) / h), dims[2] - 1)
        cell[i] = (ix * dims[1] + iy) * dims[2] + iz
        counts[cell[i] + 1] += 1
    start = np.cumsum(counts)
    fill = start[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        order[fill[cell[i]]] = i
        fill[cell[i]] += 1
    return start, order


@kernel(inline="always")
def cells_within(x, reach, grid_lo, dims, cell_size):
    """The grid cells (index ranges lo0, lo1, lo2, hi0, hi1, hi2, inclusive) that can hold
    a sphere centre within `reach` of the point x (3,), for a grid from grid_of."""
    lo0 = max(int(math.floor((x[0] - reach - grid_lo[0]) / cell_size)), 0)
    lo1 = max(int(math.floor((x[1] - reach - grid_lo[1]) / cell_size)), 0)
    lo2 = max(int(math.floor((x[2] - reach - grid_lo[2]) / cell_size)), 0)
    hi0 = min(int(math.floor((x[0] + reach - grid_lo[0]) / cell_size)), dims[0] - 1)
    hi1 = min(int(math.floor((x[1] + reach - grid_lo[1]) / cell_size)), dims[1] - 1)
    hi2 = min(int(math.floor((x[2] + reach - grid_lo[2]) / cell_size)), dims[2] - 1)
    return lo0, lo1, lo2, hi0, hi1, hi2
