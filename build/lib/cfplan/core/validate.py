"""Checks of user-given numbers, one per kind of input, shared by every command and the
Python API: each returns the value as a float array or raises CfplanError with a message
that names the input and what is wrong."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cfplan.errors import CfplanError

RIGID_TOLERANCE = 1e-6


def finite_vector(values, n: int, what: str) -> np.ndarray:
    """(n,) finite floats, or CfplanError naming `what` and the count expected."""
    try:
        v = np.asarray(values, float).reshape(-1)
    except (TypeError, ValueError):
        raise CfplanError(f"{what} must be {n} numbers") from None
    if v.size != n:
        raise CfplanError(f"{what} must be {n} numbers, got {v.size}")
    if not np.all(np.isfinite(v)):
        raise CfplanError(f"{what} must be finite numbers, got {v.tolist()}")
    return v


def rigid_transform(T, what: str) -> np.ndarray:
    """(4, 4) homogeneous rigid transform: orthonormal rotation with det +1 (within 1e-6),
    finite translation, last row 0 0 0 1."""
    try:
        T = np.asarray(T, float)
    except (TypeError, ValueError):
        raise CfplanError(f"{what} must be a 4x4 matrix of numbers") from None
    if T.shape != (4, 4):
        raise CfplanError(f"{what} must be a 4x4 matrix, got shape {T.shape}")
    if not np.all(np.isfinite(T)):
        raise CfplanError(f"{what} must hold finite numbers")
    if not np.allclose(T[3], [0, 0, 0, 1], atol=RIGID_TOLERANCE, rtol=0):
        raise CfplanError(f"{what}: the last row must be 0 0 0 1, got {T[3].tolist()}")
    R = T[:3, :3]
    error = np.abs(R.T @ R - np.eye(3)).max()
    if error > RIGID_TOLERANCE:
        raise CfplanError(
            f"{what}: the rotation is not orthonormal (|R^T R - I| = {error:.2g}); "
            "give a rigid transform"
        )
    if np.linalg.det(R) < 0:
        raise CfplanError(f"{what}: the rotation is a reflection (det -1); give a rigid transform")
    return T


def positive_integer(value, what: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        if isinstance(value, float) and value.is_integer() and value >= 1:
            return int(value)
        raise CfplanError(f"{what} must be a positive integer, got {value!r}")
    return int(value)


def positive_number(value, what: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise CfplanError(f"{what} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise CfplanError(f"{what} must be a positive finite number, got {value!r}")
    return v


def joint_configuration(
    q, lower: Sequence[float], upper: Sequence[float], what: str = "--start-q"
) -> np.ndarray:
    """(7,) joint angles within [lower, upper] rad."""
    q = finite_vector(q, len(lower), what)
    lo, hi = np.asarray(lower, float), np.asarray(upper, float)
    bad = np.flatnonzero((q < lo) | (q > hi))
    if bad.size:
        j = int(bad[0])
        raise CfplanError(
            f"{what}: joint {j + 1} = {q[j]:.4f} rad lies outside its limits "
            f"[{lo[j]:.4f}, {hi[j]:.4f}]"
        )
    return q


def has_shape(a: np.ndarray, shape: tuple[int, ...]) -> bool:
    """a.shape matches shape, where -1 stands for any length."""
    return a.ndim == len(shape) and all(n in (-1, m) for n, m in zip(shape, a.shape, strict=True))
