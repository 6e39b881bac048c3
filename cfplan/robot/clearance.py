"""The arm's sphere model against obstacles, in numba: clearances to the voxel spheres
(through the grid of cfplan/core/grid.py), the dense check of a joint path, the surface
normals the dampers push along, and the distance to true primitives (the simulator's screen).

Obstacle grids are the tuple VoxelGrid.args() of cfplan/robot/distance.py; arm spheres are
(S, 4) rows of centre and radius in the base frame (robot/kinematics.py).
"""

from __future__ import annotations

import math

import numpy as np

from cfplan.core.geometry import BOX, SPHERE, Primitives, quat_to_matrix
from cfplan.core.grid import cells_within
from cfplan.core.jit import kernel
from cfplan.robot.kinematics import N_BODIES, arm_spheres, body_frames, spheres_in_world

FAR = 0.25  # m: clearances are reported up to this distance (beyond: as FAR)


@kernel
def _cells_within(x, reach, grid):
    """The grid cells (index ranges lo0, lo1, lo2, hi0, hi1, hi2, inclusive) that can hold
    an obstacle centre within `reach` of the point x (3,)."""
    return cells_within(x, reach, grid[4], grid[5], grid[6])


CELL_MARGIN = 1e-6  # m: far above the rounding of a bound against a centre distance


@kernel
def _beyond(x, reach, grid):
    """True when no obstacle sphere's surface can lie within reach of the point x (3,): x is
    in a grid cell whose floor (VoxelGrid.floor: a lower bound on the distance from any point
    of the cell to any sphere's surface) is at least reach. Outside the grid: False."""
    grid_lo, dims, cell_size, floor = grid[4], grid[5], grid[6], grid[8]
    i0 = int(math.floor((x[0] - grid_lo[0]) / cell_size))
    i1 = int(math.floor((x[1] - grid_lo[1]) / cell_size))
    i2 = int(math.floor((x[2] - grid_lo[2]) / cell_size))
    if i0 < 0 or i1 < 0 or i2 < 0 or i0 >= dims[0] or i1 >= dims[1] or i2 >= dims[2]:
        return False
    return floor[(i0 * dims[1] + i1) * dims[2] + i2] >= reach + CELL_MARGIN


@kernel
def cell_floors(cell_box, grid_lo, dims, cell_size):
    """(C,): for each grid cell, the smallest distance from its box to the bounding box of
    any cell's spheres (cell_box (C, 6): lo, hi; empty cells inf), a lower bound on the
    distance from any point of the cell to any sphere's surface (a sphere lies in its box).
    The squared gap along each axis depends on the cell's index along that axis only: it is
    computed once per index and box, and a box whose gap along the first axis alone is no
    smaller than the best so far is passed over (the same minimum, bit for bit)."""
    n = dims[0] * dims[1] * dims[2]
    full = np.flatnonzero(cell_box[:, 0] <= cell_box[:, 3])
    gap0 = _axis_gaps(cell_box, full, grid_lo[0], dims[0], cell_size, 0)
    gap1 = _axis_gaps(cell_box, full, grid_lo[1], dims[1], cell_size, 1)
    gap2 = _axis_gaps(cell_box, full, grid_lo[2], dims[2], cell_size, 2)
    floor = np.full(n, np.inf)
    for c in range(n):
        i0, rest = c // (dims[1] * dims[2]), c % (dims[1] * dims[2])
        i1, i2 = rest // dims[2], rest % dims[2]
        best = np.inf
        for k in range(full.shape[0]):
            g = gap0[i0, k]
            if g >= best:
                continue
            g += gap1[i1, k]
            g += gap2[i2, k]
            best = min(best, g)
        floor[c] = math.sqrt(best)
    return floor


@kernel
def _axis_gaps(cell_box, full, lo, n_cells, cell_size, axis):
    """(n_cells, F): the squared gap along axis between the grid cells with each index and
    the boxes cell_box[full] (F,)."""
    gaps = np.empty((n_cells, full.shape[0]))
    for i in range(n_cells):
        a_lo = lo + i * cell_size
        for k in range(full.shape[0]):
            b = cell_box[full[k]]
            gaps[i, k] = _interval_gap(a_lo, a_lo + cell_size, b[axis], b[axis + 3]) ** 2
    return gaps


