"""The planner, rollout, cost and verify sections (and the default gains)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from cfplan.config.checks import (
    BoxRegion,
    Heuristic,
    Problems,
    _check,
    _non_negative,
    _positive,
    _within,
)
from cfplan.constants import GAIN_GROUPS, N_AGENTS


@dataclass(frozen=True)
class GainsConfig:
    """Default gains, one per agent (order: HAD, goal, obstacle, goal-obstacle, velocity,
    random, random). Chosen by hand on the unit-test scenes and generated smoke scenes for
    the force scales in cfplan/planner/field.py; docs/planner.md "Gains" says how."""

    k_p: tuple[float, ...] = (4.0,) * 7
    k_v: tuple[float, ...] = (4.0,) * 7
    k_cf: tuple[float, ...] = (10.0,) * 7
    k_manip: tuple[float, ...] = (1.0,) * 7
    k_r: tuple[float, ...] = (1.0,) * 7
    r_d: float = 0.35

    def problems(self) -> Problems:
        out: Problems = []
        for name in GAIN_GROUPS:
            values = getattr(self, name)
            if len(values) != N_AGENTS:
                out.append((name, f"must hold 7 values (one per agent), got {len(values)}"))
            elif min(values) < 0 or (name == "k_v" and min(values) <= 0):
                out.append((name, "must be positive" if name == "k_v" else "must be >= 0"))
        _positive(self, out, "r_d")
        _within(self, out, "r_d", 0.0, 2.0)
        return out


@dataclass(frozen=True)
class PlannerConfig:
    """PMAF planner: point mass, field laws, predictive agents (simulated time, seconds)."""

    heuristics: tuple[Heuristic, ...] = (
        "had",
        "goal",
        "obstacle",
        "goal_obstacle",
        "velocity",
        "random",
        "random",
    )
    agent_radius: float = 0.05
    max_speed: float = 0.5
    max_accel: float = 13.0
    reference_distance: float = 0.1  # d_ref of the force normalisation
    distance_floor: float = 1e-3
    # The circular field, repulsion and the arm-aware clearance wish fade out within this
    # distance of the goal (why 0.3: docs/studies/settings.md).
    approach_distance: float = 0.3
    dt: float = 0.01  # real agent integration step
    tick: float = 0.1  # planning period (paper: 10 Hz)
    prediction_dt: float = 0.05
    prediction_steps: int = 120  # horizon = prediction_steps * prediction_dt = 6 s
    hysteresis: float = 0.9  # a new leader must cost < hysteresis x the current leader
    w_path: float = 1.0
    w_goal: float = 2.0
    w_clearance: float = 0.02
    w_workspace: float = 10.0
    w_contact: float = 1.0e4
    workspace: BoxRegion = BoxRegion((-0.8, -0.9, 0.03), (1.0, 0.9, 1.2))
    manip_sigma: float = 0.25  # sigma_min (m/rad) below which the manipulability force acts
    # Arm-aware agents: the arm model follows each agent's predicted path (every arm_stride-th
    # point, arm_steps points) and its clearance and tracking error enter the agent's cost,
    # so the leader is an agent whose path the whole arm can follow. Off: point-only costs.
    arm_aware: bool = True
    arm_stride: int = 8
    arm_steps: int = 8
    w_arm_clearance: float = 0.02  # x 1 / the arm's minimum clearance (capped)
    w_arm_contact: float = 1.0e3  # if an arm sphere touches a voxel on the predicted path
    w_arm_tracking: float = 2.0  # x the end effector's distance from the path's last point
    gains: GainsConfig = field(default_factory=GainsConfig)

    def problems(self) -> Problems:
        out: Problems = []
        n = len(self.heuristics)
        _check(out, n == N_AGENTS, "heuristics", "must name 7 heuristics (one per agent)")
        _positive(self, out, "agent_radius", "max_speed", "max_accel", "reference_distance")
        _positive(self, out, "distance_floor", "dt", "tick", "prediction_dt", "prediction_steps")
        _non_negative(self, out, "approach_distance", "w_path", "w_goal", "w_clearance")
        _non_negative(self, out, "w_workspace", "w_contact", "manip_sigma", "w_arm_clearance")
        _non_negative(self, out, "w_arm_contact", "w_arm_tracking")
        _positive(self, out, "arm_stride", "arm_steps")
        _check(out, 0 < self.hysteresis <= 1, "hysteresis", "must lie in (0, 1]")
        _check(out, self.tick >= self.dt, "tick", "must be at least dt")
        _within(self, out, "dt", 1e-4, 0.1)  # steps per simulated second multiply work
        _within(self, out, "tick", 1e-3, 1.0)
        _within(self, out, "prediction_dt", 1e-3, 1.0)
        _within(self, out, "prediction_steps", 1, 10_000)
        _within(self, out, "max_speed", 0.0, 5.0)
        _within(self, out, "max_accel", 0.0, 1000.0)
        _within(self, out, "agent_radius", 0.0, 0.5)
        _within(self, out, "arm_stride", 1, 10_000)
        _within(self, out, "arm_steps", 1, 10_000)
        return out


@dataclass(frozen=True)
class RolloutConfig:
    """The simulated Panda tracking the planner (kinematic, damped least squares)."""

    control_dt: float = 0.02  # arm update and whole-arm contact check period
    time_limit: float = 12.0  # simulated seconds
    stop_distance: float = 0.015  # end effector this close to the goal ends the rollout
    ik_damping: float = 0.05
    null_space_gain: float = 0.2  # pull towards the start posture
    max_joint_speed: float = 2.0  # rad/s
    clearance_cap: float = 0.5  # m; clearances beyond this count as this in C_cl
    # Whole-arm avoidance in the tracking controller, against the voxels the planner sees:
    # velocity dampers on the arm's sphere model; a sphere within avoid_influence of a voxel
    # may approach it at most at avoid_speed * (d - avoid_stop) / (avoid_influence -
    # avoid_stop), and the end-effector task gets the nearest step that keeps every damper
    # (a small QP). arm_avoidance false: track the point alone.
    arm_avoidance: bool = True
    avoid_influence: float = 0.08  # m, surface to surface
    avoid_stop: float = 0.005  # m
    avoid_speed: float = 0.3  # m/s of approach allowed at the influence distance
    # A rollout whose end effector has come no nearer the goal by stall_progress for
    # stall_time simulated seconds has stalled and ends there (0: run to the time limit).
    stall_time: float = 0.0  # s (what 3 s costs: docs/studies/settings.md)
    stall_progress: float = 0.01  # m

    def problems(self) -> Problems:
        out: Problems = []
        _non_negative(self, out, "stall_time", "stall_progress")
        _positive(self, out, "control_dt", "time_limit", "stop_distance", "max_joint_speed")
        _positive(self, out, "clearance_cap")
        _non_negative(self, out, "ik_damping", "null_space_gain", "avoid_speed")
        _non_negative(self, out, "avoid_stop")
        ok = self.avoid_influence > self.avoid_stop
        _check(out, ok, "avoid_influence", "must exceed avoid_stop")
        _within(self, out, "control_dt", 1e-4, 0.5)
        _within(self, out, "time_limit", 0.0, 600.0)
        _within(self, out, "stop_distance", 0.0, 0.1)
        _within(self, out, "max_joint_speed", 0.0, 10.0)
        _within(self, out, "stall_time", 0.0, 600.0)
        return out


@dataclass(frozen=True)
class CostConfig:
    """Trajectory cost J = w_cl C_cl + w_pl C_pl + w_sm C_sm + w_gd C_gd (+ contact)."""

    w_cl: float = 0.03
    w_pl: float = 0.3
    w_sm: float = 0.01
    w_gd: float = 10.0
    contact_penalty: float = 10.0
    success_distance: float = 0.03

    def problems(self) -> Problems:
        out: Problems = []
        _non_negative(self, out, "w_cl", "w_pl", "w_sm", "w_gd", "contact_penalty")
        _positive(self, out, "success_distance")
        _within(self, out, "success_distance", 0.0, 0.1)  # beyond: a goal 'reached' far away
        return out


@dataclass(frozen=True)
class VerifyConfig:
    """How `plan --depth` and evaluate's verified methods try their candidates (sim.verify)."""

    # A candidate with another behind it gives way (the next is tried) once its end effector
    # has come no nearer the goal by rollout.stall_progress for this many simulated seconds;
    # the last candidate runs to the time limit. 0: every candidate runs to the limit.
    give_way_time: float = 3.0
    # The final whole-arm check of a path (and of the start) asks the fine sphere model
    # (4 x the spheres, tighter round the hand) wherever the planner's coarse one touches a
    # voxel: both cover the link meshes, so a body clear under either is clear.
    # false: the coarse model alone.
    fine_arm_check: bool = True
    # refuse: a path whose arm goes deeper than unseen_tolerance (m, sphere centre) into
    # space no ray reached is not called safe (the next candidate is tried; none: exit 1,
    # "unverified"); free: unseen space counts as free (the behaviour before; still reported).
    # The defaults (0.10 m, behind_arm continue) were chosen on 100 over-the-shoulder scenes
    # (docs/studies/unseen.md, scripts/studies/study_unseen.py).
    unseen: Literal["refuse", "free"] = "refuse"
    unseen_tolerance: float = 0.10
    # unseen: the space behind the arm's own image stays unseen; continue: the rays of the
    # arm's pixels go on to the nearest surface seen round the arm's outline (that space
    # counts as seen free)
    behind_arm: Literal["unseen", "continue"] = "continue"
    # The closed loop (control.reactive) commands a stretch only where the arm's sphere model
    # keeps this clearance (m) to the map's voxel spheres: they stand for the surfaces seen
    # (their cells' centroids), not for the edges between them or the sides never seen.
    loop_margin: float = 0.0
    # The closed loop's unseen_tolerance (its first plan's and every period's check), the
    # same as plan --depth's by default: 0.05 m read 123 against 122 of 130 over-the-shoulder
    # validation scenes, 3 against 6 false successes, within noise, and 82 against 90 % on
    # the test scenes (docs/studies/loop_unseen.md); 0.02 m stops it in front of what it
    # cannot see.
    loop_unseen_tolerance: float = 0.10
    # One more candidate follows a guide (planner.guide): a path RRT-Connect finds on the
    # same map and unseen space (baselines.rrt, OMPL: the [baselines] extra); where that
    # candidate fails too, the guide's own path is checked. never: no guide; fallback: only
    # where no unguided candidate is a safe success; always: the guide is planned first
    # and its candidate tried first; auto: fallback where OMPL is installed, else never.
    # guide_iterations: RRT-Connect's budget in rounds of its main loop (a sample, both
    # trees grown towards it), not seconds, so that a plan does not depend on how busy the
    # machine is; also evaluate's RRT-Connect rows' unless --rrt-iterations says otherwise
    # (the same budget: a fair comparison). 15,000 rounds take about 4.5 s where a board
    # scene has no path (0.3 ms a round; the 5 s budget before it). Why fallback and 5 s
    # (2 s before; validation scenes, learned + verify + guide: boards 70 -> 80 %, wide deep
    # cubbies 42 -> 58 %, crates and deep tables unchanged, mixed 94 % either way with plan
    # time p90 0.22 -> 0.30 s): docs/reach_around.md.
    guide: Literal["never", "fallback", "always", "auto"] = "auto"
    guide_iterations: int = 15_000
    # The closed loop asks for a guide where it stalls (control.guidance: RRT-Connect on the
    # living map in a worker process within loop_guide_iterations, its answer taken up
    # loop_guide_time + 0.5 s after the request; needs OMPL). loop_guide_iterations is also
    # the monitor-and-replan baseline's budget (6,000: about 2 s where no path exists).
    loop_guide: bool = False
    loop_guide_iterations: int = 6_000
    loop_guide_time: float = 2.0
    # The closed loop plans its first frame the whole way as plan --depth does (the arm at
    # rest meanwhile: up to guide_iterations and more) and follows that path while the living map
    # keeps it clear; PMAF plans period by period where it is blocked or none was safe
    # (control.reactive; docs/closed_loop.md). false: PMAF from the first period on.
    loop_commit: bool = True
    # Where the committed path is blocked the loop plans the whole way again once the arm is
    # at rest (control.replanning), in a worker process: worker, its answer taken up 0.3 s
    # later or at the first period after that where it is ready (no tick waits on it: a
    # robot program's loop); lockstep, taken up exactly 0.3 s later, the tick waiting where
    # the worker is slower (repeatable: evaluate and run --stream, whose frames come faster
    # than real time, run a worker loop so); or inline, within that tick (about 70 ms in
    # bench_reactive, seconds where the guide runs).
    loop_replan: Literal["worker", "lockstep", "inline"] = "worker"
    # What a whole-way plan after the first is planned and checked against: living, the
    # loop's fused map (its voxels with the hidden sides of what stands still, its
    # seen/unseen space; the frame gives the model its points), so that a surface an earlier
    # frame saw and the arm now hides is planned round, and the path is one the loop's own
    # checks keep; frame, that frame alone as plan --depth sees it (the behaviour before:
    # such paths ran into the living map's surfaces and were dropped). Chosen on validation
    # scenes (docs/closed_loop.md, "Re-plans where the field stalls").
    loop_replan_map: Literal["frame", "living"] = "living"
    # The clearance (m) each commanded stretch and its stop keep to the movers where they
    # are predicted (verify.loop_movers predict); chosen on validation scenes (the same
    # section).
    loop_mover_clearance: float = 0.02
    # How the closed loop checks a motion against movers (perception.movers: the cells that
    # turned occupied where rays had seen free space, clustered, their velocities from frame
    # to frame). predict: each commanded motion and its stop against every mover where it
    # will be at each instant (grown by 1 cm + 30 % of its speed x the time ahead; a mover
    # seen in one frame only grown at loop_mover_speed m/s in every direction), and an arm
    # at rest that a mover would reach within loop_retreat_horizon s backs off along the
    # way it came; as-seen: the map as the last frame showed it (the behaviour before).
    loop_movers: Literal["predict", "as-seen"] = "predict"
    loop_mover_speed: float = 0.5
    loop_retreat_horizon: float = 1.0

    def problems(self) -> Problems:
        out: Problems = []
        _non_negative(self, out, "give_way_time")
        _within(self, out, "unseen_tolerance", 0.0, 1.0)
        _within(self, out, "loop_margin", 0.0, 0.2)
        _within(self, out, "loop_mover_clearance", 0.0, 0.2)
        _within(self, out, "loop_unseen_tolerance", 0.0, 1.0)
        _within(self, out, "guide_iterations", 1, 1_000_000)
        _within(self, out, "loop_guide_iterations", 1, 1_000_000)
        _within(self, out, "loop_guide_time", 0.01, 60.0)
        _within(self, out, "loop_mover_speed", 0.0, 5.0)
        _within(self, out, "loop_retreat_horizon", 0.0, 10.0)
        return out
