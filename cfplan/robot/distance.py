"""Signed distance from the arm's sphere model to obstacle spheres (voxels), with a uniform
grid for culling, and the dense check of a joint path.

Conventions: metres, base frame; a clearance is surface to surface (negative: overlap).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cfplan.core.grid import grid_of
from cfplan.robot import kinematics as kin
from cfplan.robot.clearance import FAR, cell_floors, motion_clear, path_check, sphere_clearances

CHECK_STEP = 0.01  # m: no sphere moves farther than this between two checks of a path


@dataclass(frozen=True)
class VoxelGrid:
    """Obstacle spheres centres (N, 3), radii (N,) in a uniform grid of pitch cell_size."""

    centres: np.ndarray
    radii: np.ndarray
    cell_start: np.ndarray
    cell_order: np.ndarray
    grid_lo: np.ndarray
    dims: np.ndarray
    cell_size: float
    max_radius: float
    # (C,): a lower bound on the distance from any point of each cell to any sphere's
    # surface (kinematics.cell_floors): a query from a cell whose floor is beyond its reach
    # is answered without visiting a sphere.
    floor: np.ndarray

    @staticmethod
    def build(spheres: np.ndarray, cell_size: float = 0.1) -> VoxelGrid:
        spheres = np.asarray(spheres, float).reshape(-1, 4)
        centres = np.ascontiguousarray(spheres[:, :3])
        radii = np.ascontiguousarray(spheres[:, 3])
        start, order, lo, dims = grid_of(centres, cell_size)
        rmax = float(radii.max()) if len(radii) else 0.0
        box = cell_boxes(centres, radii, start, order)
        floor = cell_floors(box, lo, dims, float(cell_size))
        return VoxelGrid(centres, radii, start, order, lo, dims, float(cell_size), rmax, floor)

    def args(self) -> tuple:
        return (
            self.centres,
            self.radii,
            self.cell_start,
            self.cell_order,
            self.grid_lo,
            self.dims,
            self.cell_size,
            self.max_radius,
            self.floor,
        )


def cell_boxes(
    centres: np.ndarray, radii: np.ndarray, cell_start: np.ndarray, cell_order: np.ndarray
) -> np.ndarray:
    """(C, 6): the bounding box (lo, hi) of the spheres in each grid cell; lo = inf and
    hi = -inf for an empty cell."""
    n_cells = len(cell_start) - 1
    lo = np.full((n_cells, 3), np.inf)
    hi = np.full((n_cells, 3), -np.inf)
    cell_of_slot = np.repeat(np.arange(n_cells), np.diff(cell_start))
    pick = np.asarray(cell_order, np.int64)
    np.minimum.at(lo, cell_of_slot, centres[pick] - radii[pick, None])
    np.maximum.at(hi, cell_of_slot, centres[pick] + radii[pick, None])
    return np.ascontiguousarray(np.hstack([lo, hi]))


def joint_reach() -> np.ndarray:
    """(7,) an upper bound on how far any arm sphere's centre lies from joint j's axis, at any
    configuration (triangle inequality over the link offsets beyond joint j): a joint step
    dq_j moves no sphere (of either model) more than reach_j * |dq_j|."""
    offsets = [np.linalg.norm(kin.JOINT_ORIGINS[i, :3, 3]) for i in range(7)]
    offsets.append(np.linalg.norm(kin.LINK7_TO_HAND[:3, 3]))
    local = max(np.linalg.norm(m[1], axis=1).max() for m in (kin.COARSE_MODEL, kin.FINE_MODEL))
    return np.array([sum(offsets[j + 1 :]) + local for j in range(7)])


JOINT_REACH = joint_reach()


@dataclass(frozen=True)
class PathCheck:
    """The arm along a joint path against obstacle spheres."""

    clearance_min: float  # m, over every check (negative: overlap)
    contact: bool
    first_contact_step: int  # index of the path waypoint the first contact follows; -1: none
    first_contact_fraction: float  # of the way from that waypoint to the next
    first_contact_body: str  # e.g. 'panda_link4'; '' without contact


def check_path(
    q_path: np.ndarray, grid: VoxelGrid, step: float = CHECK_STEP, fine: bool = True
) -> PathCheck:
    """Check every waypoint of q_path (T, 7) and between them, densely enough that no arm
    sphere moves more than `step` between two checks. A body touches only if both sphere
    models call it touching (fine=False: the planner's coarse model alone); both cover the
    link meshes, so either one's clear is the mesh's clear."""
    from cfplan.robot.sphere_table import BODIES

    q_path = np.ascontiguousarray(np.asarray(q_path, float).reshape(-1, 7))
    clear, seg, body, frac = path_check(
        q_path,
        grid.args(),
        step,
        JOINT_REACH,
        kin.JOINT_ORIGINS,
        kin.LINK7_TO_HAND,
        kin.COARSE_MODEL,
        kin.FINE_MODEL if fine else kin.NO_MODEL,
    )
    return PathCheck(
        float(clear), seg >= 0, int(seg), float(frac), BODIES[body] if seg >= 0 else ""
    )


NO_UNSEEN = (np.zeros((0, 0, 0), np.float32), np.zeros(3), 1.0, np.inf)


def motion_checker(grid: VoxelGrid, visibility=None, unseen_tolerance: float = np.inf):
    """clear(a, b) -> bool for joint poses a, b (7,): the straight joint motion between them
    touches no sphere of `grid` (check_path's rule and density) and, with a
    perception.visibility.VisibilityMap, takes no sphere centre deeper than unseen_tolerance
    into unseen space; one compiled call per motion (a sampler's edge)."""
    args = grid.args()
    unseen = NO_UNSEEN
    if visibility is not None:
        depth = np.ascontiguousarray(visibility.depth, np.float32)
        lo = np.asarray(visibility.lo, np.float64)
        unseen = (depth, lo, float(visibility.pitch), float(unseen_tolerance))

    def clear(a: np.ndarray, b: np.ndarray) -> bool:
        return motion_clear(
            a,
            b,
            args,
            CHECK_STEP,
            JOINT_REACH,
            kin.JOINT_ORIGINS,
            kin.LINK7_TO_HAND,
            kin.COARSE_MODEL,
            kin.FINE_MODEL,
            unseen,
        )

    return clear


def arm_clearance(q: np.ndarray, grid: VoxelGrid, horizon: float = FAR) -> float:
    """The arm's clearance (m) to the obstacle spheres at q (7,), capped at horizon."""
    clear = sphere_clearances(kin.arm_spheres(q), grid.args(), horizon)
    return float(clear.min())


@dataclass(frozen=True)
class UnseenExposure:
    """How far a joint path takes the arm into space the camera did not see."""

    depth_max: float  # m: the deepest an arm sphere's centre lies inside unseen space
    time: float  # s: how long some sphere centre lies deeper than the tolerance
    t_at_max: float  # s: when the deepest point is reached
    body_at_max: str  # the link whose sphere goes deepest ('' if none enters)

    def exceeds(self, tolerance: float) -> bool:
        return self.depth_max > tolerance


def unseen_exposure(
    q_path: np.ndarray, t: np.ndarray, visibility, tolerance: float
) -> UnseenExposure:
    """The arm's sphere model at every waypoint of q_path (T, 7), times t (T,), against a
    perception.visibility.VisibilityMap: the depth of each sphere centre inside unseen space."""
    from cfplan.robot.sphere_table import BODIES

    q_path = np.asarray(q_path, float).reshape(-1, 7)
    n = kin.N_SPHERES
    centres = np.empty((len(q_path) * n, 3))
    for k, q in enumerate(q_path):
        centres[k * n : (k + 1) * n] = kin.arm_spheres(q)[:, :3]
    depth = visibility.unseen_depth_at(centres).reshape(len(q_path), n)
    per_step = depth.max(axis=1)
    k, s = np.unravel_index(int(np.argmax(depth)), depth.shape)
    dt = np.diff(np.asarray(t, float), append=float(t[-1])) if len(t) else np.zeros(0)
    deepest = float(depth[k, s])
    return UnseenExposure(
        deepest,
        float(dt[per_step > tolerance].sum()),
        float(t[k]) if len(t) else 0.0,
        BODIES[int(kin.SPHERE_BODY[s])] if deepest > 0 else "",
    )
