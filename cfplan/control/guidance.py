"""The closed loop's guide (planner.guide): RRT-Connect on the living map, planned in a
worker process, so that no tick waits on the sampler.

The loop asks once its end effector has come no nearer the goal for STALL_TIME; the
answer is taken up `due` ticks after the request (verify.loop_guide_time plus a margin, in
planning periods), whatever the machine's speed, so that a run is repeatable. The tick
then waits only where the worker is slower than that (it says so: `waited_s`). One request
is in flight at a time; the worker is started with the first loop that may need it and
serves every loop of the process; it dies with its parent (label.pool.die_with_parent).
Its process is started without running the caller's main script again (submit)."""

from __future__ import annotations

import atexit
import contextlib
import math
import os
import sys
import time

import numpy as np

from cfplan.baselines.rrt import guide_of, plan_on_map
from cfplan.config import Config
from cfplan.planner.guide import Guide, GuideFollower
from cfplan.robot.distance import VoxelGrid

STALL_TIME = 2.0  # s of no progress towards the goal (or along the guide) before asking
ANSWER_MARGIN = 0.5  # s beyond verify.loop_guide_time before a request's answer is taken up
_WORKER = None  # the process's one worker (concurrent.futures.ProcessPoolExecutor)


def _worker():
    global _WORKER
    if _WORKER is None:
        import multiprocessing as mp
        from concurrent.futures import ProcessPoolExecutor

        from cfplan.label.pool import die_with_parent

        _WORKER = ProcessPoolExecutor(
            max_workers=1,
            mp_context=mp.get_context("spawn"),
            initializer=die_with_parent,
            initargs=(os.getpid(),),
        )
        atexit.register(_WORKER.shutdown, wait=False, cancel_futures=True)  # before teardown
    return _WORKER


@contextlib.contextmanager
def _main_not_rerun():
    """A spawned process runs the parent's main script again (as __mp_main__) unless it has
    no __spec__ and no __file__: a robot program without an `if __name__ == "__main__"`
    guard would run its own top level, commands and all, in the worker. What the worker
    is sent lives in cfplan, not in the main script."""
    main = sys.modules.get("__main__")
    saved = {k: main.__dict__[k] for k in ("__spec__", "__file__") if main and k in main.__dict__}
    try:
        if main is not None:
            main.__dict__.pop("__file__", None)
            if "__spec__" in main.__dict__:
                main.__spec__ = None
        yield
    finally:
        if main is not None:
            main.__dict__.update(saved)


def submit(function, *args):
    """function(*args) in the process's worker (a concurrent.futures.Future); its process
    is started here, on the first call, with the main script hidden from it."""
    with _main_not_rerun():
        return _worker().submit(function, *args)


def plan_on_voxels(voxels: np.ndarray, q: np.ndarray, goal: np.ndarray, cfg: Config):
    """In the worker: RRT-Connect's joint path (T, 7) from q (7,) to goal (3,) among the
    voxel spheres (N, 4) seen so far, or None (no goal pose, or no path within
    verify.loop_guide_iterations)."""
    res = plan_on_map(
        VoxelGrid.build(voxels), None, q, goal, cfg, cfg.verify.loop_guide_iterations
    )
    return res.q if res is not None and res.solved else None


class LoopGuide:
    """The stall watch, the request in flight and the guide being followed."""

    def __init__(self, cfg: Config, goal: np.ndarray, q: np.ndarray):
        self.cfg, self.goal = cfg, np.asarray(goal, float)
        self.due = math.ceil((cfg.verify.loop_guide_time + ANSWER_MARGIN) / cfg.planner.tick)
        self.follower: GuideFollower | None = None
        self._lead: tuple[np.ndarray, np.ndarray] | None = None  # this tick's sub-goal, posture
        self.asked = self.found = 0
        self.waited_s = 0.0
        self._best, self._since = np.inf, 0.0
        # (future, the tick its answer is taken up at); first the worker's warm-up (imports,
        # kernels) while the loop starts: the first real request is then answered in
        # RRT-Connect's time
        warm_up = submit(plan_on_voxels, np.zeros((0, 4)), q, self.goal, cfg)
        self.pending = (warm_up, -1)

    def update(self, tick: int, t: float, ee: np.ndarray, voxels: np.ndarray, q) -> None:
        """Once per tick k at time t (s), the end effector at ee (3,): take up an answer
        that is due, and ask for a guide where the arm has stalled."""
        self._take_up(tick)
        to_go, self._lead = np.linalg.norm(ee - self.goal), None
        if self.follower is not None:
            sub_goal, posture, to_go = self.follower.step(ee)
            self._lead = (sub_goal, posture)
        if to_go < self._best - self.cfg.rollout.stall_progress:
            self._best, self._since = to_go, t
        elif t - self._since >= STALL_TIME and self.pending is None:
            args = (np.asarray(voxels, float), np.asarray(q, float), self.goal, self.cfg)
            self.pending = (submit(plan_on_voxels, *args), tick + self.due)
            self.asked += 1
            self._best, self._since = np.inf, t  # the stall watch starts again

    def _take_up(self, tick: int) -> None:
        if self.pending is None:
            return
        future, due = self.pending
        if due < 0:  # the warm-up: dropped once done
            if future.done():
                self.pending = None
            return
        if tick < due:
            return
        t0 = time.perf_counter()
        path = future.result()
        self.waited_s += time.perf_counter() - t0
        self.pending = None
        if path is not None:
            guide: Guide = guide_of(path)
            self.follower = guide.follower(self.goal, self.cfg.planner.approach_distance)
            self.found += 1

    def sub_goal(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The point PMAF is attracted to and the arm's null-space posture this tick (after
        update): the guide's where one is followed, else the goal and q (7,)."""
        if self._lead is None:
            return self.goal, np.asarray(q, float)
        return self._lead
