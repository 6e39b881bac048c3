"""The order the two xdist workers take test files in.

On a fresh clone every kernel is compiled once (the processes share numba's cache and wait
for each other's compiles: cfplan/core/jit.py), but nearly every planning test needs the
rollout's kernels first, so the second worker would wait for the first one's compile. The
second worker starts instead on files whose kernels no rollout needs (re-timing,
perception, the portable model, the clearance checks), compiled meanwhile."""

from __future__ import annotations

# The files each worker starts on, in order, where they are in the run.
FIRST_FILES = (
    ("tests/planner/test_pmaf.py", "tests/robot/test_tracking.py"),
    (
        "tests/robot/test_timing.py",
        "tests/perception/test_depth.py",
        "tests/perception/test_visibility.py",
        "tests/learn/test_portable.py",
        "tests/robot/test_clearance.py",
        "tests/perception/test_fusion.py",
    ),
)


def make_scheduler(config, log):
    """xdist's whole-file scheduling, each worker taking its FIRST_FILES first, then the
    first worker from the front of the queue and the second from its end (the two stay on
    different concerns)."""
    from xdist.scheduler import LoadFileScheduling

    class FirstFilesFirst(LoadFileScheduling):
        def _assign_work_unit(self, node):
            index = self.nodes.index(node)
            firsts = FIRST_FILES[index] if index < len(FIRST_FILES) else ()
            first = next((name for name in firsts if name in self.workqueue), None)
            if first is not None:
                self.workqueue.move_to_end(first, last=False)
            elif index % 2 == 1:
                self.workqueue.move_to_end(next(reversed(self.workqueue)), last=False)
            return super()._assign_work_unit(node)

    return FirstFilesFirst(config, log)
