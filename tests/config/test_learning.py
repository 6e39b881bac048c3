"""The label, network and train sections check their own ranges when loaded."""

import pytest

from cfplan.config import load_config
from tests.config.conftest import refused


@pytest.mark.parametrize(
    "override, key",
    [
        ("label.evals=4", "label.evals"),  # below the default batch of 8
        ("label.seed=-1", "label.seed"),
        ("label.optimizer=gradient", "label.optimizer"),
        ("train.epochs=0", "train.epochs"),
        ("train.val_fraction=1.5", "train.val_fraction"),
        ("train.target=everything", "train.target"),
    ],
)
def test_bad_values_are_refused_naming_the_key(override, key):
    refused(override, key)


def test_evals_equal_to_batch_load():
    cfg = load_config(None, ["label.evals=8", "label.batch=8"])
    assert (cfg.label.evals, cfg.label.batch) == (8, 8)
