"""The ask/tell loop against toy objectives (no robot)."""

import numpy as np
import pytest

from cfplan.config import load_config, replace_section
from cfplan.label import loop
from cfplan.label.loop import optimise, searcher_targets
from cfplan.label.search import RandomSearch
from cfplan.planner.gains import default_gains

CFG = load_config()
DEFAULT = default_gains(CFG.planner)


def bowl(centre_shift: float):
    """A bowl in log-gain space whose minimum lies away from the defaults."""
    target = np.log(DEFAULT) + centre_shift

    def objective(p):
        return float(np.sum((np.log(p) - target) ** 2)), True

    return objective


def label_cfg(**changes):
    return replace_section(CFG, "label", **changes).label


def test_default_gains_are_evaluated_first_and_budget_is_exact():
    seen = []

    def record(p):
        seen.append(p.copy())
        return 1.0, False

    r = optimise(record, label_cfg(evals=10, batch=4, optimizer="random"), DEFAULT, seed=0)
    np.testing.assert_array_equal(seen[0], DEFAULT)
    assert len(seen) == 10 and r.history_gains.shape == (10, 36)
    assert r.default_cost == 1.0 and not r.default_success


def test_best_prefers_success_over_cheaper_failure():
    calls = iter([(5.0, True), (1.0, False), (7.0, True), (3.0, False)])
    r = optimise(
        lambda p: next(calls), label_cfg(evals=4, batch=4, optimizer="random"), DEFAULT, seed=0
    )
    assert r.success and r.cost == 5.0


@pytest.mark.slow
@pytest.mark.parametrize("acq_search", ["arrays", "dicts"])
def test_hebo_beats_random_search_on_a_shared_space_bowl(acq_search):
    objective = bowl(0.5)
    cfg = dict(evals=32, batch=8, space="shared")
    hebo = optimise(
        objective, label_cfg(optimizer="hebo", acq_search=acq_search, **cfg), DEFAULT, seed=1
    )
    rand = optimise(objective, label_cfg(optimizer="random", **cfg), DEFAULT, seed=1)
    assert hebo.cost < rand.cost
    assert hebo.cost < hebo.default_cost
    assert hebo.gp_fallbacks == 0


@pytest.mark.slow
def test_same_seed_same_labels_and_the_two_acquisition_searches_differ():
    objective = bowl(0.3)
    histories = {}
    for acq_search in ("arrays", "dicts"):
        cfg = label_cfg(evals=16, batch=8, space="shared", acq_search=acq_search)
        a = optimise(objective, cfg, DEFAULT, seed=5)
        b = optimise(objective, cfg, DEFAULT, seed=5)
        np.testing.assert_array_equal(a.history_gains, b.history_gains)
        histories[acq_search] = a.history_gains
    # The first batch (defaults and Sobol points) is the same; the searches after it are not.
    np.testing.assert_array_equal(histories["arrays"][:8], histories["dicts"][:8])
    assert not np.array_equal(histories["arrays"][8:], histories["dicts"][8:])


def test_the_searcher_is_told_capped_costs_and_the_record_keeps_the_real_ones(monkeypatch):
    np.testing.assert_array_equal(searcher_targets(np.array([0.5, 12.0]), 2.0), [0.5, 2.0])
    np.testing.assert_array_equal(searcher_targets(np.array([0.5, 12.0]), 0.0), [0.5, 12.0])
    told = []

    class Recording(RandomSearch):
        def observe(self, X, y):
            told.extend(np.asarray(y).tolist())

    monkeypatch.setattr(loop, "make_searcher", Recording)
    calls = iter([(0.5, True), (12.0, False), (0.7, True), (3.0, False)])
    r = optimise(
        lambda p: next(calls),
        label_cfg(evals=4, batch=4, optimizer="random", fit_cap=2.0),
        DEFAULT,
        seed=0,
    )
    np.testing.assert_array_equal(r.history_cost, [0.5, 12.0, 0.7, 3.0])
    assert told == [0.5, 2.0, 0.7, 2.0]
