"""Time parameterisation of a verified joint path: the same geometry, rest to rest, within
the Panda's velocity, acceleration and jerk limits (times a safety factor) as the robot
measures them, by finite differences of the commanded positions at 1 kHz.

1. The path: a clamped cubic spline through the waypoints, over the planner's own time
   (it passes through every waypoint exactly and is C2, so joint accelerations are
   continuous along it).
2. The fastest rest-to-rest speed along it under the velocity and acceleration limits:
   the backward (controllable sets) and forward (greedy) passes of TOPP-RA (Pham & Pham,
   2018) on a grid of the knots and their midpoints, each step a closed form in numba.
3. Jerk: the path parameter's profile is smoothed twice with a box of `smoothing` s (the
   geometry is untouched: only when each point is reached changes), which bounds its
   third derivative and leaves it at rest at both ends.
4. The check a robot makes: finite differences at 1 kHz; where any ratio exceeds 1 the
   whole profile is slowed down uniformly and checked again.

Why not the toppra package (its TOPP-RA): importing it takes 1.5 s (matplotlib.pyplot and
scipy.interpolate), most of a plan --depth process; scripts/benchmarks/bench_timing.py measures this
module against toppra's optimum. Pure numpy/numba; no I/O.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from cfplan.core.jit import kernel
from cfplan.errors import CfplanError
from cfplan.robot.kinematics import ee_position
from cfplan.robot.panda import (
    COMMAND_RATE,
    DATASHEET_Q_LOWER,
    DATASHEET_Q_UPPER,
    MAX_ACCELERATION,
    MAX_JERK,
    MAX_VELOCITY,
)

MAX_STRETCHES = 12  # slow-downs tried before a profile is given up as unfit
# of them local (only round the samples that broke a limit), then uniform; measured in
# scripts/benchmarks/bench_timing.py: 2 passes, p50 within 1.12 x the optimum in 8 ms
LOCAL_PASSES = 2


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits (7,): velocity rad/s, acceleration rad/s^2, jerk rad/s^3."""

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray

    @staticmethod
    def datasheet(scale: float = 1.0) -> JointLimits:
        """The Panda's datasheet limits times scale (robot.limit_scale)."""
        return JointLimits(MAX_VELOCITY * scale, MAX_ACCELERATION * scale, MAX_JERK * scale)


@dataclass(frozen=True)
class Trajectory:
    """A timed joint trajectory sampled at `rate` Hz: t (N,) s, q, qd, qdd (N, 7) (rad,
    rad/s, rad/s^2); it starts and ends at rest. ratios (3, 7): each joint's worst |q-dot|,
    |q-ddot| and |jerk| over the datasheet's limit, from finite differences at 1 kHz (the
    robot's own test: <= 1 passes). seconds: the time it took to compute."""

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    rate: float
    ratios: np.ndarray
    seconds: float

    @property
    def duration(self) -> float:
        return float(self.t[-1])

    @property
    def worst_ratio(self) -> float:
        return float(self.ratios.max())

    def summary(self) -> dict:
        names = ("velocity", "acceleration", "jerk")
        return {
            "duration_s": self.duration,
            "rate_hz": self.rate,
            "worst_limit_ratio": self.worst_ratio,
            "limit_ratio_per_joint": {
                name: [round(float(r), 4) for r in row]
                for name, row in zip(names, self.ratios, strict=True)
            },
            "timing_s": self.seconds,
        }


