"""The classical baseline: OMPL's RRT-Connect in joint space, and the guide it makes for
the field (planner.guide). Against the true scene (sim.world.world_validity): collisions
checked with PyBullet's link meshes against the true primitives, the goal pose the scene's
IK solution. Against what the camera saw (the same information as cfplan's
planner): the whole-arm sphere model against the perceived voxel spheres and, with
verify.unseen refuse, no sphere centre deeper in unseen space than verify.unseen_tolerance;
the goal pose by damped least squares from several seeds on that same model."""

from __future__ import annotations

import atexit
import importlib.util
import os
import pickle
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cfplan.config import Config
from cfplan.errors import CfplanError
from cfplan.label.pool import die_with_parent
from cfplan.planner.guide import Guide, densified
from cfplan.robot.distance import check_path, motion_checker
from cfplan.robot.kinematics import arm_spheres, ee_position
from cfplan.robot.panda import PLAN_Q_LOWER, PLAN_Q_UPPER
from cfplan.sim.rollout import Controller


@dataclass(frozen=True)
class RRTResult:
    solved: bool
    q: np.ndarray  # (T, 7) joint path (start only when unsolved)
    wall_time: float  # s, the query's whole time (the child's fork included)
    iterations: int  # the budget's rounds it used


def _silence_exit_leak_report() -> None:
    """OMPL's nanobind bindings print reference-leak reports on stderr while the interpreter
    shuts down; they are noise to a user. Everything of ours is printed before then."""

    def mute() -> None:
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 2)
        except OSError:
            pass

    atexit.register(mute)


def plan_rrt_connect(
    valid_q: Callable[[np.ndarray], bool],
    start_q: np.ndarray,
    goal_q: np.ndarray,
    iterations: int,
    resolution: float = 0.002,
    seed: int = 0,
    valid_motion: Callable[[np.ndarray, np.ndarray], bool] | None = None,
    max_step: float | None = None,
) -> RRTResult:
    """Plan from start_q to goal_q (7,) where valid_q (joint angles (7,) -> bool) says:
    sim.world.world_validity on the true scene, perceived_validity on a map. iterations:
    RRT-Connect's budget, its main loop's rounds (a sample, and both trees grown towards
    it), not seconds: the same query gives the same path on any machine, however busy.
    `resolution`: OMPL's motion-check step as a fraction of the joint-space extent, where
    OMPL checks a motion state by state; valid_motion (a, b -> bool, e.g. perceived_motion)
    checks a whole motion in one call instead. max_step: the longest edge the trees grow
    (rad, joint space; None: OMPL's default, a fifth of the space's extent, about 2.6 rad).

    OMPL seeds each generator it makes from one process-wide sequence that can be seeded
    once, so a query's samples would depend on every query the process ran before. Where
    the system can fork, each query runs in a child forked for it, whose sequence starts
    from `seed`: a query's path depends on the query only (whatever ran before it in this
    worker, whatever the number of workers). OMPL is imported there, where it is first
    needed (the [baselines] extra)."""
    if iterations < 1:
        raise CfplanError(f"RRT-Connect's budget must be at least 1 iteration, got {iterations}")
    query = (valid_q, start_q, goal_q, iterations, resolution, seed, valid_motion, max_step)
    t0 = time.perf_counter()
    if hasattr(os, "fork"):
        solved, q, used = _in_forked_child(_solve, query)
    else:  # no fork (Windows): seeded once per process, as OMPL allows
        solved, q, used = _solve(*query)
    wall = time.perf_counter() - t0
    if not solved:
        return RRTResult(False, np.asarray(start_q, float)[None], wall, used)
    return RRTResult(True, q, wall, used)


_SEEDED = False