@kernel
def _interval_gap(a_lo, a_hi, b_lo, b_hi):
    """The gap between the intervals [a_lo, a_hi] and [b_lo, b_hi] (0 where they overlap)."""
    return max(0.0, max(b_lo - a_hi, a_lo - b_hi))


@kernel
def sphere_clearances(arm, grid, horizon):
    """Per arm sphere (S,): clearance to the nearest obstacle sphere, capped at horizon.
    arm (S, 4)."""
    centres, radii, cell_start, cell_order, grid_lo, dims, cell_size, rmax, _ = grid
    n = arm.shape[0]
    clear = np.full(n, horizon)
    if centres.shape[0] == 0:
        return clear
    for s in range(n):
        x0, x1, x2, r = arm[s, 0], arm[s, 1], arm[s, 2], arm[s, 3]
        lo0, lo1, lo2, hi0, hi1, hi2 = _cells_within(arm[s], horizon + r + rmax, grid)
        best = clear[s]
        if _beyond(arm[s], horizon + r, grid):
            continue
        for ix in range(lo0, hi0 + 1):
            for iy in range(lo1, hi1 + 1):
                for iz in range(lo2, hi2 + 1):
                    cell = (ix * dims[1] + iy) * dims[2] + iz
                    for slot in range(cell_start[cell], cell_start[cell + 1]):
                        j = cell_order[slot]
                        dx, dy, dz = centres[j, 0] - x0, centres[j, 1] - x1, centres[j, 2] - x2
                        d = math.sqrt(dx * dx + dy * dy + dz * dz) - r - radii[j]
                        best = min(best, d)
        clear[s] = best
    return clear


@kernel
def path_check(q_path, grid, step, joint_reach, joint_origins, link7_to_hand, model, fine):
    """Dense check of a joint path (T, 7): each segment is cut so that no sphere moves more
    than `step` (bound: sum_j |dq_j| * reach_j). model and fine are sphere models (body
    (S,), local (S, 3), radius (S,)); fine may be empty. Both cover every link mesh, so a
    body clear under either is clear: where a body of `model` touches, its `fine` spheres
    are consulted and the body's clearance is the larger of the two. Returns the minimum
    clearance, the index of the first waypoint segment with contact (-1: none), the body in
    first contact and the fraction along that segment."""
    body, local, radius = model
    has_fine = fine[0].shape[0] > 0
    min_clear = np.inf
    first_seg, first_body, first_frac = -1, -1, 0.0
    per_body = np.empty(N_BODIES)
    n = q_path.shape[0]
    for k in range(max(n - 1, 1)):
        a = q_path[k]
        b = q_path[k + 1] if n > 1 else a
        bound = 0.0
        for j in range(7):
            bound += abs(b[j] - a[j]) * joint_reach[j]
        pieces = max(1, int(math.ceil(bound / step)))
        start = 0 if k == 0 else 1
        for i in range(start, pieces + 1):
            f = i / pieces
            q = a + f * (b - a)
            F = body_frames(q, joint_origins, link7_to_hand)
            clear = sphere_clearances(spheres_in_world(F, body, local, radius), grid, FAR)
            per_body[:] = np.inf
            for s in range(clear.shape[0]):
                per_body[body[s]] = min(per_body[body[s]], clear[s])
            for bb in range(N_BODIES):
                if per_body[bb] <= 0.0 and has_fine:
                    per_body[bb] = max(per_body[bb], _body_clearance(F, bb, fine, grid))
                if per_body[bb] < min_clear:
                    min_clear = per_body[bb]
                if per_body[bb] <= 0.0 and first_seg < 0:
                    first_seg, first_body, first_frac = k, bb, f
            if n == 1:
                break
    return min_clear, first_seg, first_body, first_frac


TOUCH_HORIZON = 1e-9  # m: a clearance horizon that only tells touching from clear


