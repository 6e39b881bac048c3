"""The steering field and the predictive agents: current vectors, circular field,
repulsion, attractor, and the batched look-ahead of the agents.

One module on purpose: numba caches each compiled kernel per source file and does not see
changes in kernels it calls from another file, so kernels that call each other live here.

All functions are numba-compiled kernels over plain arrays. Conventions: x, v, goal (3,)
metres and m/s in the base frame; u is the unit vector from the agent *towards* an obstacle
centre; d is the surface-to-surface clearance |o - x| - r_o - r_agent.

Force scale with voxel obstacles: summed over voxels, 1/d^2 laws grow with the number of
voxels in the shell (a wall 0.3 m away: sum 1/d^2 = 1,776 at 6 cm pitch, 6,302 at 3 cm).
So each law is applied as  gain * law(d_min) * (weighted mean direction), with weights
law(d_j) / sum_k law(d_k) over the spheres in the shell: the magnitude is that of the
nearest surface, the direction is the law-weighted average over the surface. A single
sphere gives exactly the textbook law; a surface gives nearly the same force at any voxel
pitch (tests/planner/test_field.py checks 2x pitch changes).
Gains are made dimensionless-ish with a reference distance d_ref (0.1 m by default):
the circular field accelerates by k_cf m/s^2 at d = d_ref, and the repulsion is Khatib's
APF with gain k_r * d_ref^3.
"""

from __future__ import annotations

import math
from collections import namedtuple

import numpy as np

from cfplan.core.grid import cells_within
from cfplan.core.jit import kernel

# Heuristic ids. The paper's 7 agents use, in order: HAD, goal, obstacle, goal-obstacle,
# velocity, random, random.
HAD, GOAL, OBSTACLE, GOAL_OBSTACLE, VELOCITY, RANDOM = 0, 1, 2, 3, 4, 5
DEFAULT_HEURISTICS = (HAD, GOAL, OBSTACLE, GOAL_OBSTACLE, VELOCITY, RANDOM, RANDOM)

# Layout of the `params` array shared by the kernels.
P_AGENT_RADIUS, P_VMAX, P_AMAX, P_DREF, P_DFLOOR, P_APPROACH, P_RMAX = 0, 1, 2, 3, 4, 5, 6
# The agent's radius at the goal: it grows back to P_AGENT_RADIUS over the approach distance.
P_GOAL_RADIUS = 7
N_PARAMS = 8

# Columns of an agent's gain row.
K_P, K_V, K_CF, K_MANIP, K_R = 0, 1, 2, 3, 4

_EPS = 1e-9

# Named argument bundles of the kernels (numba compiles named tuples like plain ones).
# One agent: heuristic id, gain row (5,), shell radius, random unit vector (3,), unscaled
# manipulability direction (3,).
Agent = namedtuple("Agent", ["heuristic", "gains", "r_d", "rand_vec", "manip"])
# Its obstacle memory: axes (N, 3), has_axis (N,), and whether newly met axes are frozen.
Memory = namedtuple("Memory", ["axes", "has_axis", "freeze"])
# Several agents: heuristics (A,), gains (A, 5), r_d (A,), rand_vecs (A, 3), manip (A, 3),
# owner (A,): the row of the shared memories (R, N, 3) / (R, N) each agent starts from.
Agents = namedtuple("Agents", ["heuristics", "gains", "r_d", "rand_vecs", "manip", "owner"])
Memories = namedtuple("Memories", ["axes", "has_axis"])
Horizon = namedtuple("Horizon", ["n_steps", "dt"])
# Prediction scoring: workspace box lo, hi (3,) and the cost weights (N_COST,).
Scoring = namedtuple("Scoring", ["ws_lo", "ws_hi", "weights"])


@kernel(inline="always")
def _norm(a):  # a: a (3,) array or a 3-tuple (numba compiles one kernel for each)
    return math.sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@kernel(inline="always")
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


