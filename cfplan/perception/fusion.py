"""A map that lives: depth frames fused one after the other into occupied, free and unseen
cells, so that what moved away is cleared, what appears is added, and space the arm hid
becomes seen once the arm has moved out of the way.

Each frame is cast as one image is (perception.visibility: rays through every stride-th
pixel mark the cells they pass free; the arm's pixels end their rays at the arm; cells
inside the arm's spheres at the frame's pose are free), and every pixel's return adds to
the cell it ends in. A cell's belief is a clamped log-odds (as OctoMap keeps it): a
frame with at least `min_hits` returns in a cell adds `hit`, a frame whose rays pass
through it adds `miss`, and the cell is occupied while its belief is above 0. With the
defaults an obstacle is in the map from the first frame that sees it and gone after the
fourth frame that sees through where it was (0.4 s at 10 Hz); a cell no frame has seen
stays unseen. Obstacles for the planner: voxel spheres at the centroid of the returns of
each occupied cell's latest frame. Pure numpy/numba; no I/O.
"""

from __future__ import annotations

import math

import numpy as np

from cfplan.core.jit import kernel
from cfplan.perception.visibility import (
    CARRIED_FREE,
    FREE,
    OCCUPIED,
    UNSEEN,
    VisibilityMap,
    _cast,
    _distance_to_seen,
    _free_spheres,
)

HIT, MISS, BELIEF_MIN, BELIEF_MAX = 0.85, -0.4, -2.0, 1.5
# a cell whose belief a ray of its own has brought this low since it last held returns
# (seen through in several frames more than it held returns) holds a mover when it turns
# occupied; a surface's edge cell that a grazing ray cleared for a frame or two and returns
# filled again does not (it grew a box's corner by the margin for a second and made the
# replanning baseline re-plan 12 times)
MOVER_FROM = -1.2
# In the first frames no cell can have been seen through three times: there a cell seen
# free in every frame so far is enough (a box that moves in during the first 0.3 s).
NEVER = -(2**40)  # appeared: the cell never turned occupied where seen free