@kernel
def motion_clear(a, b, grid, step, joint_reach, joint_origins, link7_to_hand, model, fine, unseen):
    """True when the arm moves from a to b (7,) in a straight joint line without touching the
    grid's spheres (path_check's rule and density: states no sphere moves more than `step`
    between; where a body of `model` touches, `fine` decides) and without a centre of
    `model`'s spheres deeper than the tolerance in unseen space. unseen: (depth (X, Y, Z),
    lo (3,), pitch, tolerance) of a perception.visibility.VisibilityMap; an empty depth
    array or an infinite tolerance: no unseen check. Stops at the first state that fails,
    checking from b back towards a (a: a state already known valid)."""
    body, local, radius = model
    depth, lo, pitch, tolerance = unseen
    check_unseen = depth.size > 0 and tolerance < np.inf
    nx, ny, nz = depth.shape
    has_fine = fine[0].shape[0] > 0
    bound = 0.0
    for j in range(7):
        bound += abs(b[j] - a[j]) * joint_reach[j]
    pieces = max(1, int(math.ceil(bound / step)))
    per_body = np.empty(N_BODIES)
    for i in range(pieces, 0, -1):
        q = a + (i / pieces) * (b - a)
        F = body_frames(q, joint_origins, link7_to_hand)
        arm = spheres_in_world(F, body, local, radius)
        if check_unseen:
            for s in range(arm.shape[0]):
                ix = int(math.floor((arm[s, 0] - lo[0]) / pitch))
                iy = int(math.floor((arm[s, 1] - lo[1]) / pitch))
                iz = int(math.floor((arm[s, 2] - lo[2]) / pitch))
                inside = 0 <= ix < nx and 0 <= iy < ny and 0 <= iz < nz
                if inside and depth[ix, iy, iz] > tolerance:
                    return False
        clear = sphere_clearances(arm, grid, TOUCH_HORIZON)
        per_body[:] = np.inf
        for s in range(clear.shape[0]):
            per_body[body[s]] = min(per_body[body[s]], clear[s])
        for bb in range(N_BODIES):
            # where the coarse model touches, the fine one decides (path_check's rule)
            if per_body[bb] <= 0.0 and (not has_fine or _body_clearance(F, bb, fine, grid) <= 0.0):
                return False
    return True


@kernel
def _body_clearance(F, which, model, grid):
    """The clearance of body `which` under the sphere model (body, local, radius)."""
    body, local, radius = model
    rows = np.flatnonzero(body == which)
    if rows.shape[0] == 0:
        return -np.inf
    arm = spheres_in_world(F, body[rows], local[rows], radius[rows])
    return sphere_clearances(arm, grid, FAR).min()


@kernel
def surface_normals(arm, grid, horizon, tau):
    """Per arm sphere (S,): clearance to the nearest obstacle sphere (capped at horizon) and
    the unit normal (S, 3) of the obstacle surface there: the mean of the directions from
    the obstacle spheres within horizon to the arm sphere, weighted exp(-(d - d_min) / tau).
    A wall of voxel spheres then pushes along its normal, not towards the one bump nearest,
    so an arm sliding along it does not run into the next bump."""
    centres, radii, cell_start, cell_order, grid_lo, dims, cell_size, rmax, _ = grid
    n = arm.shape[0]
    clear = np.full(n, horizon)
    normals = np.zeros((n, 3))
    if centres.shape[0] == 0:
        return clear, normals
    for s in range(n):
        x0, x1, x2, r = arm[s, 0], arm[s, 1], arm[s, 2], arm[s, 3]
        lo0, lo1, lo2, hi0, hi1, hi2 = _cells_within(arm[s], horizon + r + rmax, grid)
        # One pass: the weights are kept relative to the smallest distance seen so far.
        best = horizon
        m0 = m1 = m2 = 0.0
        if _beyond(arm[s], horizon + r, grid):
            continue
        for ix in range(lo0, hi0 + 1):
            for iy in range(lo1, hi1 + 1):
                for iz in range(lo2, hi2 + 1):
                    cell = (ix * dims[1] + iy) * dims[2] + iz
                    for slot in range(cell_start[cell], cell_start[cell + 1]):
                        j = cell_order[slot]
                        dx, dy, dz = x0 - centres[j, 0], x1 - centres[j, 1], x2 - centres[j, 2]
                        dc = math.sqrt(dx * dx + dy * dy + dz * dz)
                        d = dc - r - radii[j]
                        if d >= horizon:
                            continue
                        if d < best:
                            shrink = math.exp(-(best - d) / tau)
                            m0, m1, m2 = m0 * shrink, m1 * shrink, m2 * shrink
                            best = d
                        w = math.exp(-(d - best) / tau) / max(dc, 1e-9)
                        m0 += w * dx
                        m1 += w * dy
                        m2 += w * dz
        clear[s] = best
        norm = math.sqrt(m0 * m0 + m1 * m1 + m2 * m2)
        if norm > 0.0:
            normals[s, 0], normals[s, 1], normals[s, 2] = m0 / norm, m1 / norm, m2 / norm
    return clear, normals


