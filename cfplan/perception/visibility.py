"""What one depth image saw: every cell of the workspace is occupied (a ray ended in it),
free (a ray passed through it) or unseen (no ray reached it: behind a surface, behind the
arm, outside the view).

Rays are cast from the camera through every `stride`-th pixel in each direction: with the
examples' camera (fy 415 px at 2 m) a stride of 2 leaves 1 cm between neighbouring rays,
a quarter of a 4 cm cell. A pixel that shows the arm ends its ray at the arm: the space
behind the arm is unseen, unless `behind_arm` gives a depth to carry the ray on to (the
surface seen round the arm's outline, as plan_depth estimates it). Cells inside the arm's
own spheres at the image's pose hold the arm, so no obstacle: they count as free.
Pure numpy/numba; no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cfplan.core.jit import kernel

UNSEEN, FREE, OCCUPIED = np.uint8(0), np.uint8(1), np.uint8(2)
# free, but only as the arm's rays carried past it, or inside the arm's spheres, saw it: the
# living map tells such cells from those a ray saw free itself (a mover test); one image's
# map writes FREE for both
CARRIED_FREE = np.uint8(3)


@dataclass(frozen=True)
class VisibilityMap:
    """state (X, Y, Z) uint8 (UNSEEN, FREE, OCCUPIED) over the box from lo (3,) in cells of
    `pitch` m; depth (X, Y, Z) float32: each cell's distance (m) to the nearest seen cell
    (free or occupied), 0 in seen cells: how deep inside unseen space its centre lies."""

    state: np.ndarray
    depth: np.ndarray
    lo: np.ndarray
    pitch: float

    def unseen_share(self) -> float:
        return float(np.mean(self.state == UNSEEN))

    def unseen_depth_at(self, points: np.ndarray) -> np.ndarray:
        """(N,) depth inside unseen space of points (N, 3); points outside the box lie
        beyond what perception keeps and count as seen (the workspace check owns them)."""
        return _depth_at(self.depth, self.lo, self.pitch, np.ascontiguousarray(points, float))


def build_visibility(
    depth: np.ndarray,
    arm: np.ndarray,
    K: np.ndarray,
    base_T_camera: np.ndarray,
    lo,
    hi,
    pitch: float,
    max_depth: float,
    stride: int = 2,
    behind_arm: np.ndarray | None = None,
    arm_spheres: np.ndarray | None = None,
    no_return_free: bool = True,
) -> VisibilityMap:
    """The map of one depth image (H, W) m (0: no return). arm (H, W) bool: pixels that
    show the robot (their rays end there, marking nothing occupied); behind_arm (H, W):
    where finite, the depth up to which an arm pixel's ray counts as having seen free
    space; arm_spheres (S, 4): the arm at the image's pose (its cells are free);
    no_return_free: a pixel with no return (0) or one beyond max_depth saw free space along
    its whole ray up to max_depth (a renderer's background, a sensor out of range), else it
    says nothing."""
    lo = np.asarray(lo, np.float64)
    dims = np.maximum(np.ceil((np.asarray(hi, np.float64) - lo) / pitch).astype(np.int64), 1)
    if behind_arm is None:
        behind_arm = np.full(depth.shape, np.nan, np.float32)
    state = np.zeros((dims[0], dims[1], dims[2]), np.uint8)
    _cast(
        np.ascontiguousarray(depth, np.float32),
        np.ascontiguousarray(arm, np.bool_),
        np.ascontiguousarray(behind_arm, np.float32),
        np.asarray(K, np.float64),
        np.asarray(base_T_camera, np.float64),
        lo,
        float(pitch),
        float(max_depth),
        int(stride),
        bool(no_return_free),
        state,
        FREE,
    )
    if arm_spheres is not None and len(arm_spheres):
        spheres = np.ascontiguousarray(arm_spheres, np.float64)
        _free_spheres(state, lo, float(pitch), spheres, FREE)
    return VisibilityMap(state, _distance_to_seen(state, float(pitch)), lo, float(pitch))


@kernel
def _cast(
    depth, arm, behind_arm, K, T, lo, pitch, max_depth, stride, no_return_free, state, carried
):  # fmt: skip
    """March each sampled pixel's ray through the box in steps of 0.9 cell (neighbouring
    rays, a quarter cell apart, cover what one step skips): free up to its end, occupied at
    a surface end (not at the arm's); an arm pixel's ray carried past the arm marks its
    cells beyond the arm `carried` (FREE or CARRIED_FREE), unless a ray sees them itself."""
    h, w = depth.shape
    nx, ny, nz = state.shape
    hi = (lo[0] + nx * pitch, lo[1] + ny * pitch, lo[2] + nz * pitch)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    o = (T[0, 3], T[1, 3], T[2, 3])
    step = 0.9 * pitch
    for v in range(0, h, stride):
        for u in range(0, w, stride):
            d = depth[v, u]
            hit = d > 0.0 and d <= max_depth
            if not hit and not (no_return_free and not arm[v, u]):
                continue  # the pixel says nothing about its ray
            if not hit:
                d = max_depth  # nothing returned within the range: free all along
            end = d
            carried_from = math.inf
            if arm[v, u] and behind_arm[v, u] > d:
                end = behind_arm[v, u]  # carried past the arm to the surface round it
                carried_from = d
            xc, yc = (u - cx) / fx, (v - cy) / fy
            r = (
                T[0, 0] * xc + T[0, 1] * yc + T[0, 2],
                T[1, 0] * xc + T[1, 1] * yc + T[1, 2],
                T[2, 0] * xc + T[2, 1] * yc + T[2, 2],
            )  # base-frame ray per metre of depth
            t0, t1 = 0.0, end
            for a in range(3):  # clip [0, end] to the box (slab test)
                if abs(r[a]) < 1e-12:
                    if o[a] < lo[a] or o[a] > hi[a]:
                        t1 = -1.0
                    continue
                ta, tb = (lo[a] - o[a]) / r[a], (hi[a] - o[a]) / r[a]
                t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
            scale = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
            dt = step / scale
            carried_from -= 0.5 * pitch / scale  # the arm's own cell is not seen free
            t = t0 + 0.5 * dt
            stop = min(t1, end - 0.5 * pitch / scale)  # the end cell is the surface's
            while t < stop:
                i = int((o[0] + r[0] * t - lo[0]) / pitch)
                j = int((o[1] + r[1] * t - lo[1]) / pitch)
                m = int((o[2] + r[2] * t - lo[2]) / pitch)
                if 0 <= i < nx and 0 <= j < ny and 0 <= m < nz:
                    was = state[i, j, m]
                    if t < carried_from and (was == 0 or was == 3):
                        state[i, j, m] = 1
                    elif was == 0:
                        state[i, j, m] = carried
                t += dt
            if hit and not arm[v, u]:
                x, y, z = o[0] + r[0] * d, o[1] + r[1] * d, o[2] + r[2] * d
                i = int(math.floor((x - lo[0]) / pitch))
                j = int(math.floor((y - lo[1]) / pitch))
                m = int(math.floor((z - lo[2]) / pitch))
                if 0 <= i < nx and 0 <= j < ny and 0 <= m < nz:
                    state[i, j, m] = 2


@kernel
def _free_spheres(state, lo, pitch, spheres, value):
    nx, ny, nz = state.shape
    for s in range(spheres.shape[0]):
        x, y, z, r = spheres[s, 0], spheres[s, 1], spheres[s, 2], spheres[s, 3]
        i0, i1 = int((x - r - lo[0]) / pitch), int((x + r - lo[0]) / pitch)
        j0, j1 = int((y - r - lo[1]) / pitch), int((y + r - lo[1]) / pitch)
        m0, m1 = int((z - r - lo[2]) / pitch), int((z + r - lo[2]) / pitch)
        for i in range(max(i0, 0), min(i1 + 1, nx)):
            for j in range(max(j0, 0), min(j1 + 1, ny)):
                for m in range(max(m0, 0), min(m1 + 1, nz)):
                    px = lo[0] + (i + 0.5) * pitch - x
                    py = lo[1] + (j + 0.5) * pitch - y
                    pz = lo[2] + (m + 0.5) * pitch - z
                    if px * px + py * py + pz * pz <= r * r and state[i, j, m] == 0:
                        state[i, j, m] = value


@kernel
def _distance_to_seen(state, pitch):
    """Euclidean distance (m) from each cell centre to the nearest seen cell's centre:
    Felzenszwalb and Huttenlocher's separable transform, one 1-D pass per axis."""
    nx, ny, nz = state.shape
    big = 1e12  # above any squared distance in cells; small enough to keep q^2 exact
    sq = np.empty((nx, ny, nz))
    for i in range(nx):
        for j in range(ny):
            for m in range(nz):
                sq[i, j, m] = 0.0 if state[i, j, m] != 0 else big
    n = max(nx, ny, nz)
    f, g = np.empty(n), np.empty(n)
    v, z = np.empty(n, np.int64), np.empty(n + 1)
    for j in range(ny):
        for m in range(nz):
            for i in range(nx):
                f[i] = sq[i, j, m]
            _edt_1d(f, nx, g, v, z)
            for i in range(nx):
                sq[i, j, m] = g[i]
    for i in range(nx):
        for m in range(nz):
            for j in range(ny):
                f[j] = sq[i, j, m]
            _edt_1d(f, ny, g, v, z)
            for j in range(ny):
                sq[i, j, m] = g[j]
    out = np.empty((nx, ny, nz), np.float32)
    for i in range(nx):
        for j in range(ny):
            for m in range(nz):
                f[m] = sq[i, j, m]
            _edt_1d(f, nz, g, v, z)
            for m in range(nz):
                out[i, j, m] = math.sqrt(min(g[m], big)) * pitch
    return out


@kernel
def _edt_1d(f, n, d, v, z):
    """d[q] = min_p (q - p)^2 + f[p] over p < n: the lower envelope of parabolas."""
    k = 0
    v[0] = 0
    z[0], z[1] = -np.inf, np.inf
    for q in range(1, n):
        s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2 * q - 2 * v[k])
        while s <= z[k]:
            k -= 1
            s = ((f[q] + q * q) - (f[v[k]] + v[k] * v[k])) / (2 * q - 2 * v[k])
        k += 1
        v[k] = q
        z[k], z[k + 1] = s, np.inf
    k = 0
    for q in range(n):
        while z[k + 1] < q:
            k += 1
        d[q] = (q - v[k]) ** 2 + f[v[k]]


