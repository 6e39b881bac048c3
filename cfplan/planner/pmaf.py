"""The Predictive Multi-Agent circular-Field planner: orchestration over the kernels.

Each planning tick, every agent restarts from the real agent's state (inheriting its
frozen axes), is simulated over the horizon, and is scored; the cheapest leads, with
hysteresis; the real agent then moves for one tick with the leader's heuristic and gains.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cfplan.config import PlannerConfig
from cfplan.constants import HEURISTIC_NAMES
from cfplan.planner import gains as G  # noqa: N812
from cfplan.planner.field import (
    N_COST,
    N_PARAMS,
    P_AGENT_RADIUS,
    P_AMAX,
    P_APPROACH,
    P_DFLOOR,
    P_DREF,
    P_GOAL_RADIUS,
    P_RMAX,
    P_VMAX,
    Agent,
    Agents,
    Horizon,
    Memories,
    Memory,
    Scoring,
    advance_real_agent,
    predict_agents,
)
from cfplan.planner.obstacles import ObstacleSet, build_obstacles


def heuristic_ids(names: tuple[str, ...]) -> np.ndarray:
    """Heuristic ids (A,) from their config names; ValueError names an unknown one."""
    out = []
    for name in names:
        if name not in HEURISTIC_NAMES:
            raise ValueError(f"unknown heuristic '{name}' (known: {', '.join(HEURISTIC_NAMES)})")
        out.append(HEURISTIC_NAMES.index(name))
    return np.array(out, np.int64)


GOAL_RADIUS_MARGIN = 0.01  # m the shrunk agent keeps from the voxels nearest the goal


def goal_radius(cfg: PlannerConfig, spheres: np.ndarray, goal: np.ndarray) -> float:
    """The agent's radius at the goal: its full radius, or less where the goal lies closer
    than that (plus GOAL_RADIUS_MARGIN) to an obstacle sphere (N, 4)."""
    if not len(spheres):
        return cfg.agent_radius
    gap = float((np.linalg.norm(spheres[:, :3] - goal, axis=1) - spheres[:, 3]).min())
    return float(np.clip(gap - GOAL_RADIUS_MARGIN, 0.0, cfg.agent_radius))


def kernel_params(
    cfg: PlannerConfig, max_radius: float = 0.0, goal_r: float | None = None
) -> np.ndarray:
    """The kernels' scalar settings; max_radius: the largest obstacle sphere radius;
    goal_r: the agent's radius at the goal (default: its full radius)."""
    p = np.empty(N_PARAMS)
    p[P_RMAX] = max_radius
    p[P_GOAL_RADIUS] = cfg.agent_radius if goal_r is None else goal_r
    p[P_AGENT_RADIUS], p[P_VMAX], p[P_AMAX] = cfg.agent_radius, cfg.max_speed, cfg.max_accel
    p[P_DREF], p[P_DFLOOR] = cfg.reference_distance, cfg.distance_floor
    p[P_APPROACH] = cfg.approach_distance
    return p


def cost_weights(cfg: PlannerConfig) -> np.ndarray:
    w = np.array([cfg.w_path, cfg.w_goal, cfg.w_clearance, cfg.w_workspace, cfg.w_contact])
    assert w.shape == (N_COST,)
    return w


def random_vectors(seed: int, n: int) -> np.ndarray:
    """Per-agent random unit vectors (n, 3), a function of the rollout seed alone."""
    v = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(7,))).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@dataclass
class TickResult:
    positions: np.ndarray  # (n_sub, 3) real-agent positions at dt spacing
    leader: int


GOAL_MARGIN = 0.1  # m of workspace kept round a goal outside the configured box


