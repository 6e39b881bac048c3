"""bank-fixed: the bank vector with the most successes, ties broken by median J."""

import numpy as np
import pytest

from cfplan.errors import CfplanError
from cfplan.stages.bank_fixed import best_vector, run


def test_most_successes_win_then_the_lower_median_cost():
    success = np.array([[1, 1, 0], [1, 1, 1], [0, 1, 1]], bool)
    cost = np.array([[1.0, 3.0, 0.1], [1.0, 3.0, 0.1], [9.0, 3.0, 0.1]])
    assert best_vector(success, cost) == 1  # 3 successes
    tie = np.array([[1, 1], [0, 0]], bool)
    assert best_vector(tie, np.array([[2.0, 1.0], [0.0, 0.0]])) == 1  # lower median J
    assert best_vector(tie, np.array([[1.0, 1.0], [0.0, 0.0]])) == 0  # then the lower index


def test_missing_inputs_are_a_user_error(tmp_path):
    with pytest.raises(CfplanError):
        run(tmp_path / "no_scenes.h5", tmp_path / "no_outcomes.h5", tmp_path / "out")
    assert not (tmp_path / "out").exists()
