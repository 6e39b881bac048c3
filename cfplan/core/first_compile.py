"""Who is told when this process starts compiling its first cfplan kernel (a compile, not a
load from numba's cache). On a fresh install the first `plan --depth` compiles for about a
minute, and a command that says nothing meanwhile looks hung. No numba here: the CLI asks
to be told before it knows whether the command will run a kernel at all."""

from __future__ import annotations

from collections.abc import Callable

_waiting: list[Callable[[], None]] = []


def tell(listener: Callable[[], None]) -> None:
    """Call listener once, when this process starts its first kernel compile."""
    _waiting.append(listener)


def started() -> None:
    """A cfplan kernel's compile starts (cfplan.core.jit): tell each listener, once."""
    while _waiting:
        _waiting.pop(0)()
