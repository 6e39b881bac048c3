"""Workers die with their parent: kill -9 of a running command leaves no process behind."""

import os
import signal
import subprocess
import sys
import time

import pytest

from cfplan.errors import CfplanError
from cfplan.label.pool import check_workers
from tests.conftest import ROOT, SMOKE, no_process_left

FAST = ["--config", str(SMOKE), "--set", "label.optimizer=random"]


def test_worker_count_is_checked():
    assert check_workers(2) == 2
    for bad in (0, -1, 1.5, True):
        with pytest.raises(CfplanError, match="--workers"):
            check_workers(bad)


def test_an_orphaned_initialiser_ends_its_process():
    """die_with_parent in a child whose recorded parent is not its parent: it ends itself."""
    code = "from cfplan.label.pool import die_with_parent as d; d(1); import time; time.sleep(5)"
    proc = subprocess.run([sys.executable, "-c", code], timeout=30)
    assert proc.returncode == -signal.SIGKILL


@pytest.mark.slow
@pytest.mark.parametrize(
    "command",
    [
        ["tune-fixed", "--evals", "16", "--batch", "4", "--workers", "2", "--out", "{out}/g.yaml"],
        ["evaluate", "--methods", "default,rrt", "--out", "{out}/report"],
    ],
)
def test_kill_9_leaves_no_process_behind(tmp_path, smoke_scenes, command):
    args = [part.format(out=tmp_path) for part in command]
    cmd = [sys.executable, "-c", "from cfplan.cli import main; main()", *args]
    cmd += ["--scenes", str(smoke_scenes), *FAST]
    proc = subprocess.Popen(
        cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True
    )
    seen, deadline = b"", time.time() + 120
    while b"%|" not in seen and time.time() < deadline:  # the progress bar: work under way
        chunk = os.read(proc.stderr.fileno(), 4096)
        if not chunk:
            break
        seen += chunk
    time.sleep(2.0)  # workers started and busy
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert no_process_left(session=proc.pid, within=5.0), "a worker outlived its parent"
