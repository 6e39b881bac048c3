"""The shared checks: boxes, parallel vectors, ranges."""

from cfplan.config.checks import BoxRegion, _ordered, _parallel, _within


class Ranges:
    span = (0.5, 0.2)
    low = (-1.0, 1.0)
    value = 3.0


def test_a_box_must_lie_below_its_top():
    assert BoxRegion((0, 0, 0), (1, 1, 1)).problems() == []
    assert [k for k, _ in BoxRegion((0, 0, 2), (1, 1, 1)).problems()] == ["lo"]


def test_parallel_views_and_zero_up():
    assert _parallel((0, 0, 1), (0, 0, 2), (0, 0, 0))
    assert _parallel((0, 0, 0), (1, 0, 0), (0, 0, 0))
    assert not _parallel((0, 0, 1), (1, 0, 1), (0, 0, 0))


def test_ordered_and_within_report_the_key():
    out = []
    _ordered(Ranges, out, "span", "low")  # span unordered, low below 0
    _within(Ranges, out, "value", 0.0, 2.0)
    assert [k for k, _ in out] == ["span", "low", "value"]
