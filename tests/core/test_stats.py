"""The paired bootstrap of success differences."""

import numpy as np

from cfplan.core.stats import paired_bootstrap


def test_a_clear_gain_has_an_interval_above_zero_and_no_gain_straddles_it():
    rng = np.random.default_rng(1)
    base = rng.random(200) < 0.6
    better = base | (rng.random(200) < 0.5)  # never worse, often better
    mean, lo, hi = paired_bootstrap(better, base)
    assert mean > 0.1 and 0 < lo < mean < hi
    same = paired_bootstrap(base, base)
    assert same == (0.0, 0.0, 0.0)
    noise = paired_bootstrap(rng.random(200) < 0.6, rng.random(200) < 0.6)
    assert noise[1] < 0 < noise[2]
    assert paired_bootstrap(better, base) == (mean, lo, hi)  # seeded