# The axis choice on 3-tuples: it runs once per sphere an agent meets in each look-ahead,
# and the array form allocated a dozen small arrays per call. The same operations in the
# same order as the vector formulas they stand for, so the results are bit for bit those.
@kernel(inline="always")
def _tcross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel(inline="always")
def _tscale(a, s):
    """a / s."""
    return (a[0] / s, a[1] / s, a[2] / s)


@kernel
def _perpendicular(u):
    """A unit vector perpendicular to unit u (3-tuple), chosen deterministically."""
    ref = (0.0, 0.0, 1.0) if abs(u[2]) < 0.9 else (1.0, 0.0, 0.0)
    p = _tcross(u, ref)
    return _tscale(p, _norm(p))


@kernel
def any_perpendicular(u):
    """A unit vector perpendicular to unit u, chosen deterministically (ties broken by axis)."""
    p = _perpendicular((u[0], u[1], u[2]))
    return np.array([p[0], p[1], p[2]])


@kernel
def _project_perpendicular(a, u):
    dot = _dot(a, u)
    p = (a[0] - dot * u[0], a[1] - dot * u[1], a[2] - dot * u[2])
    n = _norm(p)
    if n < 1e-6:
        return _perpendicular(u)
    return _tscale(p, n)


@kernel
def project_perpendicular(a, u):
    """unit(a - (a.u) u): the part of a normal to unit u; any perpendicular if a is along u."""
    p = _project_perpendicular((a[0], a[1], a[2]), (u[0], u[1], u[2]))
    return np.array([p[0], p[1], p[2]])


@kernel(inline="always")
def _axis_from_current(c, u):
    """The rotation axis whose current at direction u is c (c = u x axis for c normal to u)."""
    axis = _tcross(c, u)
    return _tscale(axis, max(_norm(axis), _EPS))


@kernel
def _obstacle_direction(u, q, goal_dir):
    """Tangent pointing away from the nearest other obstacle (q: vector to it), normal to u;
    falls back to the goal direction without a neighbour."""
    if _norm(q) < _EPS:
        return goal_dir
    dot = _dot(u, q)
    t = (u[0] * dot - q[0], u[1] * dot - q[1], u[2] * dot - q[2])
    n = _norm(t)
    if n < 1e-6:
        return goal_dir
    return _tscale(t, n)


@kernel
def axis_for(heuristic, x, goal, u, topo, rand_vec):
    """new_axis on 3-tuples x, goal, u, rand_vec and the topology row topo (6,)."""
    q = (topo[0], topo[1], topo[2])
    o = (topo[3], topo[4], topo[5])
    dg = (goal[0] - x[0], goal[1] - x[1], goal[2] - x[2])
    gn = _norm(dg)
    ghat = _tscale(dg, gn) if gn > _EPS else _perpendicular(u)
    goal_dir = _project_perpendicular(ghat, u)
    if heuristic == HAD:
        s = _dot((o[0] - x[0], o[1] - x[1], o[2] - x[2]), ghat)
        e = (x[0] + s * ghat[0] - o[0], x[1] + s * ghat[1] - o[1], x[2] + s * ghat[2] - o[2])
        if _norm(e) < 1e-6:  # the straight line hits the centre: deterministic tie-break
            e = _perpendicular(ghat)
        axis = _tcross(e, ghat)
        n = _norm(axis)
        if n < _EPS:
            return _axis_from_current(goal_dir, u)
        return _tscale(axis, n)
    if heuristic == OBSTACLE:
        return _axis_from_current(_obstacle_direction(u, q, goal_dir), u)
    if heuristic == GOAL_OBSTACLE:
        t = _obstacle_direction(u, q, goal_dir)
        mixed = (goal_dir[0] + t[0], goal_dir[1] + t[1], goal_dir[2] + t[2])
        if _norm(mixed) < 1e-6:
            mixed = goal_dir
        return _axis_from_current(_project_perpendicular(mixed, u), u)
    # RANDOM
    axis = _tcross(ghat, rand_vec)
    n = _norm(axis)
    if n < 1e-6:
        return _axis_from_current(goal_dir, u)
    return _tscale(axis, n)


