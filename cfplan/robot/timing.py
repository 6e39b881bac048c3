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
# of them local (only round the samples that broke a limit, compounding), then uniform;
# measured in docs/studies/retiming.md: 3 passes, p95 within 1.34 x the optimum
LOCAL_PASSES = 3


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
    d1, d2 = _path_derivatives(knots, points, second, grid)
    dt = 1.0 / COMMAND_RATE
    window = max(1, round(smoothing / dt))
    caps = _speed_caps(d1, d2, limits.velocity, limits.acceleration)
    slower = np.ones(len(grid))  # per grid point: the share of its speed cap kept
    stretch = 1.0
    for attempt in range(MAX_STRETCHES):
        x = _forward_backward(grid, d1, d2, limits.acceleration, caps * slower)
        s = _sample_profile(grid, np.sqrt(x) / stretch, dt, window)
        q = _path_values(knots, points, second, s)
        excess, worst = _sample_excess(q, dt, limits.velocity, limits.acceleration, limits.jerk)
        if excess.max() <= 1.0:
            break
        if attempt < LOCAL_PASSES:  # first slow down where the limits are broken
            slower *= _local_slowdown(grid, s, excess)
        else:  # then everywhere
            stretch *= excess.max() * 1.002
    datasheet = JointLimits.datasheet()
    ratios = worst / np.stack([datasheet.velocity, datasheet.acceleration, datasheet.jerk])
    t_out, q_out, qd_out, qdd_out = _resample(knots, points, second, s, dt, rate, q)
    return Trajectory(t_out, q_out, qd_out, qdd_out, rate, ratios, time.perf_counter() - t0)


@kernel
def _local_slowdown(grid, s, excess):
    """(G,) the factor on each grid point's speed^2 cap that the samples round it ask for:
    a sample at path position s that needs its time stretched by e lowers the caps of the
    grid points round it by 1 / e^2 (speed^2 scales so), compounding over passes (a point
    slowed once and still too fast is slowed again)."""
    g = grid.shape[0]
    need = np.ones(g)
    for k in range(s.shape[0]):
        if excess[k] <= 1.0:
            continue
        where = np.searchsorted(grid, s[k])
        for offset in range(-2, 2):  # the grid points round each broken sample
            i = min(max(where + offset, 0), g - 1)
            need[i] = max(need[i], excess[k] * 1.01)
    return 1.0 / need**2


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


@kernel(error_model="numpy")  # no zero-division checks: they stop vectorising
def _sample_excess(q, dt, vmax, amax, jmax):
    """need (N,) per sample of q (N, 7): the factor by which time must stretch there for
    every limit to hold (the velocity ratio, the square root of the acceleration's, the cube
    root of the jerk's; at least 1); and worst (3, 7): each joint's largest |velocity|,
    |acceleration| and |jerk|. Finite differences with the robot at rest for three samples
    before and after (as _differences takes them), each counted on the sample it ends on."""
    n, d = q.shape
    ratio = np.zeros((3, n))
    worst = np.zeros((3, d))
    held = np.empty(n + 6)
    v, a, jerk = np.empty(n + 5), np.empty(n + 4), np.empty(n + 3)
    inv = 1.0 / dt
    for j in range(d):  # one joint at a time: plain loops over arrays, which vectorise
        held[:3], held[n + 3 :] = q[0, j], q[n - 1, j]
        for m in range(n):
            held[m + 3] = q[m, j]
        for m in range(n + 5):
            v[m] = (held[m + 1] - held[m]) * inv
        for m in range(n + 4):
            a[m] = (v[m + 1] - v[m]) * inv
        for m in range(n + 3):
            jerk[m] = abs((a[m + 1] - a[m]) * inv)
        top_v, top_a, top_j = 0.0, 0.0, 0.0
        for k in range(n):  # v and a from held sample k + 2 on end on sample k; jerk k + 1
            speed, accel = abs(v[k + 2]), abs(a[k + 2])
            ratio[0, k] = max(ratio[0, k], speed / vmax[j])
            ratio[1, k] = max(ratio[1, k], accel / amax[j])
            ratio[2, k] = max(ratio[2, k], jerk[k + 1] / jmax[j])
            top_v, top_a, top_j = max(top_v, speed), max(top_a, accel), max(top_j, jerk[k + 1])
        last = jerk[n + 1]  # the jerk of coming to rest after the last sample
        ratio[2, n - 1] = max(ratio[2, n - 1], last / jmax[j])
        worst[0, j], worst[1, j], worst[2, j] = top_v, top_a, max(top_j, last)
    need = np.empty(n)
    for k in range(n):
        need[k] = max(1.0, ratio[0, k])
        if ratio[1, k] > 1.0:  # the roots only where they matter (cbrt costs ~40 ns)
            need[k] = max(need[k], np.sqrt(ratio[1, k]))
        if ratio[2, k] > 1.0:
            need[k] = max(need[k], np.cbrt(ratio[2, k]))
    return need, worst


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
    count = len(np.arange(0.0, starts[-1] + dt, dt))  # the samples np.arange would give
    return _integrate_and_smooth(grid, sd, seg, starts, dt, count, window)


