"""The closed loop's whole-way plans after the first: planned in a worker process, so that
no tick waits on them.

Where the committed path is blocked (or PMAF has stalled), the arm brakes to rest and the
loop asks for a plan the whole way from there, as plan --depth plans (control.reactive), on
the loop's living map (verify.loop_replan_map living: its voxels and seen/unseen space, the
frame giving the model its points) or on that frame alone (frame). Inline, that
tick takes the plan's time (about 70 ms in bench_reactive with a mover, the slowest of its
ticks; seconds where the guide runs). With verify.loop_replan worker or lockstep the request
goes to the process's worker (control.guidance's, which dies with its parent); the arm
waits at rest meanwhile (backing off from a mover as ever). worker (a robot program's loop,
frames at the real rate): the answer is taken up REPLAN_DUE planning periods later, or at
the first period after that where it has come; no tick waits on it. lockstep (a loop driven
faster than real time: evaluate's simulated frames, run --stream's recorded ones): taken
up exactly REPLAN_DUE periods later whatever the machine's speed, so that a run repeats;
the tick waits where the worker is slower (wait_s), and late_s says how much longer than
the REPLAN_DUE periods the plan took: what a loop in real time would have waited at rest
beyond them."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from cfplan.api import GainsFn, KnownScene, PlanRequest, plan_from_depth
from cfplan.config import Config
from cfplan.control.guidance import submit
from cfplan.errors import CfplanError
from cfplan.storage.camera import CameraFile

# planning periods from a request to its answer (0.3 s at 10 Hz; a whole-way plan on a
# mixed scene takes 0.1 s median, 2 s p90 where the guide runs: docs/reach_around.md)
REPLAN_DUE = 3


def plan_whole_way(
    depth: np.ndarray, camera: CameraFile, goal: np.ndarray, q: np.ndarray, gains_fn: GainsFn,
    cfg: Config, known: KnownScene | None = None,
) -> np.ndarray | None:  # fmt: skip
    """The joint path (T, 7) plan --depth plans from q (7,) at rest to goal (3,) on the frame
    depth (H, W) m (against known's voxels and map where given), where it is safe; None
    where none is (or the frame gives no plan)."""
    request = PlanRequest(goal=np.asarray(goal, float), start_q=np.asarray(q, float))
    try:
        plan = plan_from_depth(depth, camera, request, gains_fn, cfg, known)
    except CfplanError:  # e.g. the goal inside what this frame shows: PMAF plans
        return None
    return plan.rollout.q if plan.success else None


def _timed_plan(*args) -> tuple[np.ndarray | None, float]:
    """In the worker: plan_whole_way's answer and the seconds it took there."""
    t0 = time.perf_counter()
    path = plan_whole_way(*args)
    return path, time.perf_counter() - t0


def lockstep(cfg: Config) -> Config:
    """cfg for a loop driven faster than real time (simulated or recorded frames): a worker's
    answers are taken up in lockstep with the frames (repeatable), not when they come."""
    if cfg.verify.loop_replan != "worker":
        return cfg
    return replace(cfg, verify=replace(cfg.verify, loop_replan="lockstep"))


_WARMED = False  # whether this process's worker has planned once (its kernels loaded)


def _warm_up() -> None:
    """In the worker: import what a plan needs before the first request."""
    import cfplan.stages.plan_depth  # noqa: F401


class WholeWayPlans:
    """The request in flight (one at a time) and when its answer is due."""

    def __init__(self, gains_fn: GainsFn, cfg: Config):
        self.gains_fn, self.cfg = gains_fn, cfg
        self.in_worker = cfg.verify.loop_replan in ("worker", "lockstep")
        self.lockstep = cfg.verify.loop_replan == "lockstep"
        self.pending = None  # (future, the tick its answer is due, q asked from, the request)
        # of the last answer taken up: how long its tick waited for it (lockstep), and how
        # much longer than REPLAN_DUE periods it took to plan
        self.wait_s = self.late_s = 0.0
        if self.in_worker and gains_fn is not None:  # started while the loop starts
            self._submit(_warm_up)

    def _submit(self, function, *args):
        """The worker's future, or None where the worker cannot be used (it could not start
        or died; the gains source does not pickle): from then on this loop plans inline."""
        try:
            return submit(function, *args)
        except Exception:
            self.in_worker = False
            return None

    def warm_up(self, depth, camera, goal, q) -> None:
        """Have the worker plan the task's first frame once (its answer dropped): it loads
        the kernels a plan needs, so that the first answer that counts is on time."""
        global _WARMED
        if self.in_worker and not _WARMED:
            args = (np.array(depth, np.float32), camera, goal, q, self.gains_fn, self.cfg)
            self._submit(plan_whole_way, *args)
            _WARMED = True

    def ask(self, depth, camera, goal, q, tick: int, known=None) -> np.ndarray | None:
        """Plan from q at rest (on known, a KnownScene, where given); inline, the path (or
        None) now; in the worker, None now and the answer from take_up once it is due."""
        if not self.in_worker:
            return plan_whole_way(depth, camera, goal, q, self.gains_fn, self.cfg, known)
        args = (np.array(depth, np.float32), camera, goal, q, self.gains_fn, self.cfg, known)
        future = self._submit(_timed_plan, *args)
        if future is None:  # the worker cannot be used: plan here
            return plan_whole_way(*args)
        self.pending = (future, tick + REPLAN_DUE, q.copy(), args)
        return None

    def take_up(self, tick: int) -> tuple[bool, np.ndarray | None, np.ndarray | None]:
        """(whether an answer was taken up at tick, the path or None, the q it starts at)."""
        if self.pending is None or tick < self.pending[1]:
            return False, None, None
        future, _, q, args = self.pending
        if not self.lockstep and not future.done():
            return False, None, None  # late: the loop goes on at rest, looks again next tick
        t0 = time.perf_counter()
        try:
            answer = future.result()
        except Exception:  # the worker died or could not take the request: plan here
            answer = None
        self.wait_s = time.perf_counter() - t0
        if answer is None:
            self.in_worker = False
            answer = _timed_plan(*args)  # within the tick: its own time, not a wait
        path, plan_s = answer
        self.late_s = max(0.0, plan_s - REPLAN_DUE * self.cfg.planner.tick)
        self.pending = None
        return True, path, q