@kernel
def new_axis(heuristic, x, v, goal, u, topo, rand_vec):
    """Rotation axis (3,) an axis-based heuristic assigns to an obstacle on first meeting.

    u: unit direction agent -> sphere; topo (6,): vector from the sphere to the nearest
    sphere of another cluster, then the centroid of the sphere's own cluster; rand_vec: the
    agent's random unit vector. HAD decides the side from the cluster's centroid, so all
    voxels of one object send the agent round the same side. (v is not used.)"""
    a = axis_for(
        heuristic,
        (x[0], x[1], x[2]),
        (goal[0], goal[1], goal[2]),
        (u[0], u[1], u[2]),
        topo,
        (rand_vec[0], rand_vec[1], rand_vec[2]),
    )
    return np.array([a[0], a[1], a[2]])


@kernel(inline="always")
def _current(ux, uy, uz, has_axis, a0, a1, a2, p0, p1, p2):
    """The one current-vector formula, on scalars (the steering loop allocates nothing):
    unit(u x axis) with an axis, else unit(p - (p . u) u) for the preferred direction p;
    any perpendicular where that vanishes."""
    if has_axis:
        cx, cy, cz = uy * a2 - uz * a1, uz * a0 - ux * a2, ux * a1 - uy * a0
    else:
        pu = p0 * ux + p1 * uy + p2 * uz
        cx, cy, cz = p0 - pu * ux, p1 - pu * uy, p2 - pu * uz
    cn = math.sqrt(cx * cx + cy * cy + cz * cz)
    if cn < 1e-6:
        c = any_perpendicular(np.array([ux, uy, uz]))
        return c[0], c[1], c[2]
    return cx / cn, cy / cn, cz / cn


@kernel
def current_vector(heuristic, x, v, goal, u, axis, has_axis):
    """Unit current vector (3,) normal to u. With an axis (frozen on first meeting, or
    inherited from the real agent) it is unit(u x axis); the goal and velocity heuristics
    otherwise recompute theirs every step from the velocity or the goal direction."""
    pref = np.zeros(3)
    dg = goal - x
    if heuristic == VELOCITY and _norm(v) > 1e-6:
        pref = v / _norm(v)
    elif _norm(dg) >= _EPS:
        pref = dg / _norm(dg)
    cx, cy, cz = _current(
        u[0], u[1], u[2], has_axis, axis[0], axis[1], axis[2], pref[0], pref[1], pref[2]
    )
    return np.array([cx, cy, cz])


@kernel
def is_axis_based(heuristic):
    return heuristic in (HAD, OBSTACLE, GOAL_OBSTACLE, RANDOM)


@kernel
def attractor(g0, g1, g2, v, k_p, k_v, v_max):
    """Velocity-limited attractor k_v (v_des - v) (3,), v_des = (k_p/k_v)(goal - x) with
    goal - x = (g0, g1, g2), |v_des| <= v_max."""
    kk = k_p / k_v
    d0, d1, d2 = kk * g0, kk * g1, kk * g2
    s = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if s > v_max:
        f = v_max / s
        d0, d1, d2 = d0 * f, d1 * f, d2 * f
    acc = np.empty(3)
    acc[0], acc[1], acc[2] = k_v * (d0 - v[0]), k_v * (d1 - v[1]), k_v * (d2 - v[2])
    return acc


@kernel
def repulsion_law(d, r_d):
    """Khatib's APF magnitude (1/d - 1/r_d) / d^2 for d < r_d, else 0."""
    if d >= r_d:
        return 0.0
    return (1.0 / d - 1.0 / r_d) / (d * d)


@kernel
def approach_fade(dist_goal, approach):
    """Weight in [0, 1] of the obstacle terms at dist_goal from the goal: 1 beyond the
    approach distance, 0 within a quarter of it, a smooth square ramp between."""
    if approach <= 0.0:
        return 1.0
    return min(1.0, max(0.0, (dist_goal - 0.25 * approach) / (0.75 * approach))) ** 2


