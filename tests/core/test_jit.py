"""The package-wide cache stamp: any kernel source change invalidates every cached kernel;
and processes compile each kernel once between them."""

import os
import shutil
import subprocess
import sys
import time

import pytest

from cfplan.core import jit
from cfplan.robot import kinematics


def test_the_stamp_changes_with_any_kernel_source_and_only_with_those(tmp_path):
    root = tmp_path / "pkg"
    shutil.copytree(jit.PACKAGE, root, ignore=shutil.ignore_patterns("__pycache__", "assets"))
    before = jit.package_stamp(root)
    (root / "api.py").write_text((root / "api.py").read_text() + "\n# no kernel here\n")
    assert jit.package_stamp.__wrapped__(root) == before  # a module without kernels
    grid = root / "core" / "grid.py"
    grid.write_text(grid.read_text().replace("min(int(", "min( int(", 1))
    assert jit.package_stamp.__wrapped__(root) != before  # a callee of other files' kernels


def test_every_kernel_is_cached_under_the_package_stamp():
    kinematics.ee_position([0.0] * 7)  # compiles or loads body_frames and ee_point
    for dispatcher in (kinematics.body_frames, kinematics.ee_point):
        locator = dispatcher._cache._impl.locator
        assert isinstance(
            locator, jit.InTreeLocator | jit.UserWideLocator | jit.UserProvidedLocator
        )
        assert locator.get_source_stamp() == jit.package_stamp()


CHILD = """
from cfplan.core import jit
from cfplan.robot import timing
timing._accel_line(1.0, 0.5, 2.0, True)  # a small kernel: quick to compile
line = timing._accel_line
print(jit.lock_path(line, line.signatures[0]), sum(line.stats.cache_hits.values()))
"""


def test_a_kernel_whose_lock_is_held_waits_for_it_then_loads_from_the_cache(tmp_path):
    fcntl = pytest.importorskip("fcntl")  # POSIX file locks; elsewhere each compiles alone
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def run():
        command = [sys.executable, "-c", CHILD]
        return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, text=True)

    lock, hits = run().communicate(timeout=300)[0].split()
    assert hits == "0"  # compiled and saved
    with open(lock, "a") as held:
        fcntl.flock(held.fileno(), fcntl.LOCK_EX)
        waiting = run()
        time.sleep(2.0)
        assert waiting.poll() is None  # blocked on the lock, not compiling
        fcntl.flock(held.fileno(), fcntl.LOCK_UN)
    assert waiting.communicate(timeout=300)[0].split() == [lock, "1"]  # from the cache
