"""The classical baseline: OMPL's RRT-Connect in joint space. Against the true scene:
collisions checked with PyBullet's link meshes against the true primitives, the goal pose
the scene's IK solution. Against what the camera saw (the same information as cfplan's
planner): the whole-arm sphere model against the perceived voxel spheres and, with
verify.unseen refuse, no sphere centre deeper in unseen space than verify.unseen_tolerance;
the goal pose by damped least squares from several seeds on that same model."""

from __future__ import annotations

import atexit
import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from cfplan.robot.distance import check_path
from cfplan.robot.kinematics import arm_spheres, ee_position
from cfplan.robot.panda import PLAN_Q_LOWER, PLAN_Q_UPPER
from cfplan.sim.rollout import Controller
from cfplan.sim.world import SimWorld, arm_in_contact


@dataclass(frozen=True)
class RRTResult:
    solved: bool
    q: np.ndarray  # (T, 7) joint path (start only when unsolved)
    wall_time: float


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


_READY = False


def _setup_once(ou, seed: int) -> None:
    """OMPL's generator can be seeded once per process, before its first use: the same
    command then plans the same paths."""
    global _READY
    if _READY:
        return
    _silence_exit_leak_report()
    ou.setLogLevel(ou.LogLevel.LOG_NONE)
    ou.RNG.setSeed(seed + 1)  # OMPL rejects 0
    _READY = True


def plan_rrt_connect(
    world: SimWorld | None,
    start_q: np.ndarray,
    goal_q: np.ndarray,
    time_limit: float = 2.0,
    resolution: float = 0.002,
    seed: int = 0,
    valid_q: Callable[[np.ndarray], bool] | None = None,
) -> RRTResult:
    """Plan from start_q to goal_q (7,) in the world's current obstacles, or where valid_q
    (joint angles (7,) -> bool) says (world None). `resolution`: OMPL's motion-check step
    as a fraction of the joint-space extent."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    _setup_once(ou, seed)
    space = ob.RealVectorStateSpace(7)
    bounds = ob.RealVectorBounds(7)
    for i in range(7):
        bounds.setLow(i, float(PLAN_Q_LOWER[i]))  # the datasheet's, a margin inside
        bounds.setHigh(i, float(PLAN_Q_UPPER[i]))
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)

    def valid(state) -> bool:
        q = np.array([state[i] for i in range(7)])
        if valid_q is not None:
            return valid_q(q)
        world.set_q(q)
        return not arm_in_contact(world)

    ss.setStateValidityChecker(valid)
    ss.getSpaceInformation().setStateValidityCheckingResolution(resolution)
    start, goal = space.allocState(), space.allocState()
    for i in range(7):
        start[i], goal[i] = float(start_q[i]), float(goal_q[i])
    ss.setStartAndGoalStates(start, goal)
    ss.setPlanner(og.RRTConnect(ss.getSpaceInformation()))
    t0 = time.perf_counter()
    solved = bool(ss.solve(time_limit)) and ss.haveExactSolutionPath()
    if solved:
        # simplifyMax, not simplifySolution(seconds): a time budget makes the path depend on
        # how busy the machine is; this runs the same shortcuts and smoothing to the end.
        ss.getPathSimplifier().simplifyMax(ss.getSolutionPath())
    wall = time.perf_counter() - t0
    if not solved:
        return RRTResult(False, np.asarray(start_q, float)[None], wall)
    path = ss.getSolutionPath()
    q = np.array([[path.getState(k)[i] for i in range(7)] for k in range(path.getStateCount())])
    return RRTResult(True, q, wall)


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


def goal_pose(goal: np.ndarray, seeds: np.ndarray, valid_q, rollout_cfg, tolerance=0.01):
    """A joint pose (7,) whose end effector is within tolerance of goal (3,) and that
    valid_q accepts: damped least squares (the rollout's controller without dampers) from
    each seed (S, 7) in turn; None where none converges to a valid pose."""
    step = Controller(None, rollout_cfg, null_gain=0.0)
    for seed in seeds:
        q = np.asarray(seed, float)
        for _ in range(300):
            q = step.step(q, goal, q)
            if np.linalg.norm(ee_position(q) - goal) <= tolerance:
                break
        if np.linalg.norm(ee_position(q) - goal) <= tolerance and valid_q(q):
            return q
    return None