@kernel
def _integrate_and_smooth(grid, sd, seg, starts, dt, count, window):
    s = np.empty(count + 4 * window)  # padded with rest: 2 windows before, 2 after
    s[: 2 * window] = grid[0]
    s[2 * window + count :] = grid[-1]
    k, last = 0, seg.shape[0] - 1
    for i in range(count):
        t = i * dt
        while k < last and starts[k + 1] <= t:
            k += 1
        tau = min(t - starts[k], seg[k])
        acc = (sd[k + 1] - sd[k]) / seg[k]
        s[2 * window + i] = min(grid[k] + sd[k] * tau + 0.5 * acc * tau * tau, grid[-1])
    s[2 * window + count - 1] = grid[-1]
    once = _box_mean(s, window)
    smooth = _box_mean(once, window)
    smooth[0], smooth[-1] = grid[0], grid[-1]
    return smooth


@kernel
def _box_mean(x, window):
    """The means of x over each run of `window` samples (np.convolve's 'valid' part)."""
    out = np.empty(x.shape[0] - window + 1)
    for i in range(out.shape[0]):
        total = 0.0
        for m in range(window):
            total += x[i + m]
        out[i] = total / window
    return out


def _resample(knots, points, second, s: np.ndarray, dt: float, rate: float, q_s=None):
    """t, q, qd, qdd at `rate` Hz from the 1 kHz path parameter s (q_s (N, 7): the path
    there, if already known); derivatives by the chain rule from s's own finite
    differences."""
    t = np.arange(len(s)) * dt
    sd = np.gradient(s, dt)
    sdd = np.gradient(sd, dt)
    sd[0] = sd[-1] = sdd[0] = sdd[-1] = 0.0
    # whole periods of the output rate, at rest at the end once the profile has arrived
    t_out = np.arange(int(np.ceil(t[-1] * rate - 1e-9)) + 1) / rate
    same = q_s is not None and len(t_out) == len(t) and np.allclose(t_out, t, rtol=0, atol=1e-12)
    if same:  # the output rate is the command rate: the samples are the ones checked
        s_out, sd_out, sdd_out = s, sd.copy(), sdd.copy()
    else:
        s_out = np.interp(t_out, t, s)
        sd_out, sdd_out = np.interp(t_out, t, sd), np.interp(t_out, t, sdd)
    sd_out[[0, -1]] = sdd_out[[0, -1]] = 0.0  # the profile is padded with rest at both ends
    q = q_s.copy() if same else _path_values(knots, points, second, s_out)
    d1, d2 = _path_derivatives(knots, points, second, s_out)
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


@kernel
def _path_values(x, y, m, s):
    """The spline (knots x (n,), values y (n, 7), moments m (n, 7)) at s (N,), walking the
    segments along s (the sampled profile is monotone: one pass, no search)."""
    return _walk_spline(x, y, m, s, 0)


@kernel
def _path_derivatives(x, y, m, s):
    """The spline's first and second derivatives (N, 7) at s (N,), as _path_values walks."""
    return _walk_spline(x, y, m, s, 1), _walk_spline(x, y, m, s, 2)


