"""What every model shares: centring, the choice score, portable files told apart."""

import numpy as np

from cfplan.api import SHIPPED_MODEL
from cfplan.learn.predictor import COST_WEIGHT, centred, choice_score, is_portable


def test_points_and_both_task_points_are_centred():
    centre = np.array([0.5, 0.0, 0.4], np.float32)
    points, task = centred(np.ones((1, 4, 3), np.float32), np.ones((1, 6), np.float32), centre)
    np.testing.assert_allclose(points[0, 0], 1 - centre)
    np.testing.assert_allclose(task[0], np.tile(1 - centre, 2))


def test_choice_score_prefers_success_then_lower_cost():
    # columns: success logit, standardised log J
    out = np.array([[4.0, 1.0], [4.0, -1.0], [-4.0, -3.0]])
    score = choice_score(out)
    assert score[1] > score[0] > score[2]
    assert np.isclose(score[0] - score[1], -2 * COST_WEIGHT)


def test_a_checkpoint_or_any_other_file_is_not_portable(tmp_path):
    other = tmp_path / "model.pt"
    other.write_bytes(b"not a zip")
    assert is_portable(SHIPPED_MODEL) and not is_portable(other)