class LiveMap:
    """Occupancy over the box lo (3,) .. hi (3,) in cells of `pitch` m, fused from depth
    frames (update); voxels() the obstacles, visibility() the seen/free/unseen map.
    Allocates its arrays once: an update writes into them and allocates nothing that grows
    with the number of frames."""

    def __init__(
        self,
        lo,
        hi,
        pitch: float,
        voxel_radius: float,
        max_depth: float,
        stride: int = 3,
        min_hits: int = 3,
        no_return_free: bool = True,
        mover_margin: float = 0.0,
        mover_window: int = 10,
        mover_depth: float = 0.0,
        surface_depth: float = 0.0,
        held_static: bool = False,
    ):
        self.lo = np.asarray(lo, np.float64)
        self.pitch = float(pitch)
        dims = np.ceil((np.asarray(hi, np.float64) - self.lo) / pitch).astype(np.int64)
        self.dims = tuple(int(d) for d in np.maximum(dims, 1))
        self.voxel_radius, self.max_depth = float(voxel_radius), float(max_depth)
        self.stride, self.min_hits, self.no_return_free = int(stride), int(min_hits), no_return_free
        self.belief = np.zeros(self.dims, np.float32)
        self.seen = np.zeros(self.dims, np.bool_)
        self.centroid = np.zeros((*self.dims, 3), np.float32)
        # this frame: UNSEEN, FREE, OCCUPIED or CARRIED_FREE
        self._observed = np.zeros(self.dims, np.uint8)
        self._sums = np.zeros((*self.dims, 3), np.float64)
        self._counts = np.zeros(self.dims, np.int32)
        # the frame in which each cell turned occupied where rays had seen it free (a mover)
        self.appeared = np.full(self.dims, NEVER, np.int64)
        # seen free by a ray itself since it was last occupied (not only by rays carried
        # past the arm, nor as the arm's own cells): a static surface the arm passed in
        # front of, back in view, is no mover
        self.direct_free = np.zeros(self.dims, np.bool_)
        # believed occupied in some earlier frame (kept with held_static only, else never
        # set): a cell that turns occupied again holds what stood there (a surface's edge
        # that grazing rays cleared for a while), no mover
        self.held = np.zeros(self.dims, np.bool_)
        self.held_static = bool(held_static)
        self.mover_margin, self.mover_window = float(mover_margin), int(mover_window)
        self.mover_depth, self.surface_depth = float(mover_depth), float(surface_depth)
        self.frames = 0
        self._eye = np.zeros(3)  # the latest frame's camera centre
        self._visibility: VisibilityMap | None = None  # of the latest frame, once asked for

    def update(
        self,
        depth: np.ndarray,
        arm: np.ndarray,
        K: np.ndarray,
        base_T_camera: np.ndarray,
        arm_spheres: np.ndarray | None = None,
        behind_arm: np.ndarray | None = None,
    ) -> None:
        """Fuse one depth frame (H, W) m (0: no return); arm (H, W) bool: the pixels that
        show the robot at the frame's pose (robot_mask); arm_spheres (S, 4): the arm's
        spheres at that pose (their cells hold the arm: free); behind_arm (H, W): where
        finite, how far an arm pixel's ray counts as having seen free space
        (visibility.behind_arm_depth)."""
        self._observed[...] = UNSEEN
        if behind_arm is None:  # no arm pixel's ray carries on past the arm
            carry = np.full(depth.shape, np.nan, np.float32)
        else:
            carry = np.ascontiguousarray(behind_arm, np.float32)
        depth32 = np.ascontiguousarray(depth, np.float32)
        arm = np.ascontiguousarray(arm, np.bool_)
        K, T = np.asarray(K, np.float64), np.asarray(base_T_camera, np.float64)
        self._eye = T[:3, 3].copy()
        _cast(
            depth32, arm, carry, K, T, self.lo, self.pitch, self.max_depth, self.stride,
            bool(self.no_return_free), self._observed, CARRIED_FREE,
        )  # fmt: skip
        if arm_spheres is not None and len(arm_spheres):
            spheres = np.ascontiguousarray(arm_spheres, np.float64)
            _free_spheres(self._observed, self.lo, self.pitch, spheres, CARRIED_FREE)
        _returns(depth32, arm, K, T, self.lo, self.pitch, self.max_depth, self._sums, self._counts)
        _fuse(
            self._observed, self._sums, self._counts, self.min_hits, self.belief, self.seen,
            self.centroid, HIT, MISS, BELIEF_MIN, BELIEF_MAX, self.appeared, self.direct_free,
            max(MOVER_FROM, MISS * (self.frames + 1)), self.frames,
        )  # fmt: skip
        if self.held_static:
            self.appeared[(self.appeared == self.frames) & self.held] = NEVER
            np.logical_or(self.held, self.belief > 0.0, out=self.held)
        self.frames += 1
        self._visibility = None

    def occupied(self) -> np.ndarray:
        """(X, Y, Z) bool: the cells believed occupied."""
        return self.belief > 0.0

    def voxels(self) -> np.ndarray:
        """(V, 4) voxel spheres (centre, radius) of the occupied cells, in cell order; a
        mover's cells (turned occupied where seen free, within mover_window frames) grown
        by mover_margin. With mover_depth, then spheres behind every occupied cell that
        ever turned occupied where seen free (a mover, moving or come to rest), along the
        camera's rays up to mover_depth where this frame sees no free space: the space
        behind it was seen free before it came and would stay "free" while it hides it.
        With surface_depth, the same behind every other occupied cell, up to surface_depth:
        what the camera sees of a static object is its near side."""
        cells = np.flatnonzero(self.occupied().reshape(-1))
        out = np.empty((len(cells), 4))
        out[:, :3] = self.centroid.reshape(-1, 3)[cells]
        out[:, 3] = self.voxel_radius
        appeared = self.appeared.reshape(-1)[cells]
        if self.mover_margin > 0.0:
            fresh = self.frames - 1 - appeared < self.mover_window
            out[fresh, 3] += self.mover_margin
        centres, moved = out[:, :3], appeared != NEVER
        hidden = [
            self._behind(centres[which], depth)[0]
            for depth, which in ((self.mover_depth, moved), (self.surface_depth, ~moved))
            if depth > 0.0
        ]
        if not hidden:
            return out
        behind = np.vstack(hidden)
        return np.vstack([out, np.column_stack([behind, np.full(len(behind), self.voxel_radius)])])

    def mover_cells(self):
        """This frame's cells that hold a mover: returns in this frame where rays of their
        own had seen free space (turned occupied within mover_window frames, or turning:
        a cell seen free needs two or three frames of returns to be believed occupied,
        a mover's cells are taken from the first). Returns (centres (N, 3) of their returns,
        returns (N,) in each, cells (N, 3) int, behind (P, 3), owner (P,)): behind, points
        every half cell along the camera's ray past each centre, up to mover_depth, while no
        ray of this frame saw them free: the side of the mover the camera cannot see (the
        space behind it was seen free before it came), owner the cell each continues."""
        returning = self._counts >= self.min_hits
        fresh = (self.frames - 1 - self.appeared < self.mover_window) & (self.belief > 0.0)
        cells = np.flatnonzero(returning & (fresh | (self.direct_free & ~self.held)))
        index = np.stack(np.unravel_index(cells, self.dims), axis=1)
        centres = self.centroid.reshape(-1, 3)[cells].astype(np.float64)
        behind, owner = self._behind(centres, self.mover_depth)
        return centres, self._counts.reshape(-1)[cells], index, behind, owner

    def _behind(self, centres: np.ndarray, depth: float) -> tuple[np.ndarray, np.ndarray]:
        """Points (P, 3) every half cell along the camera's rays past centres (N, 3), up to
        depth m, while this frame saw none of their cells free; owner (P,) the centre each
        continues."""
        steps = np.arange(1, int(np.ceil(depth / (self.pitch / 2))) + 1) * (self.pitch / 2)
        if not len(steps) or not len(centres):
            return np.zeros((0, 3)), np.zeros(0, np.int64)
        rays = centres - self._eye
        rays /= np.maximum(np.linalg.norm(rays, axis=1, keepdims=True), 1e-9)
        points = centres[:, None, :] + rays[:, None, :] * steps[None, :, None]  # (N, K, 3)
        cell = np.floor((points - self.lo) / self.pitch).astype(np.int64)
        inside = np.all((cell >= 0) & (cell < np.array(self.dims)), axis=2)
        cell = np.where(inside[..., None], cell, 0)
        seen_free = self._observed[cell[..., 0], cell[..., 1], cell[..., 2]] == FREE
        hidden = np.logical_and.accumulate(inside & ~seen_free, axis=1)
        owner = np.broadcast_to(np.arange(len(centres))[:, None], hidden.shape)[hidden]
        return points[hidden], owner

    def visibility(self) -> VisibilityMap:
        """The fused map as the whole-arm check reads it: a cell is occupied while believed
        so, free once seen and not, unseen while no frame has seen it. Computed once per
        frame (a loop's tick checks several stretches against it)."""
        if self._visibility is None:
            state = np.where(self.seen, FREE, UNSEEN).astype(np.uint8)
            state[self.occupied()] = OCCUPIED
            distance = _distance_to_seen(state, self.pitch)
            self._visibility = VisibilityMap(state, distance, self.lo, self.pitch)
        return self._visibility

    def unseen_share(self) -> float:
        return float(1.0 - self.seen.mean())

    def seen_through(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: which of points (N, 3) a ray of the latest frame's own saw through: the
        cell one pitch past each point along the camera's ray (a point on a surface lies in
        the cell in front of it as often as not) holds no return and a ray passed through
        it (seen free: not a ray carried past the arm, not the arm's own cells); outside
        the map: False."""
        observed, counts = self._past(points)
        return (observed == FREE) & (counts == 0)

    def behind_arm(self, points: np.ndarray) -> np.ndarray:
        """(N,) bool: which of points (N, 3) the arm hid from the latest frame: the cell one
        pitch past each point along the camera's ray is one that only rays carried past the
        arm reached, or the arm's own; outside the map: False."""
        return self._past(points)[0] == CARRIED_FREE

    def _past(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """What the latest frame observed (N,) uint8 and its returns (N,) in the cell one
        pitch past each of points (N, 3) along the camera's ray; outside the map: UNSEEN, 0."""
        points = np.asarray(points, np.float64)
        rays = points - self._eye
        rays /= np.maximum(np.linalg.norm(rays, axis=1, keepdims=True), 1e-9)
        cell = np.floor((points + self.pitch * rays - self.lo) / self.pitch).astype(np.int64)
        inside = np.all((cell >= 0) & (cell < np.array(self.dims)), axis=1)
        observed = np.full(len(cell), UNSEEN, np.uint8)
        counts = np.zeros(len(cell), np.int32)
        i, j, m = cell[inside].T
        observed[inside], counts[inside] = self._observed[i, j, m], self._counts[i, j, m]
        return observed, counts


@kernel
def _returns(depth, arm, K, T, lo, pitch, max_depth, sums, counts):
    """Per cell, the sum (X, Y, Z, 3) and number (X, Y, Z) of this frame's returns in it:
    every pixel with a depth within max_depth that does not show the arm."""
    nx, ny, nz = counts.shape
    counts[:] = 0
    sums[:] = 0.0
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    h, w = depth.shape
    for v in range(h):
        for u in range(w):
            d = depth[v, u]
            if d <= 0.0 or d > max_depth or arm[v, u]:
                continue
            xc, yc = (u - cx) / fx * d, (v - cy) / fy * d
            x = T[0, 0] * xc + T[0, 1] * yc + T[0, 2] * d + T[0, 3]
            y = T[1, 0] * xc + T[1, 1] * yc + T[1, 2] * d + T[1, 3]
            z = T[2, 0] * xc + T[2, 1] * yc + T[2, 2] * d + T[2, 3]
            i = int(math.floor((x - lo[0]) / pitch))
            j = int(math.floor((y - lo[1]) / pitch))
            m = int(math.floor((z - lo[2]) / pitch))
            if 0 <= i < nx and 0 <= j < ny and 0 <= m < nz:
                counts[i, j, m] += 1
                sums[i, j, m, 0] += x
                sums[i, j, m, 1] += y
                sums[i, j, m, 2] += z


@kernel
def _fuse(
    observed, sums, counts, min_hits, belief, seen, centroid, hit, miss, low, high, appeared,
    direct_free, mover_from, frame,
):  # fmt: skip
    """One frame into the belief: enough returns in a cell raise it (and set the cell's
    centroid to theirs), a ray through it lowers it (one carried past the arm too); both
    mark it seen. A cell that turns occupied gets appeared = frame where a ray of its own
    (not one carried past the arm) brought its belief to mover_from or below since it was
    last occupied (direct_free)."""
    nx, ny, nz = counts.shape
    for i in range(nx):
        for j in range(ny):
            for m in range(nz):
                n = counts[i, j, m]
                if n >= min_hits:
                    was = belief[i, j, m]
                    belief[i, j, m] = min(belief[i, j, m] + hit, high)
                    if was < 0.0 and belief[i, j, m] > 0.0 and direct_free[i, j, m]:
                        appeared[i, j, m] = frame
                    if belief[i, j, m] > 0.0:
                        direct_free[i, j, m] = False
                    seen[i, j, m] = True
                    for a in range(3):
                        centroid[i, j, m, a] = sums[i, j, m, a] / n
                elif observed[i, j, m] == 3 and belief[i, j, m] > 0.0:
                    seen[i, j, m] = True  # hidden by the arm: what was seen there stays
                elif observed[i, j, m] == 1 or observed[i, j, m] == 3:  # a ray passed through
                    belief[i, j, m] = max(belief[i, j, m] + miss, low)
                    seen[i, j, m] = True
                    if observed[i, j, m] == 1 and belief[i, j, m] <= mover_from:  # not carried
                        direct_free[i, j, m] = True
                elif observed[i, j, m] == 2 or n > 0:
                    seen[i, j, m] = True  # a few returns: seen, too few to say occupied