@kernel(error_model="numpy")  # no zero-division checks: they stop vectorising
def _walk_spline(x, y, m, s, order):
    n_knots = x.shape[0]
    out = np.empty((s.shape[0], y.shape[1]))
    i = 0
    for k in range(s.shape[0]):
        while i < n_knots - 2 and x[i + 1] <= s[k]:
            i += 1
        while i > 0 and x[i] > s[k]:
            i -= 1
        h = x[i + 1] - x[i]
        a, b = (x[i + 1] - s[k]) / h, (s[k] - x[i]) / h
        for j in range(y.shape[1]):
            if order == 0:
                cubic = (a * a * a - a) * m[i, j] + (b * b * b - b) * m[i + 1, j]
                out[k, j] = a * y[i, j] + b * y[i + 1, j] + cubic * (h * h) / 6.0
            elif order == 1:
                slope = (1 - 3 * (a * a)) * m[i, j] + (3 * (b * b) - 1) * m[i + 1, j]
                out[k, j] = (y[i + 1, j] - y[i, j]) / h + slope * h / 6.0
            else:
                out[k, j] = a * m[i, j] + b * m[i + 1, j]
    return out


def _speed_caps(d1, d2, vmax, amax) -> np.ndarray:
    """(G,) the largest speed^2 x = (ds/dt)^2 at each grid point at which the velocity
    limits hold and some path acceleration keeps every joint within its acceleration limit;
    d1, d2 (G, 7): the path's first and second derivatives there."""
    return _caps(
        np.ascontiguousarray(d1),
        np.ascontiguousarray(d2),
        np.asarray(vmax, np.float64),
        np.asarray(amax, np.float64),
    )


def _forward_backward(grid, d1, d2, amax, caps) -> np.ndarray:
    """x = (ds/dt)^2 (G,) at the grid: TOPP-RA's backward pass (the largest speed from which
    the end can still be reached at rest) and forward pass (accelerate as hard as the
    limits let while staying there), under the speed^2 caps (G,), at rest at both ends."""
    return _topp(
        np.ascontiguousarray(grid),
        np.ascontiguousarray(d1),
        np.ascontiguousarray(d2),
        np.asarray(amax, np.float64),
        np.ascontiguousarray(caps, np.float64),
    )


@kernel
def _accel_line(d1j, d2j, amaxj, lower):
    """The bound on the path acceleration u that joint j's |d1 u + d2 x| <= amax puts, as
    alpha + beta x: the lower bound if `lower`, else the upper."""
    top = (amaxj if (d1j > 0) != lower else -amaxj) / d1j
    return top, -d2j / d1j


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
def _caps(d1, d2, vmax, amax):
    g, d = d1.shape
    caps = np.empty(g)
    for i in range(g):
        cap = 1e12
        for j in range(d):
            if abs(d1[i, j]) > 1e-12:
                cap = min(cap, (vmax[j] / d1[i, j]) ** 2)
            if abs(d1[i, j]) < 1e-9 and abs(d2[i, j]) > 1e-12:
                cap = min(cap, amax[j] / abs(d2[i, j]))
        # some u exists while every joint's lower bound stays below every joint's upper
        # one: x = 0 always works (u = 0), so each crossing pair caps x
        for j in range(d):
            if abs(d1[i, j]) < 1e-9:
                continue
            a_lo, b_lo = _accel_line(d1[i, j], d2[i, j], amax[j], True)
            for k in range(d):
                if abs(d1[i, k]) < 1e-9:
                    continue
                a_hi, b_hi = _accel_line(d1[i, k], d2[i, k], amax[k], False)
                if b_lo - b_hi > 0.0:
                    cap = min(cap, (a_hi - a_lo) / (b_lo - b_hi))
        caps[i] = max(cap, 0.0)
    return caps


@kernel
def _topp(grid, d1, d2, amax, caps):
    n, d = d1.shape
    cap = caps.copy()
    cap[0] = cap[n - 1] = 0.0
    reach = cap.copy()  # backward: the largest x_i from which x_{i+1} <= reach[i+1] holds
    for i in range(n - 2, -1, -1):
        # x + 2 delta u_min(x) <= reach[i+1] with u_min the largest of the joints' lower
        # bounds (lines in x); x = 0 always holds, so each line with a rising left side
        # caps x: closed form, the same set a bisection finds
        two_delta = 2.0 * (grid[i + 1] - grid[i])
        best = cap[i]
        for j in range(d):
            if abs(d1[i, j]) < 1e-9:
                continue
            alpha, beta = _accel_line(d1[i, j], d2[i, j], amax[j], True)
            rise = 1.0 + two_delta * beta
            if rise > 0.0:
                best = min(best, (reach[i + 1] - two_delta * alpha) / rise)
        reach[i] = max(best, 0.0)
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
