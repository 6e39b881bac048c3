"""What every config section shares: value types and the range checks behind `problems()`.

Each check appends (key within the section, what is wrong) to a list; `_build` in
loading.py raises the first as a ConfigError naming the dotted key.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from cfplan.constants import HEURISTIC_NAMES

Vec3 = tuple[float, float, float]
Range = tuple[float, float]
Heuristic = Literal[HEURISTIC_NAMES]
Problems = list[tuple[str, str]]  # (key within the section, what is wrong)


MAX_INT = 2**63 - 1  # seeds and counts live in int64 (numpy, HDF5)


def _check(problems: Problems, ok: bool, key: str, message: str) -> None:
    if not ok:
        problems.append((key, message))


def _positive(obj: Any, problems: Problems, *names: str) -> None:
    for name in names:
        _check(problems, getattr(obj, name) > 0, name, "must be positive")


def _non_negative(obj: Any, problems: Problems, *names: str) -> None:
    for name in names:
        _check(problems, getattr(obj, name) >= 0, name, "must be zero or positive")


def _within(obj: Any, problems: Problems, name: str, lo: float, hi: float) -> None:
    """lo <= value <= hi: the bounds of values that multiply work or make a check vacuous."""
    value = getattr(obj, name)
    _check(problems, lo <= value <= hi, name, f"must lie in [{lo:g}, {hi:g}]")


def _seed(obj: Any, problems: Problems, name: str = "seed") -> None:
    _check(problems, 0 <= getattr(obj, name) <= MAX_INT, name, "must lie in 0..2^63-1")


def _ordered(obj: Any, problems: Problems, *names: str, low: float | None = 0.0) -> None:
    """[lo, hi] ranges with lo <= hi (and lo >= low unless low is None)."""
    for name in names:
        lo, hi = getattr(obj, name)
        _check(problems, lo <= hi, name, f"must be an ordered [lo, hi] range, got [{lo}, {hi}]")
        if low is not None:
            _check(problems, lo >= low, name, f"must not go below {low}, got [{lo}, {hi}]")


@dataclass(frozen=True)
class BoxRegion:
    """An axis-aligned box in the robot base frame, metres."""

    lo: Vec3
    hi: Vec3

    def problems(self) -> Problems:
        out: Problems = []
        ok = all(a < b for a, b in zip(self.lo, self.hi, strict=True))
        _check(out, ok, "lo", f"must lie below hi in x, y and z (lo {self.lo}, hi {self.hi})")
        return out


def _parallel(up: Vec3, eye: Vec3, target: Vec3) -> bool:
    """True if up is (nearly) zero or parallel to target - eye: no camera roll follows."""
    view = [t - e for t, e in zip(target, eye, strict=True)]
    cross = (
        up[1] * view[2] - up[2] * view[1],
        up[2] * view[0] - up[0] * view[2],
        up[0] * view[1] - up[1] * view[0],
    )
    norm = lambda v: math.sqrt(sum(c * c for c in v))  # noqa: E731
    return norm(cross) <= 1e-6 * norm(up) * norm(view) or norm(up) == 0
