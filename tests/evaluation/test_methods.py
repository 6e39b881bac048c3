"""Which methods an evaluate run compares, from --methods or from the inputs given."""

import pytest

from cfplan.errors import CfplanError
from cfplan.evaluation.methods import METHOD_NAMES, parse_methods


def test_without_methods_every_method_whose_input_is_given():
    assert parse_methods(None, False, False, False) == ["default", "rrt"]
    every = parse_methods(None, True, True, True, True)
    assert every == [
        "default",
        "learned",
        "mean label",
        "best fixed",
        "fixed per family",
        "oracle",
        "rrt",
    ]
    assert set(every) <= set(METHOD_NAMES)


def test_named_methods_keep_their_order_once_each():
    assert parse_methods("rrt, default,rrt", False, False, False) == ["rrt", "default"]


@pytest.mark.parametrize(
    "text, message",
    [
        ("teleport", "unknown method 'teleport'"),
        (",", "unknown method"),
        ("learned+verify", "needs --model"),
        ("oracle", "needs --labels"),
        ("fixed per family", "needs --fixed-family"),
    ],
)
def test_unknown_methods_and_missing_inputs_are_refused(text, message):
    with pytest.raises(CfplanError, match=message):
        parse_methods(text, False, False, False)
