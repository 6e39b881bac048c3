"""The ask/tell loop for one scene: a first batch holding the default gains, then searcher
batches until the budget is spent. The objective is any function gains (36,) -> (J, success),
so a toy objective can drive it in tests."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from cfplan.config import LabelConfig
from cfplan.core.labels import LabelRecord
from cfplan.label import space as S  # noqa: N812
from cfplan.label.search import make_searcher

Objective = Callable[[np.ndarray], tuple[float, bool]]


def searcher_targets(costs: np.ndarray, cap: float) -> np.ndarray:
    """What the searcher is told for costs (n,): min(J, cap), or J itself when cap <= 0."""
    return np.minimum(costs, cap) if cap > 0 else costs


def optimise(
    objective: Objective | None,
    cfg: LabelConfig,
    default: np.ndarray,
    seed: int,
    index: int = 0,
    evaluate_batch: Callable[[list[np.ndarray]], list[tuple[float, bool]]] | None = None,
) -> LabelRecord:
    """Minimise J over the search space with cfg.evals evaluations in batches of cfg.batch.
    evaluate_batch, if given, evaluates one batch of gain vectors at once (e.g. in parallel)
    in place of calling `objective` on each."""
    searcher = make_searcher(cfg, seed)
    xs: list[np.ndarray] = []
    costs: list[float] = []
    succ: list[bool] = []
    rollout_seconds = 0.0
    first = True
    while len(xs) < cfg.evals:
        n = min(cfg.batch, cfg.evals - len(xs))
        if first:  # the default gains go into the first batch: a label is never worse
            batch = [S.from_gains(default, cfg.space)]
            if n > 1:
                batch.extend(searcher.suggest(n - 1))
            X = np.array(batch)
            first = False
        else:
            X = searcher.suggest(n)
        t0 = time.perf_counter()
        candidates = [S.to_gains(x, cfg.space) for x in X]
        if evaluate_batch is not None:
            results = evaluate_batch(candidates)
        else:
            results = [objective(p) for p in candidates]
        rollout_seconds += time.perf_counter() - t0
        y = np.array([r[0] for r in results], float)
        searcher.observe(X, searcher_targets(y, cfg.fit_cap))
        xs.extend(X)
        costs.extend(y.tolist())
        succ.extend(bool(r[1]) for r in results)
    history = np.array([S.to_gains(x, cfg.space) for x in xs])
    cost_arr, succ_arr = np.array(costs), np.array(succ)
    # Best: the cheapest success if any succeeded, else the cheapest evaluation.
    ranked = np.where(succ_arr, cost_arr, cost_arr + 1e9)
    best = int(np.argmin(ranked))
    return LabelRecord(
        index=index,
        gains=history[best],
        cost=float(cost_arr[best]),
        success=bool(succ_arr[best]),
        history_gains=history,
        history_cost=cost_arr,
        history_success=succ_arr,
        default_cost=float(cost_arr[0]),
        default_success=bool(succ_arr[0]),
        gp_fallbacks=searcher.fallbacks,
        search_seconds=searcher.seconds,
        rollout_seconds=rollout_seconds,
    )
