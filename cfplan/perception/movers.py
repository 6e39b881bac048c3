"""Movers in the living map and where they will be: each frame the cells that turned
occupied where rays had seen free space (perception.fusion's `appeared`) and hold returns
in this frame are grouped into clusters; each cluster is matched to the nearest of the last
frame's and its velocity is estimated from how its returns' centroid moved. A motion is
checked against every mover shifted along its velocity to each instant of the motion, its
spheres grown with the time ahead (the estimate's error), or, for a mover seen in one frame
only, grown at an assumed speed in every direction. numpy, the check of the arm against
one mover a numba kernel (it runs for every candidate motion of a tick with movers); no I/O.

Shapes: spheres (M, 4) centre and radius in m, base frame; velocity (3,) m/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cfplan.core.jit import kernel

# a cluster is matched to the last frame's nearest within this (m); farther: a new mover
MATCH_GATE = 0.25
# measured velocities faster than this (m/s) are a mismatch: the mover starts afresh
MAX_SPEED = 1.5
# weight of a frame's measured velocity against the running estimate
SMOOTHING = 0.6
MAX_MOVERS = 8  # the largest clusters; what a workcell holds at once, with margin
MAX_CELLS = 256  # cells per mover kept for the check (its largest share of returns)


@dataclass(frozen=True)
class Mover:
    """One mover seen in this frame: its cells' spheres now (M, 4), its velocity (3,) m/s
    and how many frames it has been tracked for (1: no velocity yet)."""

    spheres: np.ndarray
    velocity: np.ndarray
    frames: int


@dataclass(frozen=True)
class MoverPrediction:
    """How a motion is checked against the movers: a mover tracked for two frames or more
    moves on at its velocity, its spheres grown by margin + error_share x its speed x the
    time ahead; one seen in one frame only is grown by margin + new_speed x the time ahead
    in every direction."""

    margin: float = 0.01
    error_share: float = 0.3
    new_speed: float = 0.5


class MoverTracker:
    """Movers from frame to frame (update per frame, after LiveMap.update); movers() those
    of the latest frame. Holds at most MAX_MOVERS, each at most MAX_CELLS spheres."""

    def __init__(self, voxel_radius: float):
        self.voxel_radius = float(voxel_radius)
        self._movers: list[Mover] = []
        self._centroids: list[np.ndarray] = []
        self._t: float | None = None

    def reset(self) -> None:
        self._movers, self._centroids, self._t = [], [], None

    def update(
        self,
        centres: np.ndarray,
        weights: np.ndarray,
        cells: np.ndarray,
        behind: np.ndarray | None = None,
        owner: np.ndarray | None = None,
        t: float = 0.0,
    ) -> None:
        """This frame's mover cells (LiveMap.mover_cells): centres (N, 3) of their returns,
        weights (N,) the returns in each, cells (N, 3) int their grid indices; behind (P, 3)
        points of the side the camera cannot see, owner (P,) the cell each belongs to
        (spheres too, not in the centroid); t (s) the frame's time."""
        clusters = _clusters(cells)[:MAX_MOVERS]
        dt = None if self._t is None or t <= self._t else t - self._t
        if behind is None or owner is None:
            behind, owner = np.zeros((0, 3)), np.zeros(0, np.int64)
        movers, centroids = [], []
        for members in clusters:
            w = weights[members].astype(float)
            centroid = (centres[members] * w[:, None]).sum(0) / w.sum()
            keep = members[np.argsort(-w, kind="stable")[:MAX_CELLS]]
            points = np.vstack([centres[keep], behind[np.isin(owner, keep)]])
            spheres = np.empty((len(points), 4))
            spheres[:, :3], spheres[:, 3] = points, self.voxel_radius
            velocity, frames = self._matched(centroid, dt)
            movers.append(Mover(spheres, velocity, frames))
            centroids.append(centroid)
        self._movers, self._centroids, self._t = movers, centroids, float(t)

    def _matched(self, centroid: np.ndarray, dt: float | None) -> tuple[np.ndarray, int]:
        """The velocity and frame count of the mover at centroid (3,): the last frame's
        nearest within MATCH_GATE, moved on; a new one (no velocity) otherwise."""
        if dt is None or not self._centroids:
            return np.zeros(3), 1
        gaps = [float(np.linalg.norm(centroid - c)) for c in self._centroids]
        k = int(np.argmin(gaps))
        measured = (centroid - self._centroids[k]) / dt
        if gaps[k] > MATCH_GATE or np.linalg.norm(measured) > MAX_SPEED:
            return np.zeros(3), 1
        last = self._movers[k]
        if last.frames == 1:
            return measured, 2
        return SMOOTHING * measured + (1 - SMOOTHING) * last.velocity, last.frames + 1

    def movers(self) -> list[Mover]:
        return list(self._movers)


