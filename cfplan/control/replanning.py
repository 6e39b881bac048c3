"""The closed loop's whole-way plans after the first: planned in a worker process, so that
no tick waits on them.

Where the committed path is blocked, the arm brakes to rest and the loop asks for a plan the
whole way from there on that frame, as plan --depth plans (control.reactive). Inline, that
tick takes the plan's time (about 70 ms in bench_reactive with a mover, the slowest of its
ticks; seconds where the guide runs). With
verify.loop_replan worker the request goes to the process's worker (control.guidance's,
which dies with its parent) and its answer is taken up REPLAN_DUE planning periods later,
whatever the machine's speed, so that a run is repeatable; the arm waits at rest meanwhile
(backing off from a mover as ever). The tick waits only where the worker is slower than
that, and says so (waited_s)."""

from __future__ import annotations

import time

import numpy as np

from cfplan.api import GainsFn, PlanRequest, plan_from_depth
from cfplan.config import Config
from cfplan.control.guidance import submit
from cfplan.errors import CfplanError
from cfplan.storage.camera import CameraFile

# planning periods from a request to its answer (0.3 s at 10 Hz; a whole-way plan on a
# mixed scene takes 0.1 s median, 2 s p90 where the guide runs: docs/reach_around.md)
REPLAN_DUE = 3


def plan_whole_way(
    depth: np.ndarray, camera: CameraFile, goal: np.ndarray, q: np.ndarray, gains_fn: GainsFn,
    cfg: Config,
) -> np.ndarray | None:  # fmt: skip
    """The joint path (T, 7) plan --depth plans from q (7,) at rest to goal (3,) on the frame
    depth (H, W) m, where it is safe; None where none is (or the frame gives no plan)."""
    request = PlanRequest(goal=np.asarray(goal, float), start_q=np.asarray(q, float))
    try:
        plan = plan_from_depth(depth, camera, request, gains_fn, cfg)
    except CfplanError:  # e.g. the goal inside what this frame shows: PMAF plans
        return None
    return plan.rollout.q if plan.success else None


_WARMED = False  # whether this process's worker has planned once (its kernels loaded)


def _warm_up() -> None:
    """In the worker: import what a plan needs before the first request."""
    import cfplan.stages.plan_depth  # noqa: F401


class WholeWayPlans:
    """The request in flight (one at a time) and when its answer is due."""

    def __init__(self, gains_fn: GainsFn, cfg: Config):
        self.gains_fn, self.cfg = gains_fn, cfg
        self.in_worker = cfg.verify.loop_replan == "worker"
        self.pending = None  # (future, the tick its answer is due, q asked from, the request)
        self.waited_s = 0.0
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

    def ask(self, depth, camera, goal, q, tick: int) -> np.ndarray | None:
        """Plan from q at rest; inline, the path (or None) now; in the worker, None now and
        the answer from take_up once it is due."""
        if not self.in_worker:
            return plan_whole_way(depth, camera, goal, q, self.gains_fn, self.cfg)
        args = (np.array(depth, np.float32), camera, goal, q, self.gains_fn, self.cfg)
        future = self._submit(plan_whole_way, *args)
        if future is None:  # the worker cannot be used: plan here
            return plan_whole_way(*args)
        self.pending = (future, tick + REPLAN_DUE, q.copy(), args)
        return None

    def take_up(self, tick: int) -> tuple[bool, np.ndarray | None, np.ndarray | None]:
        """(whether an answer was taken up at tick, the path or None, the q it starts at)."""
        if self.pending is None or tick < self.pending[1]:
            return False, None, None
        future, _, q, args = self.pending
        t0 = time.perf_counter()
        try:
            path = future.result()
        except Exception:  # the worker died or could not take the request: plan here
            self.in_worker = False
            path = plan_whole_way(*args)
        self.waited_s += time.perf_counter() - t0
        self.pending = None
        return True, path, q
