"""The planner's 36 gains: p = [k_p(7), k_v(7), k_cf(7), k_manip(7), k_r(7), r_d].

One value per agent per gain group, plus the detection-shell radius shared by all agents.
"""

from __future__ import annotations

import numpy as np

from cfplan.config import PlannerConfig
from cfplan.constants import GAIN_GROUPS, N_AGENTS

GROUPS = GAIN_GROUPS
N_GAINS = len(GROUPS) * N_AGENTS + 1  # 36
R_D = N_GAINS - 1


def group_slice(name: str) -> slice:
    """Where gain group `name` (one of GROUPS) sits in the 36-vector."""
    i = GROUPS.index(name)
    return slice(i * N_AGENTS, (i + 1) * N_AGENTS)


def per_agent(p: np.ndarray) -> np.ndarray:
    """Agent gain table (7, 5) with columns k_p, k_v, k_cf, k_manip, k_r."""
    return np.asarray(p[:R_D], float).reshape(len(GROUPS), N_AGENTS).T.copy()


def shell_radius(p: np.ndarray) -> float:
    return float(p[R_D])


def from_groups(values: dict[str, float | list[float]], r_d: float) -> np.ndarray:
    """The 36-vector from one value (or 7) per group and r_d."""
    p = np.empty(N_GAINS)
    for name in GROUPS:
        p[group_slice(name)] = np.broadcast_to(np.asarray(values[name], float), (N_AGENTS,))
    p[R_D] = r_d
    return p


def validate(p: np.ndarray) -> np.ndarray:
    """Check shape (36,), finiteness and signs; returns p as float array or raises ValueError."""
    p = np.asarray(p, float).reshape(-1)
    if p.shape != (N_GAINS,):
        raise ValueError(f"a gain vector has {N_GAINS} entries, got {p.size}")
    if not np.all(np.isfinite(p)):
        raise ValueError("gains must be finite numbers")
    if np.any(p[:R_D] < 0):
        bad = int(np.flatnonzero(p[:R_D] < 0)[0])
        raise ValueError(f"gain {GROUPS[bad // N_AGENTS]}[{bad % N_AGENTS}] is negative")
    if np.any(p[group_slice("k_v")] <= 0):
        raise ValueError("every k_v gain must be positive (the attractor divides by it)")
    if p[R_D] <= 0:
        raise ValueError("the detection shell radius r_d must be positive")
    return p


def names() -> list[str]:
    """Human-readable names of the 36 entries, e.g. 'k_cf[3]' and 'r_d'."""
    return [f"{g}[{a}]" for g in GROUPS for a in range(N_AGENTS)] + ["r_d"]


def default_gains(cfg: PlannerConfig) -> np.ndarray:
    """The default 36-vector of the config's planner section."""
    g = cfg.gains
    groups = {"k_p": g.k_p, "k_v": g.k_v, "k_cf": g.k_cf, "k_manip": g.k_manip, "k_r": g.k_r}
    return validate(from_groups(groups, g.r_d))
