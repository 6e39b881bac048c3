"""The search space over the planner's gains: per agent (36-d) or shared (6-d), log-scaled."""

from __future__ import annotations

import numpy as np

from cfplan.config import LabelConfig
from cfplan.planner import gains as G  # noqa: N812

SPACES = ("per_agent", "shared")


def parameter_names(kind: str) -> list[str]:
    if kind == "per_agent":
        return [n.replace("[", "_").replace("]", "") for n in G.names()]
    if kind == "shared":
        return [*G.GROUPS, "r_d"]
    raise ValueError(f"unknown search space '{kind}' (known: {', '.join(SPACES)})")


def bounds(cfg: LabelConfig) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds (D,) of the space in gain units."""
    per_group = G.N_AGENTS if cfg.space == "per_agent" else 1
    groups = [g for g in G.GROUPS for _ in range(per_group)] + ["r_d"]
    pairs = np.array([getattr(cfg, g) for g in groups], float)
    return pairs[:, 0], pairs[:, 1]


def is_log(cfg: LabelConfig) -> np.ndarray:
    """(D,) True where a parameter is searched on a log scale (every gain; not r_d)."""
    return np.array([name != "r_d" for name in parameter_names(cfg.space)])


def to_gains(x: np.ndarray, kind: str) -> np.ndarray:
    """A point of the space (D,) as the planner's 36-vector."""
    x = np.asarray(x, float)
    if kind == "per_agent":
        return x.copy()
    return G.from_groups({g: x[i] for i, g in enumerate(G.GROUPS)}, float(x[-1]))


def from_gains(p: np.ndarray, kind: str) -> np.ndarray:
    """The 36-vector as a point of the space (shared: the mean of each group)."""
    p = np.asarray(p, float)
    if kind == "per_agent":
        return p.copy()
    return np.array([p[G.group_slice(g)].mean() for g in G.GROUPS] + [p[G.R_D]])


def hebo_params(cfg: LabelConfig) -> list[dict]:
    """HEBO DesignSpace parameter list: 'pow' (log-scale) gains, a 'num' shell radius."""
    lo, hi = bounds(cfg)
    out = []
    for name, a, b, log in zip(parameter_names(cfg.space), lo, hi, is_log(cfg), strict=True):
        kind = "pow" if log else "num"
        out.append({"name": name, "type": kind, "lb": float(a), "ub": float(b)})
    return out


def check_inside(cfg: LabelConfig, p: np.ndarray) -> None:
    """ValueError if the gains p (36,) lie outside the configured bounds."""
    x = from_gains(p, cfg.space)
    lo, hi = bounds(cfg)
    bad = np.flatnonzero((x < lo - 1e-12) | (x > hi + 1e-12))
    if len(bad):
        name = parameter_names(cfg.space)[bad[0]]
        raise ValueError(
            f"gain {name} = {x[bad[0]]:g} lies outside the search bounds "
            f"[{lo[bad[0]]:g}, {hi[bad[0]]:g}]"
        )
