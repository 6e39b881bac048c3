"""A command's first kernel compile is announced once, to a person at a terminal only."""

import io
import os
import pty
import subprocess
import sys

from cfplan import cli
from cfplan.core import first_compile

# A child with a cache folder of its own: its first call of a kernel compiles, the second
# kernel's compile is not announced again; a call that loads from the cache is not at all.
CHILD = """
import functools, sys
from cfplan import cli
from cfplan.core import first_compile
first_compile.tell(functools.partial(cli.tell_of_compiling, sys.stderr))
from cfplan.robot import timing
timing._accel_line(1.0, 0.5, 2.0, True)
timing._accel_line(1.0, 0.5, 2.0, 1)
print("done", file=sys.stderr)
"""


def _child_stderr(cache, terminal: bool) -> str:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    if not terminal:
        done = subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True)
        assert done.returncode == 0, done.stderr
        return done.stderr.decode()
    main, child = pty.openpty()
    try:
        done = subprocess.run([sys.executable, "-c", CHILD], env=env, stderr=child)
        assert done.returncode == 0
        os.close(child)
        child = -1
        text = b""
        while True:
            try:
                chunk = os.read(main, 4096)
            except OSError:  # the child's side is closed: all is read
                break
            if not chunk:
                break
            text += chunk
    finally:
        os.close(main)
        if child >= 0:
            os.close(child)
    return text.decode().replace("\r\n", "\n")


def test_the_first_compile_is_told_once_at_a_terminal_and_a_cached_run_says_nothing(tmp_path):
    first = _child_stderr(tmp_path, terminal=True)
    assert first.splitlines() == [cli.COMPILING, "done"], first
    assert _child_stderr(tmp_path, terminal=True).splitlines() == ["done"]  # loaded


def test_a_pipe_is_not_told(tmp_path):
    assert _child_stderr(tmp_path, terminal=False).splitlines() == ["done"]


def test_each_listener_is_told_once():
    heard: list[int] = []
    first_compile.tell(lambda: heard.append(1))
    first_compile.started()
    first_compile.started()
    assert heard == [1]


def test_the_notice_goes_to_terminals_only():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    at_terminal, piped = Terminal(), io.StringIO()
    cli.tell_of_compiling(at_terminal)
    cli.tell_of_compiling(piped)
    assert at_terminal.getvalue() == cli.COMPILING + "\n" and piped.getvalue() == ""