def retime(
    q_path: np.ndarray,
    s_path: np.ndarray,
    limits: JointLimits,
    rate: float,
    smoothing: float = 0.01,
) -> Trajectory:
    """The trajectory along the waypoints q_path (T, 7), reached at the planner's times
    s_path (T,) (increasing where the arm moves), within `limits`, sampled at `rate` Hz."""
    t0 = time.perf_counter()
    _, points = _moving_waypoints(np.asarray(q_path, float), np.asarray(s_path, float))
    # arc length in joint space: the path's own parameter, |dq/ds| = 1 along it
    knots = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))]
    if len(knots) < 2:  # nothing moves: at rest where it is
        q = points[:1]
        zeros = np.zeros_like(q)
        return Trajectory(np.zeros(1), q, zeros, zeros, rate, np.zeros((3, 7)), 0.0)
    second = _spline_second_derivatives(knots, points)
    grid = np.sort(np.r_[knots, 0.5 * (knots[1:] + knots[:-1])])
    d1, d2 = _spline_derivatives(knots, points, second, grid)
    dt = 1.0 / COMMAND_RATE
    window = max(1, round(smoothing / dt))
    slower = np.ones(len(grid))  # per grid point: the share of its speed cap kept
    stretch = 1.0
    for attempt in range(MAX_STRETCHES):
        x = _fastest_profile(grid, d1, d2, limits.velocity, limits.acceleration, slower)
        s = _sample_profile(grid, np.sqrt(x) / stretch, dt, window)
        q = _spline_values(knots, points, second, s)
        excess = _excess(q, dt, limits)  # (N,) per sample: the slow-down it needs, >= 1
        if excess.max() <= 1.0:
            break
        if attempt < LOCAL_PASSES:  # first slow down where the limits are broken
            bad = excess > 1.0
            where = np.searchsorted(grid, s[bad])
            keep = 1.0 / (excess[bad] * 1.01) ** 2
            for offset in (-2, -1, 0, 1):  # the grid points round each broken sample
                np.minimum.at(slower, np.clip(where + offset, 0, len(grid) - 1), keep)
        else:  # then everywhere
            stretch *= excess.max() * 1.002
    ratios = _ratios(q, dt, JointLimits.datasheet())
    t_out, q_out, qd_out, qdd_out = _resample(knots, points, second, s, dt, rate)
    return Trajectory(t_out, q_out, qd_out, qdd_out, rate, ratios, time.perf_counter() - t0)


def finite_difference_ratios(t: np.ndarray, q: np.ndarray, limits: JointLimits) -> np.ndarray:
    """(3, 7) worst |v|, |a|, |j| over the limits, by finite differences of positions q
    (N, 7) sampled at times t (N,), counting the rest before the first sample and after
    the last (as a robot that holds still there sees it)."""
    dt = np.diff(t)
    if len(dt) == 0:
        return np.zeros((3, 7))
    if np.ptp(dt) > 1e-9 * max(dt.max(), 1.0):
        raise ValueError("samples must be evenly spaced in time")
    return _ratios(q, float(dt[0]), limits)