CULL_MARGIN = 1e-6  # m: far above the rounding of grid cells and distances


@kernel(inline="always")
def _box_gap(c, lo, size):
    """Squared distance from coordinate c to the interval [lo, lo + size]."""
    if c < lo:
        return (lo - c) ** 2
    if c > lo + size:
        return (c - lo - size) ** 2
    return 0.0


@kernel
def steering(x, v, goal, agent, memory, obstacles, params):
    """Acceleration (3,) of one agent and its clearance to the nearest sphere (capped at r_d).

    agent: Agent (gains k (5,): k_p, k_v, k_cf, k_manip, k_r). memory: Memory, the agent's
    obstacle memory; with memory.freeze, axis-based heuristics store the axis of each
    sphere they meet for the first time. obstacles: ObstacleSet.kernel_args(), the spheres
    and their culling grid (see obstacles.py; topology (N, 6): see new_axis)."""
    heuristic, k, r_d, rand_vec, manip = agent
    axes, has_axis, freeze = memory
    centres, radii, topology, cell_start, cell_order, grid_lo, dims, cell_size = obstacles
    agent_r, v_max, a_max = params[P_AGENT_RADIUS], params[P_VMAX], params[P_AMAX]
    d_ref, d_floor = params[P_DREF], params[P_DFLOOR]
    g0, g1, g2 = goal[0] - x[0], goal[1] - x[1], goal[2] - x[2]
    dist_goal = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
    acc = attractor(g0, g1, g2, v, k[K_P], k[K_V], v_max)
    # A pre-grasp goal a few cm from a board must stay reachable: the agent shrinks to the
    # goal's own clearance as it comes within the approach distance (the arm's sphere model,
    # not this radius, keeps the hand off the board).
    approach = params[P_APPROACH]
    if approach > 0.0 and dist_goal < approach:
        goal_r = params[P_GOAL_RADIUS]
        agent_r = goal_r + (agent_r - goal_r) * (dist_goal / approach)
    speed = _norm(v)
    if speed > 1e-6:
        w0, w1, w2 = v[0] / speed, v[1] / speed, v[2] / speed
    elif dist_goal > _EPS:
        w0, w1, w2 = g0 / dist_goal, g1 / dist_goal, g2 / dist_goal
    else:
        w0 = w1 = w2 = 0.0
    # The direction the goal and velocity heuristics project (recomputed every step).
    if heuristic == VELOCITY and speed > 1e-6:
        p0, p1, p2 = w0, w1, w2
    elif dist_goal > _EPS:
        p0, p1, p2 = g0 / dist_goal, g1 / dist_goal, g2 / dist_goal
    else:
        p0, p1, p2 = w0, w1, w2
    # Scalars in the loop below: numba allocates every small array, and this loop runs
    # agents x steps x nearby spheres times per tick.
    scx = scy = scz = 0.0
    srx = sry = srz = 0.0
    w_cf, w_r = 0.0, 0.0
    dmin_cf, clearance = r_d, r_d
    reach = r_d + agent_r + params[P_RMAX]
    lo0, lo1, lo2, hi0, hi1, hi2 = cells_within(x, reach, grid_lo, dims, cell_size)
    axis_based = is_axis_based(heuristic)
    x0, x1, x2 = x[0], x[1], x[2]
    xt, gt = (x0, x1, x2), (goal[0], goal[1], goal[2])
    rt = (rand_vec[0], rand_vec[1], rand_vec[2])
    # Exact culling, so that results stay bit for bit those of the plain cube of cells:
    # a cell whose box lies beyond reach (plus a rounding margin) holds only spheres with
    # d >= r_d, which add nothing below, and so does a centre beyond r_d + radius + agent_r.
    cull = (reach + CULL_MARGIN) ** 2
    shell = r_d + agent_r + CULL_MARGIN
    for ix in range(lo0, hi0 + 1):
        gx = _box_gap(x0, grid_lo[0] + ix * cell_size, cell_size)
        for iy in range(lo1, hi1 + 1):
            gxy = gx + _box_gap(x1, grid_lo[1] + iy * cell_size, cell_size)
            if gxy > cull:
                continue
            for iz in range(lo2, hi2 + 1):
                if gxy + _box_gap(x2, grid_lo[2] + iz * cell_size, cell_size) > cull:
                    continue
                cell = (ix * dims[1] + iy) * dims[2] + iz
                for slot in range(cell_start[cell], cell_start[cell + 1]):
                    j = cell_order[slot]
                    dx, dy, dz = centres[j, 0] - x0, centres[j, 1] - x1, centres[j, 2] - x2
                    dc2 = dx * dx + dy * dy + dz * dz
                    if dc2 > (shell + radii[j]) ** 2:
                        continue
                    dc = math.sqrt(dc2)
                    d = dc - radii[j] - agent_r
                    # No branch on d >= r_d here (it mispredicts): such a sphere adds an exact
                    # zero, phi = 0 there and the clearance is already at most r_d.
                    dd = max(d, d_floor)
                    clearance = min(clearance, d)
                    inv = 1.0 / max(dc, _EPS)
                    ux, uy, uz = dx * inv, dy * inv, dz * inv
                    phi = repulsion_law(dd, r_d)
                    srx -= phi * ux
                    sry -= phi * uy
                    srz -= phi * uz
                    w_r += phi
                    # The circular field acts on obstacles ahead that are nearer than the goal.
                    ahead = ux * w0 + uy * w1 + uz * w2 > 0.0 and dc - radii[j] <= dist_goal
                    if d >= r_d or not ahead:
                        continue
                    if axis_based and not has_axis[j]:
                        ax = axis_for(heuristic, xt, gt, (ux, uy, uz), topology[j], rt)
                        if freeze:
                            axes[j, 0], axes[j, 1], axes[j, 2] = ax[0], ax[1], ax[2]
                            has_axis[j] = True
                        a0, a1, a2, known = ax[0], ax[1], ax[2], True
                    else:
                        a0, a1, a2, known = axes[j, 0], axes[j, 1], axes[j, 2], has_axis[j]
                    cx, cy, cz = _current(ux, uy, uz, known, a0, a1, a2, p0, p1, p2)
                    cw = cx * w0 + cy * w1 + cz * w2
                    wt = 1.0 / (dd * dd)
                    scx += wt * (cx - cw * w0)
                    scy += wt * (cy - cw * w1)
                    scz += wt * (cz - cw * w2)
                    w_cf += wt
                    dmin_cf = min(dmin_cf, dd)
    # The circular field, repulsion and manipulability fade out near the goal (full beyond
    # the approach distance, none within a quarter of it): a goal between two boards or at
    # a stretched arm pose must stay reachable, the attractor has the last word.
    fade = approach_fade(dist_goal, approach)
    if w_cf > 0.0:
        c = fade * k[K_CF] * (d_ref / dmin_cf) ** 2
        acc[0] += c * (scx / w_cf)
        acc[1] += c * (scy / w_cf)
        acc[2] += c * (scz / w_cf)
    if w_r > 0.0:
        dmin_r = max(clearance, d_floor)
        c = fade * k[K_R] * d_ref**3 * repulsion_law(dmin_r, r_d)
        acc[0] += c * (srx / w_r)
        acc[1] += c * (sry / w_r)
        acc[2] += c * (srz / w_r)
    c = fade * k[K_MANIP]
    acc[0] += c * manip[0]
    acc[1] += c * manip[1]
    acc[2] += c * manip[2]
    a_norm = _norm(acc)
    if a_norm > a_max:
        acc *= a_max / a_norm
    return acc, clearance


