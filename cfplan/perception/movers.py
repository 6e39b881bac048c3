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
# A tracked mover that this frame shows no mover cells of moves on at its velocity for up
# to this long (s) unless this frame sees through where it would be now: behind the arm,
# which hides what comes at it from a camera behind the robot, unseen is not gone.
COAST_TIME = 1.0
COAST_SPEED = 0.05  # m/s: one slower is taken to have stopped, and the map holds what it hides
COAST_GONE = 0.8  # the share of its predicted spheres seen through that makes it gone
# Where a mover went unseen it may have stopped anywhere along the way: the spheres it
# passed through unseen stay (a mover at rest, the trace) until a frame sees through them
# or the arm stands in them; at most this many.
MAX_TRACE = 4096


@dataclass(frozen=True)
class Mover:
    """One mover: its cells' spheres now (M, 4), its velocity (3,) m/s, how many frames it
    has been tracked for (1: no velocity yet) and for how long (s) it has moved on unseen
    (0: seen in this frame; its spheres then where its velocity took it)."""

    spheres: np.ndarray
    velocity: np.ndarray
    frames: int
    unseen_for: float = 0.0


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

    def __init__(self, voxel_radius: float, prediction: MoverPrediction | None = None):
        self.voxel_radius = float(voxel_radius)
        self.prediction = prediction or MoverPrediction()  # how the trace's spheres grow
        self._movers: list[Mover] = []
        self._centroids: list[np.ndarray] = []
        self._t: float | None = None
        self._trace = np.zeros((0, 4))  # spheres (K, 4) a mover passed through unseen

    def reset(self) -> None:
        self._movers, self._centroids, self._t = [], [], None
        self._trace = np.zeros((0, 4))

    def update(
        self,
        centres: np.ndarray,
        weights: np.ndarray,
        cells: np.ndarray,
        behind: np.ndarray | None = None,
        owner: np.ndarray | None = None,
        t: float = 0.0,
        seen_through=None,
        arm: np.ndarray | None = None,
        behind_arm=None,
    ) -> None:
        """This frame's mover cells (LiveMap.mover_cells): centres (N, 3) of their returns,
        weights (N,) the returns in each, cells (N, 3) int their grid indices; behind (P, 3)
        points of the side the camera cannot see, owner (P,) the cell each belongs to
        (spheres too, not in the centroid); t (s) the frame's time; seen_through: points
        (P, 3) -> (P,) bool, where this frame saw free space (LiveMap.seen_through; None:
        a mover without cells in this frame is gone); arm (S, 4): the arm's spheres at
        the frame's pose (no mover stands where the arm does); behind_arm: points (P, 3)
        -> (P,) bool, where the arm hid space from this frame (LiveMap.behind_arm; given,
        only a mover some of which would be there now moves on)."""
        clusters = _clusters(cells)[:MAX_MOVERS]
        dt = None if self._t is None or t <= self._t else t - self._t
        if behind is None or owner is None:
            behind, owner = np.zeros((0, 3)), np.zeros(0, np.int64)
        movers, centroids, matched = [], [], set()
        for members in clusters:
            w = weights[members].astype(float)
            centroid = (centres[members] * w[:, None]).sum(0) / w.sum()
            keep = members[np.argsort(-w, kind="stable")[:MAX_CELLS]]
            points = np.vstack([centres[keep], behind[np.isin(owner, keep)]])
            spheres = np.empty((len(points), 4))
            spheres[:, :3], spheres[:, 3] = points, self.voxel_radius
            velocity, frames, k = self._matched(centroid, dt)
            matched.add(k)
            movers.append(Mover(spheres, velocity, frames))
            centroids.append(centroid)
        if seen_through is not None and dt is not None:
            for k, last in enumerate(self._movers):
                if k not in matched and len(movers) < MAX_MOVERS:
                    coasted = self._coast(last, dt, seen_through, behind_arm)
                    if coasted is not None:
                        movers.append(coasted)
                        centroids.append(self._centroids[k] + last.velocity * dt)
            self._keep_trace(seen_through, arm)
        self._movers, self._centroids, self._t = movers, centroids, float(t)

    def _coast(self, last: Mover, dt: float, seen_through, behind_arm) -> Mover | None:
        """`last` moved on by dt s at its velocity, or None where it is taken to have
        stopped (slower than COAST_SPEED), with behind_arm where none of it would now lie
        behind the arm, where this frame sees through where it would be (COAST_GONE) or
        where it has moved on unseen for COAST_TIME; where it was and where it is taken to
        be now join the trace."""
        if last.frames < 2 or np.linalg.norm(last.velocity) < COAST_SPEED:
            return None
        spheres = last.spheres.copy()
        spheres[:, :3] += last.velocity * dt
        if behind_arm is not None and not behind_arm(spheres[:, :3]).any():
            return None
        if not last.unseen_for:  # last seen in the frame before: where it may have stopped
            self._add_trace(last.spheres, last, 0.0)
        if last.unseen_for + dt > COAST_TIME:
            return None
        if seen_through(spheres[:, :3]).mean() >= COAST_GONE:  # seen where it would be: gone
            return None
        self._add_trace(spheres, last, last.unseen_for + dt)
        return Mover(spheres, last.velocity, last.frames, last.unseen_for + dt)

    def _add_trace(self, spheres: np.ndarray, mover: Mover, unseen_for: float) -> None:
        """Add spheres (M, 4) of `mover` after unseen_for s unseen, grown as the check grows
        a mover's by then (MoverPrediction: margin + error share x speed x time)."""
        grown = spheres.copy()
        speed = float(np.linalg.norm(mover.velocity))
        p = self.prediction
        grown[:, 3] += p.margin + p.error_share * speed * unseen_for
        self._trace = np.vstack([self._trace, grown])[-MAX_TRACE:]

    def _keep_trace(self, seen_through, arm: np.ndarray | None) -> None:
        """Drop the trace's spheres that this frame sees through or that the arm holds."""
        if not len(self._trace):
            return
        keep = ~seen_through(self._trace[:, :3])
        if arm is not None and len(arm):
            gap = np.linalg.norm(self._trace[:, None, :3] - arm[None, :, :3], axis=2)
            keep &= ~np.any(gap < arm[None, :, 3], axis=1)
        self._trace = self._trace[keep]

    def _matched(self, centroid: np.ndarray, dt: float | None) -> tuple[np.ndarray, int, int]:
        """The velocity and frame count of the mover at centroid (3,) and the index of the
        last frame's mover it continues (-1: none): the last frame's nearest within
        MATCH_GATE, moved on; a new one (no velocity) otherwise."""
        if dt is None or not self._centroids:
            return np.zeros(3), 1, -1
        gaps = [float(np.linalg.norm(centroid - c)) for c in self._centroids]
        k = int(np.argmin(gaps))
        measured = (centroid - self._centroids[k]) / dt
        if gaps[k] > MATCH_GATE or np.linalg.norm(measured) > MAX_SPEED:
            return np.zeros(3), 1, -1
        last = self._movers[k]
        if last.frames == 1:
            return measured, 2, k
        return SMOOTHING * measured + (1 - SMOOTHING) * last.velocity, last.frames + 1, k

    def movers(self) -> list[Mover]:
        return list(self._movers)

    def trace(self) -> np.ndarray:
        """(K, 4) spheres where movers went unseen and may have stopped: obstacles at rest
        (the loop adds them to the map's voxels)."""
        return self._trace.copy()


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
    if mover.frames > 1:  # the estimate's error grows with the time it has not been seen
        speed = float(np.linalg.norm(mover.velocity))
        shift = times[:, None] * mover.velocity[None, :]
        ahead = times + mover.unseen_for
        return shift, prediction.margin + prediction.error_share * speed * ahead
    return np.zeros((len(times), 3)), prediction.margin + prediction.new_speed * times
