"""Shared helpers for the bench_*.py scripts (not imported by cfplan)."""

from __future__ import annotations

import os

import numpy as np


def pin_one_core() -> None:
    """Run numeric libraries on one thread, so figures mean 'one core'."""
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})


def percentile_table(rows: dict[str, list[float]], unit: str, scale: float = 1.0) -> str:
    """A p25/p50/p75/p95 table, one row per measured quantity, unit in the header."""
    head = f"{'quantity':<28} {'n':>5} " + " ".join(
        f"{p + ' [' + unit + ']':>12}" for p in ("p25", "p50", "p75", "p95")
    )
    lines = [head, "-" * len(head)]
    for name, values in rows.items():
        v = np.asarray(values, float) * scale
        qs = np.percentile(v, [25, 50, 75, 95])
        lines.append(f"{name:<28} {len(v):>5} " + " ".join(f"{q:>12.3f}" for q in qs))
    return "\n".join(lines)
