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


def test_the_samplers_budget_follows_the_guide_unless_given(tmp_path):
    """rrt-perceived plans with the guide's budget (the same iterations: a fair comparison),
    the replanning loop with the loop's (its ticks wait on it); --rrt-iterations sets both."""
    import contextlib

    from cfplan.config import load_config, replace_section
    from cfplan.evaluation.methods import gain_sources

    cfg = replace_section(load_config(), "verify", guide_iterations=400, loop_guide_iterations=150)
    names = ["rrt-perceived", "rrt-replan"]
    with contextlib.ExitStack() as stack:
        chosen = gain_sources(names, cfg, tmp_path / "s.h5", None, None, None, stack)
        given = gain_sources(names, cfg, tmp_path / "s.h5", None, None, None, stack,
                             rrt_iterations=70)  # fmt: skip
    for sources, perceived, replan in ((chosen, 400, 150), (given, 70, 70)):
        assert sources["rrt-connect (perceived)"].iterations == perceived
        assert sources["rrt-connect (re-planned on the map)"].make_loop().iterations == replan
