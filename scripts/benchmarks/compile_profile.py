"""A pytest plugin that times numba's compiling in each process it runs in: every
top-level compile (a kernel's first call with new argument types, cache misses included)
and every nested one (numba's own overloads compiled for it), written at exit to
compile_profile.PID.txt in $COMPILE_PROFILE_DIR (default: the working folder).

    NUMBA_CACHE_DIR=$(mktemp -d) PYTHONPATH=scripts/benchmarks \\
        pytest -q -m "not slow" -n 2 -p compile_profile

Each file starts with the process's total top-level compile time; then the kernels by
their own top-level time, then every compiled function with its time including what it
compiled inside it and how often it was compiled.
"""

from __future__ import annotations

import atexit
import collections
import os
import time
from pathlib import Path

from numba.core import event

_outer: dict[str, float] = collections.defaultdict(float)
_inclusive: dict[str, float] = collections.defaultdict(float)
_count: collections.Counter = collections.Counter()
_started: list[float] = []


class _Listener(event.Listener):
    def on_start(self, ev) -> None:
        _started.append(time.perf_counter())

    def on_end(self, ev) -> None:
        seconds = time.perf_counter() - _started.pop()
        function = ev.data["dispatcher"].py_func
        name = f"{function.__module__}.{function.__qualname__}"
        _inclusive[name] += seconds
        _count[name] += 1
        if not _started:
            _outer[name] += seconds


def _write() -> None:
    folder = Path(os.environ.get("COMPILE_PROFILE_DIR", "."))
    lines = [f"top-level compile total {sum(_outer.values()):.2f} s"]
    lines += [f"top-level {s:8.2f} s  {n}" for n, s in sorted(_outer.items(), key=lambda x: -x[1])]
    ranked = sorted(_inclusive.items(), key=lambda x: -x[1])
    lines += [f"inclusive {s:8.2f} s  x{_count[n]:<3d} {n}" for n, s in ranked]
    (folder / f"compile_profile.{os.getpid()}.txt").write_text("\n".join(lines) + "\n")


event.register("numba:compile", _Listener())
atexit.register(_write)