def _solve(valid_q, start_q, goal_q, iterations, resolution, seed, valid_motion, max_step):
    """RRT-Connect in this process: (solved, joint path (T, 7) or None, iterations used)."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    global _SEEDED
    if not _SEEDED:  # a fresh child, or the first query of a process that cannot fork
        _silence_exit_leak_report()
        ou.setLogLevel(ou.LogLevel.LOG_NONE)
        ou.RNG.setSeed(seed + 1)  # OMPL rejects 0
        _SEEDED = True
    space = ob.RealVectorStateSpace(7)
    bounds = ob.RealVectorBounds(7)
    for i in range(7):
        bounds.setLow(i, float(PLAN_Q_LOWER[i]))  # the datasheet's, a margin inside
        bounds.setHigh(i, float(PLAN_Q_UPPER[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(lambda state: valid_q(_joints(state)))
    info = ss.getSpaceInformation()
    info.setStateValidityCheckingResolution(resolution)
    if valid_motion is not None:
        validator = _motion_validator(ob, info, valid_motion)
        info.setMotionValidator(validator)
    start, goal = space.allocState(), space.allocState()
    for i in range(7):
        start[i], goal[i] = float(start_q[i]), float(goal_q[i])
    ss.setStartAndGoalStates(start, goal)
    planner = og.RRTConnect(info)
    if max_step is not None:
        planner.setRange(max_step)
    ss.setPlanner(planner)
    rounds = [0]

    def spent() -> bool:  # asked once a round
        rounds[0] += 1
        return rounds[0] > iterations

    solved = bool(ss.solve(ob.PlannerTerminationCondition(spent))) and ss.haveExactSolutionPath()
    used = min(rounds[0], iterations)
    if not solved:
        return False, None, used
    # simplifyMax, not simplifySolution(seconds): a time budget makes the path depend on
    # how busy the machine is; this runs the same shortcuts and smoothing to the end.
    ss.getPathSimplifier().simplifyMax(ss.getSolutionPath())
    path = ss.getSolutionPath()
    q = np.array([[path.getState(k)[i] for i in range(7)] for k in range(path.getStateCount())])
    return True, q, used


def _in_forked_child(fn, args):
    """fn(*args) in a child forked for it (it dies with this process); its result, or the
    exception it raised, comes back through a pipe."""
    read_end, write_end = os.pipe()
    parent = os.getpid()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        status = 0
        try:
            os.close(read_end)
            die_with_parent(parent)
            try:
                payload = (True, fn(*args))
            except BaseException as exc:  # noqa: BLE001 (handed to the parent)
                payload = (False, exc)
            with os.fdopen(write_end, "wb") as out:
                pickle.dump(payload, out)
        except BaseException:  # noqa: BLE001 (nothing to hand on: exit nonzero)
            status = 1
        finally:
            os._exit(status)
    os.close(write_end)
    with os.fdopen(read_end, "rb") as inp:
        data = inp.read()
    _, status = os.waitpid(pid, 0)
    if not data:
        raise CfplanError(f"RRT-Connect's process ended without an answer (status {status})")
    ok, value = pickle.loads(data)
    if not ok:
        raise value
    return value


def _joints(state) -> np.ndarray:
    return np.array([state[i] for i in range(7)])


def _motion_validator(ob, info, valid_motion):
    """An OMPL MotionValidator that asks valid_motion(a, b) about each motion."""

    class WholeMotion(ob.MotionValidator):
        def checkMotion(self, s1, s2) -> bool:  # noqa: N802 (OMPL's name)
            return bool(valid_motion(_joints(s1), _joints(s2)))

    return WholeMotion(info)


def perceived_motion(grid, visibility=None, unseen_tolerance: float = np.inf):
    """valid_motion for plan_rrt_connect against what the camera saw: perceived_validity's
    rule along the whole straight joint motion, as dense as check_path, in one compiled
    call (robot.distance.motion_checker)."""
    return motion_checker(grid, visibility, unseen_tolerance)


def perceived_validity(grid, visibility=None, unseen_tolerance: float = np.inf):
    """valid_q for plan_rrt_connect against what the camera saw: no sphere of the arm's
    model touches a voxel sphere of `grid` (robot.distance.VoxelGrid; where the coarse
    model touches, the fine one decides) and, with a visibility map, no sphere centre lies
    deeper than unseen_tolerance in unseen space."""
    def valid(q: np.ndarray) -> bool:
        if check_path(q[None], grid).contact:
            return False
        if visibility is None:
            return True
        return float(visibility.unseen_depth_at(arm_spheres(q)[:, :3]).max()) <= unseen_tolerance

    return valid


def goal_pose(
    goal: np.ndarray, seeds: np.ndarray, valid_q, rollout_cfg, tolerance=0.01, grid=None
):
    """A joint pose (7,) whose end effector is within tolerance of goal (3,) and that
    valid_q accepts: damped least squares (the rollout's controller) from each seed (S, 7)
    in turn, first without the arm's dampers, then (grid: a robot.distance.VoxelGrid) with
    them against the grid's spheres, which keep the links off the voxels on the way in
    (a hand between two boards); None where no seed converges to a valid pose."""
    passes = [(Controller(None, rollout_cfg, null_gain=0.0), IK_STEPS)]
    if grid is not None:
        passes.append((Controller(grid, rollout_cfg, null_gain=0.0), 2 * IK_STEPS))
    for step, iterations in passes:
        for seed in seeds:
            q = np.asarray(seed, float)
            for _ in range(iterations):
                q = step.step(q, goal, q)
                if np.linalg.norm(ee_position(q) - goal) <= tolerance:
                    break
            if np.linalg.norm(ee_position(q) - goal) <= tolerance and valid_q(q):
                return q
    return None


# rad: the longest edge of RRT-Connect on a perceived map. OMPL's default (about 2.6 rad)
# grows edges that mostly end in the voxels where the goal lies between boards or in a
# cubby; validation scenes (scripts/studies/sampler_step.py, docs/reach_around.md): boards
# 15 -> 16 of 20 solved within 2 s, deep cubbies 1 -> 5-7 of 12, mixed 50 of 50 either way.
MAP_MAX_STEP = 0.5
IK_STEPS = 300  # control steps of the goal pose's IK from one seed (twice that with dampers)
IK_SEEDS = 4  # random seeds (beside the start and home poses) of the goal pose's IK
IK_SEED_SPREAD = 0.3  # rad, their spread round the start
# seeds drawn uniformly in the joint limits, tried where those near the start find no goal
# pose: validation scenes (scripts/studies/sampler_step.py --far-seeds 0,16), goal poses
# found on the map: deep tables 1 -> 4 of 12, crates 5 -> 8 of 10, boards 17 -> 18 of 20,
# wide deep cubbies 7 -> 7 of 12
IK_FAR_SEEDS = 16


def map_goal_pose(goal, start_q, valid, grid, cfg, far_seeds: int = IK_FAR_SEEDS):
    """The goal pose plan_on_map plans to (goal_pose on the map): IK from the start, the
    home pose and IK_SEEDS poses round the start, then from far_seeds poses drawn anywhere
    in the joint limits; None where none converges to a valid pose."""
    start = np.asarray(start_q, float)
    noise = np.random.default_rng(0).normal(0.0, IK_SEED_SPREAD, (IK_SEEDS, 7))
    seeds = np.clip(np.vstack([start, cfg.robot.home_q, start + noise]), PLAN_Q_LOWER, PLAN_Q_UPPER)
    goal = np.asarray(goal, float)
    goal_q = goal_pose(goal, seeds, valid, cfg.rollout, grid=grid)
    if goal_q is None and far_seeds > 0:  # far from the start (under a table, in a crate)
        anywhere = np.random.default_rng(1).uniform(PLAN_Q_LOWER, PLAN_Q_UPPER, (far_seeds, 7))
        goal_q = goal_pose(goal, anywhere, valid, cfg.rollout, grid=grid)
    return goal_q


def plan_on_map(grid, visibility, start_q, goal, cfg, iterations: int) -> RRTResult | None:
    """RRT-Connect against what the camera saw (perceived_validity with `visibility` where
    verify.unseen refuses unseen space, else None), to a goal pose by IK from the start,
    the home pose and IK_SEEDS poses round the start. None where the start already touches
    the map or no valid goal pose is found (from those seeds, then from IK_FAR_SEEDS drawn
    anywhere in the joint limits); else the planner's result (solved or not)."""
    valid = perceived_validity(grid, visibility, cfg.verify.unseen_tolerance)
    motion = perceived_motion(grid, visibility, cfg.verify.unseen_tolerance)
    start = np.asarray(start_q, float)
    if not valid(start):
        return None
    goal_q = map_goal_pose(goal, start, valid, grid, cfg)
    if goal_q is None:
        return None
    return plan_rrt_connect(
        valid, start, goal_q, iterations, valid_motion=motion, max_step=MAP_MAX_STEP
    )


GUIDE_JOINT_STEP = 0.02  # rad between a guide's poses (~1 cm of end-effector travel at most)


def guide_of(q: np.ndarray) -> Guide:
    """The guide (planner.guide) along a joint path q (T, 7): densified, with the end
    effector's points from the arm model."""
    dense = densified(q, GUIDE_JOINT_STEP)
    return Guide(dense, np.array([ee_position(p) for p in dense]))


def map_guide(grid, visibility, start_q, goal, cfg, timings: dict | None = None):
    """The guide sim.verify asks for (verify.guide), as a function of nothing: RRT-Connect
    on the perceived voxels (grid) and, with verify.unseen refuse, the unseen space
    (visibility), within verify.guide_iterations; it returns the Guide, or None where none is
    found. None where verify.guide is never (or auto without OMPL). The planner's time goes
    to timings["guide_s"]."""
    if guide_policy(cfg) == "never":
        return None
    seen = visibility if cfg.verify.unseen == "refuse" else None

    def plan() -> Guide | None:
        t0 = time.perf_counter()
        res = plan_on_map(grid, seen, start_q, goal, cfg, cfg.verify.guide_iterations)
        if timings is not None:
            timings["guide_s"] = time.perf_counter() - t0
        return guide_of(res.q) if res is not None and res.solved else None

    return plan


def guide_policy(cfg: Config) -> str:
    """verify.guide resolved: never, fallback or always (auto: fallback where OMPL is there)."""
    if cfg.verify.guide == "auto":
        return "fallback" if importlib.util.find_spec("ompl") is not None else "never"
    return cfg.verify.guide


def check_guide_available(cfg: Config) -> None:
    """verify.guide plans with OMPL, an optional dependency: asked for without it, one line."""
    if cfg.verify.guide in ("fallback", "always") and importlib.util.find_spec("ompl") is None:
        raise CfplanError(
            f"verify.guide {cfg.verify.guide} plans the guide with OMPL, which is not "
            "installed: pip install 'cfplan[baselines]', or --set verify.guide=never"
        )