def _moving_waypoints(q: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The waypoints where the arm moved (more than 1e-9 rad since the one before), with
    their times."""
    moved = (np.abs(np.diff(q, axis=0)).max(axis=1) > 1e-9) & (np.diff(s) > 0)
    keep = np.r_[0, np.flatnonzero(moved) + 1]
    return s[keep], q[keep]


def _excess(q: np.ndarray, dt: float, limits: JointLimits) -> np.ndarray:
    """(N,) per sample of q (N, 7): the factor by which time must stretch there for every
    limit to hold (velocity ratio, the square root of the acceleration's, the cube root of
    the jerk's; at least 1), finite differences at rest around."""
    v, a, j = _differences(q, dt)
    need = np.ones(len(q))
    for values, limit, root in ((v, limits.velocity, 1), (a, limits.acceleration, 2)):
        per = (np.abs(values) / limit).max(axis=1) ** (1.0 / root)
        need = np.maximum(need, _on_samples(per, len(q)))
    per = np.cbrt((np.abs(j) / limits.jerk).max(axis=1))
    return np.maximum(need, _on_samples(per, len(q)))


def _on_samples(per: np.ndarray, n: int) -> np.ndarray:
    """A difference series (longer than n by the rest padding) mapped onto the n samples."""
    pad = (len(per) - n) // 2
    out = per[pad : pad + n].copy()
    out[0] = max(out[0], per[: pad + 1].max())
    out[-1] = max(out[-1], per[pad + n - 1 :].max())
    return out


def _differences(q: np.ndarray, dt: float):
    """Velocity, acceleration and jerk of positions q (N, 7) by finite differences every dt,
    with the robot at rest for three samples before and after (as it holds still there)."""
    held = np.vstack([q[:1], q[:1], q[:1], q, q[-1:], q[-1:], q[-1:]])
    v = np.diff(held, axis=0) / dt
    a = np.diff(v, axis=0) / dt
    return v, a, np.diff(a, axis=0) / dt


def _ratios(q: np.ndarray, dt: float, limits: JointLimits) -> np.ndarray:
    v, a, j = _differences(q, dt)
    return np.stack(
        [
            np.abs(v).max(axis=0) / limits.velocity,
            np.abs(a).max(axis=0) / limits.acceleration,
            np.abs(j).max(axis=0) / limits.jerk,
        ]
    )


def _no_interior_stops(sd: np.ndarray) -> np.ndarray:
    """Path speeds (G,) with no stop inside the path: the forward pass can clip a grid point
    next to the end to rest (the discrete problem then says "stop one point early"), and two
    neighbouring points at rest take forever between them. Such a point moves at half its
    faster neighbour's speed; the limit check after sampling slows down what that breaks."""
    stops = np.flatnonzero(sd[1:-1] <= 0.0) + 1
    if not len(stops):
        return sd
    sd = sd.copy()
    floor = 1e-6 * max(float(sd.max()), 1e-12)
    for k in stops:
        sd[k] = max(0.5 * max(sd[k - 1], sd[k + 1]), floor)
    return sd


def _sample_profile(grid: np.ndarray, sd: np.ndarray, dt: float, window: int) -> np.ndarray:
    """s(t) every dt along the grid at path speeds sd (constant path acceleration between
    grid points), then twice averaged over `window` samples, at rest before and after."""
    sd = _no_interior_stops(sd)
    ds = np.diff(grid)
    seg = 2.0 * ds / np.maximum(sd[:-1] + sd[1:], 1e-12)
    starts = np.r_[0.0, np.cumsum(seg)]
    ts = np.arange(0.0, starts[-1] + dt, dt)
    k = np.clip(np.searchsorted(starts, ts, side="right") - 1, 0, len(seg) - 1)
    tau = np.minimum(ts - starts[k], seg[k])
    acc = (sd[k + 1] - sd[k]) / seg[k]
    s = np.minimum(grid[k] + sd[k] * tau + 0.5 * acc * tau**2, grid[-1])
    s[-1] = grid[-1]
    box = np.ones(window) / window
    padded = np.r_[np.full(2 * window, grid[0]), s, np.full(2 * window, grid[-1])]
    smooth = np.convolve(np.convolve(padded, box, "valid"), box, "valid")
    smooth[0], smooth[-1] = grid[0], grid[-1]
    return smooth


def _resample(knots, points, second, s: np.ndarray, dt: float, rate: float):
    """t, q, qd, qdd at `rate` Hz from the 1 kHz path parameter s; derivatives by the
    chain rule from s's own finite differences."""
    t = np.arange(len(s)) * dt
    sd = np.gradient(s, dt)
    sdd = np.gradient(sd, dt)
    sd[0] = sd[-1] = sdd[0] = sdd[-1] = 0.0
    # whole periods of the output rate, at rest at the end once the profile has arrived
    t_out = np.arange(int(np.ceil(t[-1] * rate - 1e-9)) + 1) / rate
    s_out = np.interp(t_out, t, s)
    sd_out, sdd_out = np.interp(t_out, t, sd), np.interp(t_out, t, sdd)
    sd_out[[0, -1]] = sdd_out[[0, -1]] = 0.0  # the profile is padded with rest at both ends
    q = _spline_values(knots, points, second, s_out)
    d1, d2 = _spline_derivatives(knots, points, second, s_out)
    qd = d1 * sd_out[:, None]
    qdd = d2 * sd_out[:, None] ** 2 + d1 * sdd_out[:, None]
    return t_out, q, qd, qdd


def _spline_second_derivatives(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """M (n, 7): the second derivatives at the knots x (n,) of the natural cubic spline
    through y (n, 7)."""
    return _natural_moments(np.ascontiguousarray(x), np.ascontiguousarray(y))


@kernel
def _natural_moments(x, y):
    n, d = y.shape
    h = np.diff(x)
    lower, diag, upper = np.zeros(n), np.zeros(n), np.zeros(n)
    rhs = np.zeros((n, d))
    diag[0] = diag[n - 1] = 1.0  # natural ends: no curvature there
    for i in range(1, n - 1):
        lower[i], diag[i], upper[i] = h[i - 1], 2.0 * (h[i - 1] + h[i]), h[i]
        rhs[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1])
    for i in range(1, n):  # Thomas algorithm: eliminate below the diagonal
        w = lower[i] / diag[i - 1]
        diag[i] -= w * upper[i - 1]
        rhs[i] -= w * rhs[i - 1]
    m = np.zeros((n, d))
    m[n - 1] = rhs[n - 1] / diag[n - 1]
    for i in range(n - 2, -1, -1):
        m[i] = (rhs[i] - upper[i] * m[i + 1]) / diag[i]
    return m


def _segment(x: np.ndarray, s: np.ndarray):
    i = np.clip(np.searchsorted(x, s, side="right") - 1, 0, len(x) - 2)
    h = x[i + 1] - x[i]
    a, b = (x[i + 1] - s) / h, (s - x[i]) / h  # weights of the segment's two ends
    return i, h[:, None], a[:, None], b[:, None]


def _spline_values(x, y, m, s: np.ndarray) -> np.ndarray:
    i, h, a, b = _segment(x, s)
    return a * y[i] + b * y[i + 1] + ((a**3 - a) * m[i] + (b**3 - b) * m[i + 1]) * h**2 / 6.0


def _spline_derivatives(x, y, m, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """First and second derivatives (N, 7) of the spline at s (N,)."""
    i, h, a, b = _segment(x, s)
    d1 = (y[i + 1] - y[i]) / h + ((1 - 3 * a**2) * m[i] + (3 * b**2 - 1) * m[i + 1]) * h / 6.0
    d2 = a * m[i] + b * m[i + 1]
    return d1, d2


def _fastest_profile(grid, d1, d2, vmax, amax, slower=None) -> np.ndarray:
    """x = (ds/dt)^2 (G,) at the grid: TOPP-RA's backward pass (the largest speed from which
    the end can still be reached at rest) and forward pass (accelerate as hard as the
    limits let while staying there), with the start and end at rest. slower (G,): a share
    (<= 1) of each grid point's speed^2 cap to keep, where sampling found a limit broken."""
    return _topp(
        np.ascontiguousarray(grid),
        np.ascontiguousarray(d1),
        np.ascontiguousarray(d2),
        np.asarray(vmax, np.float64),
        np.asarray(amax, np.float64),
        np.ones(len(grid)) if slower is None else np.ascontiguousarray(slower, np.float64),
    )


@kernel
def _accel_bounds(x, d1, d2, amax):
    """(lowest, highest) path acceleration at speed^2 x where every joint's
    |d1 u + d2 x| <= amax."""
    lo, hi = -1e30, 1e30
    for j in range(d1.shape[0]):
        if abs(d1[j]) < 1e-9:
            continue
        a = (amax[j] - d2[j] * x) / d1[j]
        b = (-amax[j] - d2[j] * x) / d1[j]
        lo, hi = max(lo, min(a, b)), min(hi, max(a, b))
    return lo, hi


@kernel
def _speed_cap(d1, d2, vmax, amax):
    """The largest x at which the velocity limits hold and some path acceleration keeps
    every joint within its acceleration limit (bisection: the feasible set is [0, cap])."""
    cap = 1e12
    for j in range(d1.shape[0]):
        if abs(d1[j]) > 1e-12:
            cap = min(cap, (vmax[j] / d1[j]) ** 2)
        if abs(d1[j]) < 1e-9 and abs(d2[j]) > 1e-12:
            cap = min(cap, amax[j] / abs(d2[j]))
    lo_b, hi_b = _accel_bounds(cap, d1, d2, amax)
    if lo_b <= hi_b:
        return cap
    low, high = 0.0, cap
    for _ in range(60):
        mid = 0.5 * (low + high)
        lo_b, hi_b = _accel_bounds(mid, d1, d2, amax)
        if lo_b <= hi_b:
            low = mid
        else:
            high = mid
    return low


@kernel
def _topp(grid, d1, d2, vmax, amax, slower):
    n = grid.shape[0]
    cap = np.empty(n)
    for i in range(n):
        cap[i] = _speed_cap(d1[i], d2[i], vmax, amax) * slower[i]
    cap[0] = cap[n - 1] = 0.0
    reach = cap.copy()  # backward: the largest x_i from which x_{i+1} <= reach[i+1] holds
    for i in range(n - 2, -1, -1):
        delta = grid[i + 1] - grid[i]
        low, high = 0.0, cap[i]
        for _ in range(60):  # x + 2 delta u_min(x) <= reach[i+1]: convex in x
            mid = 0.5 * (low + high)
            lo_b, hi_b = _accel_bounds(mid, d1[i], d2[i], amax)
            if lo_b <= hi_b and mid + 2.0 * delta * lo_b <= reach[i + 1]:
                low = mid
            else:
                high = mid
        lo_b, hi_b = _accel_bounds(high, d1[i], d2[i], amax)
        ok = lo_b <= hi_b and high + 2.0 * delta * lo_b <= reach[i + 1]
        reach[i] = high if ok else low
    x = np.zeros(n)
    for i in range(n - 1):  # forward: as fast as the limits and the reachable sets allow
        delta = grid[i + 1] - grid[i]
        lo_b, hi_b = _accel_bounds(x[i], d1[i], d2[i], amax)
        x[i + 1] = max(0.0, min(x[i] + 2.0 * delta * hi_b, reach[i + 1]))
    return x


def within_joint_limits(q: np.ndarray, margin: float = 0.0) -> tuple[bool, str]:
    """(True, '') if every sample of q (N, 7) keeps `margin` rad inside the datasheet's
    position limits, else (False, which joint and where)."""
    lo, hi = DATASHEET_Q_LOWER + margin, DATASHEET_Q_UPPER - margin
    bad = (q < lo) | (q > hi)
    if not bad.any():
        return True, ""
    k, j = np.argwhere(bad)[0]
    return False, f"joint {j + 1} reaches {q[k, j]:.4f} rad, beyond [{lo[j]:.4f}, {hi[j]:.4f}]"


def ee_path(q: np.ndarray) -> np.ndarray:
    """The end-effector point (N, 3) at each joint sample q (N, 7)."""
    return np.array([ee_position(row) for row in np.asarray(q, float)]).reshape(-1, 3)


def limit_problem(trajectory: Trajectory) -> str:
    """Why a robot would refuse the trajectory ('' if it would not): a joint beyond the
    datasheet's position limits, or a limit ratio above 1."""
    inside, where = within_joint_limits(trajectory.q)
    if not inside:
        return where
    if trajectory.worst_ratio > 1.0:
        j = int(np.argmax(trajectory.ratios.max(axis=0)))
        return f"joint {j + 1} needs {trajectory.ratios[:, j].max():.2f} x its datasheet limit"
    return ""


def output_rate(rate, control_dt: float) -> float:
    """The rate (Hz) a trajectory is sampled at: as given (1..COMMAND_RATE), else the
    planner's own (1 / control_dt); CfplanError otherwise."""
    if rate is None:
        return 1.0 / control_dt
    if isinstance(rate, bool) or not isinstance(rate, int | float) or not 1 <= rate <= COMMAND_RATE:
        raise CfplanError(f"--rate must lie in 1..{COMMAND_RATE:g} Hz, got {rate!r}")
    return float(rate)
