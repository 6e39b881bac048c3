"""The test workers' shared compile (tests/compile_once.py): a kernel whose lock another
process holds is not compiled until it is released, and then comes from numba's cache."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
import textwrap
import time

import pytest

from tests import compile_once
from tests.conftest import ROOT

fcntl = pytest.importorskip("fcntl")  # POSIX file locks; elsewhere the workers compile alone

KERNEL = """
import numba, sys
sys.path.insert(0, {root!r})
from tests import compile_once
assert compile_once.install({pid})

@numba.njit(cache=True)
def twice(x):
    return 2.0 * x

assert twice(1.5) == 3.0
print("hits", sum(twice.stats.cache_hits.values()))
"""


def test_a_locked_kernel_waits_for_the_lock_and_then_loads_from_the_cache(tmp_path):
    pid = 10_000_000 + os.getpid()  # no real controller has this pid
    module = tmp_path / "kernel_mod.py"
    module.write_text(textwrap.dedent(KERNEL.format(root=str(ROOT), pid=pid)))
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def run():
        return subprocess.Popen(
            [sys.executable, "-c", "import kernel_mod"],
            cwd=tmp_path,
            env=env,
            stdout=subprocess.PIPE,
            text=True,
        )

    try:
        assert run().communicate(timeout=120)[0].split() == ["hits", "0"]  # compiled, saved
        folder = compile_once.folder_of(pid)
        key = hashlib.sha1(b"kernel_mod.twice|(float64,)").hexdigest()
        with open(folder / key, "a") as held:
            fcntl.flock(held.fileno(), fcntl.LOCK_EX)
            waiting = run()
            time.sleep(3.0)
            assert waiting.poll() is None  # blocked on the lock, not compiling
            fcntl.flock(held.fileno(), fcntl.LOCK_UN)
        assert waiting.communicate(timeout=120)[0].split() == ["hits", "1"]
    finally:
        compile_once.remove(pid)