@kernel
def _depth_at(dist, lo, pitch, points):
    nx, ny, nz = dist.shape
    out = np.zeros(points.shape[0])
    for p in range(points.shape[0]):
        i = int(math.floor((points[p, 0] - lo[0]) / pitch))
        j = int(math.floor((points[p, 1] - lo[1]) / pitch))
        m = int(math.floor((points[p, 2] - lo[2]) / pitch))
        if 0 <= i < nx and 0 <= j < ny and 0 <= m < nz:
            out[p] = dist[i, j, m]
    return out


def behind_arm_depth(depth: np.ndarray, arm: np.ndarray, stride: int) -> np.ndarray:
    """(H, W) float32: on every stride-th pixel the arm covers, the depth of the surface
    seen nearest round the arm's outline (filled inwards from the outline, the nearer of
    two meeting fronts kept); NaN elsewhere and where no surface borders the arm. The
    model 'what is seen on both sides of the arm continues behind it'."""
    sub = np.ascontiguousarray(depth[::stride, ::stride], np.float32)
    sub_arm = np.ascontiguousarray(arm[::stride, ::stride], np.bool_)
    filled = _fill_inwards(sub, sub_arm)
    out = np.full(depth.shape, np.nan, np.float32)
    out[::stride, ::stride] = filled
    return out


@kernel
def _fill_inwards(depth, arm):
    """Breadth-first from the valid non-arm pixels into the arm's: each arm pixel takes the
    depth of the nearest source in 4-neighbour steps (where two fronts meet, the nearer
    depth)."""
    h, w = depth.shape
    out = np.full((h, w), np.nan, np.float32)
    queue = np.empty(h * w, np.int64)
    head, tail = 0, 0
    for v in range(h):
        for u in range(w):
            if not arm[v, u] and depth[v, u] > 0:
                out[v, u] = depth[v, u]
                queue[tail] = v * w + u
                tail += 1
    while head < tail:
        p = queue[head]
        head += 1
        v, u = p // w, p % w
        for dv, du in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            vv, uu = v + dv, u + du
            if 0 <= vv < h and 0 <= uu < w and arm[vv, uu]:
                if np.isnan(out[vv, uu]):
                    out[vv, uu] = out[v, u]
                    queue[tail] = vv * w + uu
                    tail += 1
                elif out[v, u] < out[vv, uu]:  # two fronts meet: keep the nearer
                    out[vv, uu] = out[v, u]
    for v in range(h):
        for u in range(w):
            if not arm[v, u]:
                out[v, u] = np.nan
    return out
