"""The searchers: HEBO's pymoo duplicate test swapped for a hashed one with the same answer."""

import numpy as np
from pymoo.core.individual import Individual
from pymoo.core.mixed import MixedVariableDuplicateElimination
from pymoo.core.population import Population

from cfplan.label.search import _exact_duplicates_by_hash


def population(rows):
    return Population([Individual(X={f"x{j}": v for j, v in enumerate(r)}) for r in rows])


def test_hashed_duplicates_mark_what_pymoo_marks():
    rng = np.random.default_rng(0)
    base = rng.uniform(size=(30, 36)).round(2)
    rows = np.concatenate([base, base[rng.integers(0, 30, 15)]])  # planted duplicates
    rows = rows[rng.permutation(len(rows))]
    pop, other = population(rows[:30]), population(rows[30:])
    slow, fast = MixedVariableDuplicateElimination(), _exact_duplicates_by_hash()()
    for against in (None, other):
        want = slow._do(pop, against, np.full(len(pop), False))
        got = fast._do(pop, against, np.full(len(pop), False))
        np.testing.assert_array_equal(got, want)
        assert want.any()
    np.testing.assert_array_equal(
        [ind.X for ind in fast.do(pop, other)], [ind.X for ind in slow.do(pop, other)]
    )
