"""The scenes section and its families check their own ranges when loaded."""

import pytest

from cfplan.config import load_config
from tests.config.conftest import refused


@pytest.mark.parametrize(
    "override, key",
    [
        ("scenes.shelf.boards=[1, 3]", "scenes.shelf.boards"),  # a cell needs two boards
        ("scenes.shelf.width=[0.9, 0.5]", "scenes.shelf.width"),  # unordered range
        ("scenes.cubby.rows=[0, 2]", "scenes.cubby.rows"),
        ("scenes.cage.gap_probability=1.0", "scenes.cage.gap_probability"),
        ("scenes.mixed.shelf=-1", "scenes.mixed.shelf"),
        ("scenes.max_attempts=0", "scenes.max_attempts"),
        ("scenes.family=attic", "scenes.family"),
    ],
)
def test_bad_values_are_refused_naming_the_key(override, key):
    refused(override, key)


def test_defaults_and_an_edge_value_load():
    cfg = load_config(None, ["scenes.shelf.boards=[2, 2]", "scenes.cage.gap_probability=0.0"])
    assert cfg.scenes.shelf.boards == (2, 2) and cfg.scenes.cage.gap_probability == 0.0