def planning_workspace(
    cfg: PlannerConfig, spheres: np.ndarray, goal: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The box (lo (3,), hi (3,)) the agents are kept in: cfg.workspace grown to hold every
    obstacle sphere (N, 4) and the goal (3,) with GOAL_MARGIN. A robot on a pedestal reaches
    into bins below its base, so no floor is assumed; what bounds the agents below is what
    was seen there."""
    lo = np.asarray(cfg.workspace.lo, float)
    hi = np.asarray(cfg.workspace.hi, float)
    if len(spheres):
        lo = np.minimum(lo, (spheres[:, :3] - spheres[:, 3:]).min(axis=0))
        hi = np.maximum(hi, (spheres[:, :3] + spheres[:, 3:]).max(axis=0))
    return np.minimum(lo, goal - GOAL_MARGIN), np.maximum(hi, goal + GOAL_MARGIN)


class PMAF:
    """One planner instance for one scene and one gain vector."""

    def __init__(
        self,
        spheres: np.ndarray,
        goal: np.ndarray,
        gains: np.ndarray,
        cfg: PlannerConfig,
        seed: int = 0,
    ):
        self.cfg = cfg
        self.gains = G.validate(gains)
        self.table = G.per_agent(self.gains)  # (7, 5)
        self.r_d = G.shell_radius(self.gains)
        self.heuristics = heuristic_ids(cfg.heuristics)
        if len(self.heuristics) != G.N_AGENTS:
            raise ValueError(
                f"the planner has {G.N_AGENTS} agents, config names "
                f"{len(self.heuristics)} heuristics"
            )
        self.goal = np.asarray(goal, float)
        spheres = np.asarray(spheres, float).reshape(-1, 4)
        reach = self.r_d + cfg.agent_radius + (spheres[:, 3].max() if len(spheres) else 0.0)
        self.obstacles: ObstacleSet = build_obstacles(spheres, cfg.agent_radius, reach / 2)
        self.rand_vecs = random_vectors(seed, G.N_AGENTS)
        self.params = kernel_params(
            cfg, self.obstacles.max_radius, goal_radius(cfg, spheres, self.goal)
        )
        self.weights = cost_weights(cfg)
        self.ws_lo, self.ws_hi = planning_workspace(cfg, spheres, self.goal)
        n = len(self.obstacles)
        self.mem_axes = np.zeros((1, n, 3))
        self.mem_has = np.zeros((1, n), np.bool_)
        self.substeps = int(round(cfg.tick / cfg.dt))
        self.horizon = Horizon(cfg.prediction_steps, cfg.prediction_dt)
        self.scoring = Scoring(self.ws_lo, self.ws_hi, self.weights)
        self.leader = 0
        self.x = np.zeros(3)
        self.v = np.zeros(3)

    def reset(self, x0: np.ndarray) -> None:
        self.x = np.asarray(x0, float).copy()
        self.v = np.zeros(3)
        self.mem_axes[:] = 0.0
        self.mem_has[:] = False
        self.leader = 0

    def retarget(self, goal: np.ndarray) -> None:
        """Attract the agents to goal (3,) from now on (a guide's sub-goal, planner.guide);
        the goal radius and the workspace stay those of the goal the planner was made for."""
        self.goal = np.asarray(goal, float)

    def predict(self, manip: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Costs (7,) and paths (7, steps + 1, 3) of all agents from the real state."""
        A = G.N_AGENTS
        agents = Agents(
            self.heuristics,
            self.table,
            np.full(A, self.r_d),
            self.rand_vecs,
            np.tile(manip, (A, 1)),
            np.zeros(A, np.int64),
        )
        return predict_agents(
            np.tile(self.x, (A, 1)),
            np.tile(self.v, (A, 1)),
            self.goal,
            agents,
            Memories(self.mem_axes, self.mem_has),
            self.obstacles.kernel_args(),
            self.horizon,
            self.params,
            self.scoring,
        )

    def tick(
        self,
        manip: np.ndarray | None = None,
        arm_cost: Callable[[np.ndarray, np.ndarray, int], np.ndarray] | None = None,
    ) -> TickResult:
        """One planning period: predict, pick the leader, move the real agent.
        arm_cost(costs (A,), paths (A, steps + 1, 3), leader) -> (A,): the agents' costs with
        the arm's view of each predicted path added (from the rollout; inf where a path
        cannot win)."""
        manip = np.zeros(3) if manip is None else np.asarray(manip, float)
        costs, paths = self.predict(manip)
        if arm_cost is not None:
            costs = arm_cost(costs, paths, self.leader)
        best = int(np.argmin(costs))
        if costs[best] < self.cfg.hysteresis * costs[self.leader]:
            self.leader = best
        a = self.leader
        agent = Agent(self.heuristics[a], self.table[a], self.r_d, self.rand_vecs[a], manip)
        positions, self.v = advance_real_agent(
            self.x,
            self.v,
            self.goal,
            agent,
            Memory(self.mem_axes[0], self.mem_has[0], True),
            self.obstacles.kernel_args(),
            Horizon(self.substeps, self.cfg.dt),
            self.params,
        )
        self.x = positions[-1].copy()
        return TickResult(positions, a)


def predict_together(
    planners: list[PMAF], manips: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The predictions of several planners (e.g. gain vectors of one HEBO batch) on the
    same spheres and goal, in one kernel call over all their agents.

    manips (P, 3) or None: each planner's manipulability direction. Returns costs (P, A) and
    paths (P, A, steps + 1, 3), bit for bit those of each planner's own predict().
    The planners must share the culling grid, i.e. r_d: the grid's pitch follows r_d, the
    pitch sets the order in which spheres are summed, and near obstacles the look-ahead
    amplifies the last-digit differences of another order well past rounding."""
    first = planners[0]
    for p in planners[1:]:
        if p.cfg != first.cfg or not np.array_equal(p.goal, first.goal):
            raise ValueError("planners predicted together need the same config and goal")
        if not np.array_equal(p.obstacles.centres, first.obstacles.centres) or not (
            np.array_equal(p.obstacles.radii, first.obstacles.radii)
        ):
            raise ValueError("planners predicted together need the same spheres")
        if p.obstacles.cell_size != first.obstacles.cell_size:
            raise ValueError("planners predicted together need the same r_d (culling grid)")
    n_planners, n_agents = len(planners), G.N_AGENTS
    manips = np.zeros((n_planners, 3)) if manips is None else np.asarray(manips, float)
    agents = Agents(
        np.concatenate([p.heuristics for p in planners]),
        np.concatenate([p.table for p in planners]),
        np.repeat([p.r_d for p in planners], n_agents).astype(float),
        np.concatenate([p.rand_vecs for p in planners]),
        np.repeat(manips, n_agents, axis=0),
        np.repeat(np.arange(n_planners), n_agents),
    )
    memories = Memories(
        np.concatenate([p.mem_axes for p in planners]),
        np.concatenate([p.mem_has for p in planners]),
    )
    costs, paths = predict_agents(
        np.repeat(np.array([p.x for p in planners]), n_agents, axis=0),
        np.repeat(np.array([p.v for p in planners]), n_agents, axis=0),
        first.goal,
        agents,
        memories,
        first.obstacles.kernel_args(),
        first.horizon,
        first.params,
        first.scoring,
    )
    return costs.reshape(n_planners, n_agents), paths.reshape(n_planners, n_agents, -1, 3)


def simulate_point(
    planner: PMAF, x0: np.ndarray, time_limit: float, stop_distance: float
) -> tuple[np.ndarray, np.ndarray]:
    """Run the planner alone (no arm) from x0: real-agent path (T, 3) at dt spacing and the
    leader (T,) per point; stops within stop_distance of the goal or at time_limit."""
    planner.reset(x0)
    path, leaders = [planner.x.copy()], [planner.leader]
    for _ in range(int(np.ceil(time_limit / planner.cfg.tick))):
        tick = planner.tick()
        path.extend(tick.positions)
        leaders.extend([tick.leader] * len(tick.positions))
        if np.linalg.norm(planner.x - planner.goal) <= stop_distance:
            break
    return np.array(path), np.array(leaders)