def _clusters(cells: np.ndarray) -> list[np.ndarray]:
    """Groups of cells (N, 3) int that touch (26-neighbours, or one empty cell between:
    a box's faces leave gaps where a cell held too few returns), largest first; each an
    index array into cells."""
    n = len(cells)
    label = np.full(n, -1, np.int64)
    groups = []
    for seed in range(n):
        if label[seed] >= 0:
            continue
        label[seed] = len(groups)
        members, frontier = [seed], [seed]
        while frontier:
            i = frontier.pop()
            near = np.flatnonzero((np.abs(cells - cells[i]).max(axis=1) <= 2) & (label < 0))
            label[near] = len(groups)
            members.extend(near.tolist())
            frontier.extend(near.tolist())
        groups.append(np.array(sorted(members), np.int64))
    groups.sort(key=lambda g: (-len(g), int(g[0])))
    return groups


def predicted_clearance(
    arm: np.ndarray, times: np.ndarray, movers: list[Mover], prediction: MoverPrediction
) -> float:
    """The least of predicted_clearances (m; inf without movers)."""
    clear = predicted_clearances(arm, times, movers, prediction)
    return float(clear.min()) if len(clear) else np.inf


def time_to_contact(
    arm: np.ndarray, times: np.ndarray, movers: list[Mover], prediction: MoverPrediction
) -> float:
    """The first of times (s) at which the arm (T, S, 4) meets a mover where it is predicted
    then; inf where it meets none."""
    met = np.flatnonzero(predicted_clearances(arm, times, movers, prediction) < 0.0)
    return float(times[met[0]]) if len(met) else np.inf


def predicted_clearances(
    arm: np.ndarray, times: np.ndarray, movers: list[Mover], prediction: MoverPrediction
) -> np.ndarray:
    """Per state (T,), the clearance (m, surface to surface; negative: overlap) between the
    arm's spheres arm (T, S, 4) at times (T,) s from the frame and every mover where it is
    predicted then; inf without movers. Each state's arm spheres are grown by half the
    farthest any of them moves to the next state (the motion between checks). Exact where
    an arm sphere comes within a mover's bounding sphere; elsewhere the clearance to that
    bounding sphere (a lower bound, positive: no contact)."""
    least = np.full(len(arm), np.inf)
    if not movers or not len(arm):
        return least
    step = np.zeros(len(arm))
    if len(arm) > 1:
        moved = np.linalg.norm(np.diff(arm[:, :, :3], axis=0), axis=2).max(axis=1) / 2
        step[:-1] = moved
        step[1:] = np.maximum(step[1:], moved)
    reach = arm[:, :, 3] + step[:, None]  # (T, S) each arm sphere's radius, grown
    for mover in movers:
        shift, growth = _predicted(mover, times, prediction)
        middle = mover.spheres[:, :3].mean(axis=0)
        bound = float(np.max(np.linalg.norm(mover.spheres[:, :3] - middle, axis=1)
                             + mover.spheres[:, 3]))  # fmt: skip
        per_state = _clearances_to_mover(arm, reach, mover.spheres, shift, growth, middle, bound)
        least = np.minimum(least, per_state)
    return least


@kernel
def _clearances_to_mover(arm, reach, spheres, shift, growth, middle, bound):
    """Per state (T,), the clearance of the arm's spheres arm (T, S, 4), radii grown to
    reach (T, S), to one mover's spheres (M, 4) shifted by shift (T, 3) and grown by growth
    (T,): exact for the arm spheres within the mover's bounding sphere (middle (3,), radius
    bound), the clearance to that sphere for the others. The arithmetic in numpy's order
    (a norm's squares summed x, y, z), so it decides bit for bit as the numpy it replaced."""
    n_states, n_arm = reach.shape
    out = np.empty(n_states)
    for t in range(n_states):
        mx, my, mz = middle[0] + shift[t, 0], middle[1] + shift[t, 1], middle[2] + shift[t, 2]
        far, near = np.inf, np.inf
        for s in range(n_arm):
            dx, dy, dz = arm[t, s, 0] - mx, arm[t, s, 1] - my, arm[t, s, 2] - mz
            outer = math.sqrt(dx * dx + dy * dy + dz * dz) - reach[t, s] - bound - growth[t]
            if not outer < 0.0:
                far = min(far, outer)
                continue
            closest = np.inf
            for m in range(spheres.shape[0]):
                gx = arm[t, s, 0] - (spheres[m, 0] + shift[t, 0])
                gy = arm[t, s, 1] - (spheres[m, 1] + shift[t, 1])
                gz = arm[t, s, 2] - (spheres[m, 2] + shift[t, 2])
                gap = math.sqrt(gx * gx + gy * gy + gz * gz) - reach[t, s] - spheres[m, 3]
                closest = min(closest, gap)
            near = min(near, closest - growth[t])
        out[t] = min(far, near)
    return out


def _predicted(mover: Mover, times: np.ndarray, prediction: MoverPrediction):
    """Where a mover is taken to be at times (T,) s: its shift (T, 3) m and the growth of
    its spheres (T,) m."""
    if mover.frames > 1:
        speed = float(np.linalg.norm(mover.velocity))
        shift = times[:, None] * mover.velocity[None, :]
        return shift, prediction.margin + prediction.error_share * speed * times
    return np.zeros((len(times), 3)), prediction.margin + prediction.new_speed * times