@kernel
def integrate(x, v, acc, dt, v_max):
    """Semi-implicit Euler with a speed limit: returns new (x, v)."""
    v_new = v + dt * acc
    s = _norm(v_new)
    if s > v_max:
        v_new = v_new * (v_max / s)
    return x + dt * v_new, v_new


# Layout of the agent-cost weight array.
C_PATH, C_GOAL, C_CLEARANCE, C_WORKSPACE, C_CONTACT = 0, 1, 2, 3, 4
N_COST = 5


@kernel
def predict_agents(x0, v0, goal, agents, memories, obstacles, horizon, params, scoring):
    """Cost (A,) and predicted path (A, n_steps + 1, 3) of each agent.

    x0, v0 (A, 3): start states; agents: Agents; memories: Memories, the rows agents start
    from (agents.owner); obstacles: ObstacleSet.kernel_args(); horizon: Horizon; scoring:
    Scoring. Cost: w_path * path length + w_goal * final goal distance + w_clear / min
    clearance + w_ws * sum of squared workspace violations + w_contact if the agent
    touched a sphere."""
    n_steps, dt = horizon
    ws_lo, ws_hi, weights = scoring
    v_max = params[P_VMAX]
    n_agents = x0.shape[0]
    costs = np.empty(n_agents)
    paths = np.empty((n_agents, n_steps + 1, 3))
    for a in range(n_agents):
        row = agents.owner[a]
        memory = Memory(memories.axes[row].copy(), memories.has_axis[row].copy(), True)
        agent = Agent(
            agents.heuristics[a],
            agents.gains[a],
            agents.r_d[a],
            agents.rand_vecs[a],
            agents.manip[a],
        )
        x, v = x0[a].copy(), v0[a].copy()
        paths[a, 0] = x
        length, ws, min_clear = 0.0, 0.0, np.inf
        arrived = False
        # n_steps moves, and one more look at the clearance of the final position.
        for s in range(n_steps + 1):
            acc, clear = steering(x, v, goal, agent, memory, obstacles, params)
            min_clear = min(min_clear, clear)
            if arrived or s == n_steps:
                for rest in range(s + 1, n_steps + 1):  # arrived: the rest stays put
                    for k in range(3):
                        paths[a, rest, k] = x[k]
                break
            # integrate() in place, on scalars: this loop runs agents x steps per tick.
            step = 0.0
            for k in range(3):
                v[k] = v[k] + dt * acc[k]
            speed = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            if speed > v_max:
                for k in range(3):
                    v[k] = v[k] * (v_max / speed)
            gap = 0.0
            for k in range(3):
                before = x[k]
                x[k] = x[k] + dt * v[k]
                step += (x[k] - before) ** 2
                paths[a, s + 1, k] = x[k]
                if x[k] > ws_hi[k]:
                    ws += (x[k] - ws_hi[k]) ** 2
                elif x[k] < ws_lo[k]:
                    ws += (x[k] - ws_lo[k]) ** 2
                gap += (goal[k] - x[k]) ** 2
            length += math.sqrt(step)
            arrived = math.sqrt(gap) < 0.5 * params[P_AGENT_RADIUS]
        cost = weights[C_PATH] * length + weights[C_GOAL] * np.sqrt(np.sum((goal - x) ** 2))
        cost += weights[C_CLEARANCE] / max(min_clear, 1e-3) + weights[C_WORKSPACE] * ws
        if min_clear <= 0.0:
            cost += weights[C_CONTACT]
        costs[a] = cost
    return costs, paths


@kernel
def advance_real_agent(x, v, goal, agent, memory, obstacles, horizon, params):
    """Move the real agent horizon.n_steps with one agent's heuristic and gains (Agent),
    freezing the axes of newly met spheres into its memory (Memory, freeze set). Returns
    positions (n_steps, 3) after each step and the final velocity (3,)."""
    n_steps, dt = horizon
    out = np.empty((n_steps, 3))
    x, v = x.copy(), v.copy()
    for s in range(n_steps):
        acc, _ = steering(x, v, goal, agent, memory, obstacles, params)
        x, v = integrate(x, v, acc, dt, params[P_VMAX])
        out[s] = x
    return out, v
