"""The uniform grid over sphere centres: every centre within reach lies in the cells named."""

import numpy as np

from cfplan.core.grid import cells_within, grid_of


def test_cells_within_hold_every_centre_within_reach():
    rng = np.random.default_rng(0)
    centres = rng.uniform(-0.5, 0.5, (400, 3))
    start, order, lo, dims = grid_of(centres, 0.07)
    assert start[-1] == len(centres) and sorted(order) == list(range(len(centres)))
    for _ in range(50):
        x, reach = rng.uniform(-0.7, 0.7, 3), rng.uniform(0.01, 0.3)
        l0, l1, l2, h0, h1, h2 = cells_within(x, reach, lo, dims, 0.07)
        found = set()
        for i in range(l0, h0 + 1):
            for j in range(l1, h1 + 1):
                for k in range(l2, h2 + 1):
                    cell = (i * dims[1] + j) * dims[2] + k
                    found.update(order[start[cell] : start[cell + 1]].tolist())
        near = np.flatnonzero(np.linalg.norm(centres - x, axis=1) <= reach)
        assert set(near.tolist()) <= found


def test_an_empty_grid_has_one_empty_cell():
    start, order, _, dims = grid_of(np.zeros((0, 3)), 0.05)
    assert dims.tolist() == [1, 1, 1] and start.tolist() == [0, 0] and len(order) == 0
