"""The package-wide cache stamp: any kernel source change invalidates every cached kernel."""

import shutil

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


@pytest.mark.slow  # two fresh interpreters
def test_processes_on_a_cold_cache_compile_a_kernel_once(tmp_path):
    """Two processes call the same kernel at once on an empty cache folder: one compiles
    it (a cache miss) while the other waits on the lock and loads what was saved."""
    import os
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from cfplan.core.geometry import _sphere_clearance as k\n"
        "k(np.zeros((2, 3)), np.zeros((1, 3)), np.ones(1))\n"
        "print(sum(k.stats.cache_misses.values()), sum(k.stats.cache_hits.values()))\n"
    )
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    procs = [
        subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True)
        for _ in range(2)
    ]
    counts = sorted(tuple(map(int, p.communicate(timeout=300)[0].split())) for p in procs)
    assert [p.returncode for p in procs] == [0, 0]
    assert counts == [(0, 1), (1, 0)]  # one loaded, one compiled