# A simulator's contact test on the link meshes need only run where the arm's sphere model
# comes this close to a true primitive: the spheres cover every mesh. Along rollouts on 40
# mixed test scenes the spheres' distance never exceeded the meshes' (0.18 mm below at the
# closest) and every PyBullet contact had the spheres 4 mm or more inside
# (tests/sim/test_rollout.py holds the rule on random poses round a slab).
CONTACT_SCREEN = 0.01  # m


def primitive_args(prims: Primitives) -> tuple:
    """Primitives as arm_primitive_clearance takes them: kind (P,), centre (P, 3), rotation
    (P, 3, 3) of each primitive's frame in the base frame, size (P, 3)."""
    return (
        np.ascontiguousarray(prims.kind, np.int64),
        np.ascontiguousarray(prims.position, float),
        np.ascontiguousarray(quat_to_matrix(prims.quaternion).reshape(-1, 3, 3)),
        np.ascontiguousarray(prims.size, float),
    )


def primitive_clearance(q: np.ndarray, primitives: tuple) -> float:
    """The arm's sphere model at q (7,) to primitives (primitive_args), surface to surface."""
    return float(arm_primitive_clearance(arm_spheres(q), primitives))


@kernel
def _primitive_distance(p, kind, centre, rot, size):
    """Signed distance from p (3,) to one primitive's surface (< 0 inside); rot (3, 3)
    turns the primitive's frame into the base frame."""
    d0, d1, d2 = p[0] - centre[0], p[1] - centre[1], p[2] - centre[2]
    x = rot[0, 0] * d0 + rot[1, 0] * d1 + rot[2, 0] * d2
    y = rot[0, 1] * d0 + rot[1, 1] * d1 + rot[2, 1] * d2
    z = rot[0, 2] * d0 + rot[1, 2] * d1 + rot[2, 2] * d2
    if kind == SPHERE:
        return math.sqrt(x * x + y * y + z * z) - size[0]
    if kind == BOX:
        qx, qy, qz = abs(x) - size[0], abs(y) - size[1], abs(z) - size[2]
        ox, oy, oz = max(qx, 0.0), max(qy, 0.0), max(qz, 0.0)
        return math.sqrt(ox * ox + oy * oy + oz * oz) + min(max(qx, max(qy, qz)), 0.0)
    radial = math.sqrt(x * x + y * y) - size[0]
    axial = abs(z) - size[1]
    o0, o1 = max(radial, 0.0), max(axial, 0.0)
    return math.sqrt(o0 * o0 + o1 * o1) + min(max(radial, axial), 0.0)


@kernel
def arm_primitive_clearance(arm, primitives):
    """The smallest distance from the arm spheres (S, 4) to primitives (kind (P,), centre
    (P, 3), rotation (P, 3, 3), size (P, 3)), surface to surface (inf: no primitives)."""
    kinds, centres, rots, sizes = primitives
    best = np.inf
    for s in range(arm.shape[0]):
        for k in range(kinds.shape[0]):
            d = _primitive_distance(arm[s], kinds[k], centres[k], rots[k], sizes[k]) - arm[s, 3]
            best = min(best, d)
    return best
