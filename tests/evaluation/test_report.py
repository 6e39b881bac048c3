"""report.md: the learned model, the oracle and the verified methods set against their rivals."""

from __future__ import annotations

import numpy as np


def test_the_report_sets_learned_against_each_baseline():
    from cfplan.evaluation.report import report_markdown

    arrays = {
        "default": method([0, 0, 0, 1, 1, 1]),
        "learned": method([1, 1, 1, 1, 1, 1]),
        "best fixed": method([1, 1, 1, 1, 1, 0]),
    }
    family = np.array(["bin"] * 3 + ["cage"] * 3)
    text = report_markdown(arrays, family, "")
    section = text.split("## Learned (K = 1) against the baselines")[1].split("\n## ")[0]
    rows = {line.split(" | ")[0]: line for line in section.splitlines() if line.startswith("| l")}
    # all, bin, cage: learned wins 3 of 6 over the default (all on bins), 1 of 6 over best fixed
    assert rows["| learned - default"].count("+50") == 1 and "+100 [+100, +100]" in section
    assert "| +17 [" in rows["| learned - best fixed"]
    assert "| +0 [+0, +0] | +33 [" in rows["| learned - best fixed"]
    no_rivals = report_markdown({"default": arrays["default"]}, family, "")
    assert "against the baselines" not in no_rivals


def test_the_report_sets_the_oracle_against_the_same_baselines():
    from cfplan.evaluation.report import ORACLE, report_markdown

    arrays = {"best fixed": method([1, 0, 0, 1]), ORACLE: method([1, 1, 0, 1])}
    text = report_markdown(arrays, np.array(["bin"] * 4), "")
    section = text.split("## The oracle against the same baselines")[1].split("\n## ")[0]
    assert f"| {ORACLE} - best fixed | +25 [" in section
    assert "oracle against" not in report_markdown(
        {"best fixed": arrays["best fixed"]}, np.array(["bin"] * 4), ""
    )


def test_the_report_sets_verified_methods_against_the_fixed_baselines():
    from cfplan.evaluation.report import report_markdown

    arrays = {
        "default": method([0, 0, 0, 0]),
        "best fixed": method([1, 0, 0, 1]),
        "learned+verify (K=8)": method([1, 1, 1, 1]),
    }
    text = report_markdown(arrays, np.array(["bin"] * 4), "")
    section = text.split("## Verified candidates against the fixed baselines")[1]
    rows = [line for line in section.split("\n## ")[0].splitlines() if line.startswith("| l")]
    assert rows == [r for r in rows if "- best fixed | +50 [" in r] and len(rows) == 1
    assert "learned+verify (K=8) - default" not in section  # the table above has it


def method(success: list[int]) -> dict[str, np.ndarray]:
    """One method's metrics over len(success) scenes: zeros but the successes given."""
    from cfplan.storage.results import METRICS, NO_TICKS

    values = {k: np.zeros(len(success)) for k in METRICS}
    values |= {k: np.full(len(success), v) for k, v in NO_TICKS.items()}  # planned once
    values["success"] = np.array(success, float)
    return values


def test_a_closed_loop_gets_its_ticks_reported_and_methods_planned_once_do_not():
    from cfplan.evaluation.report import report_markdown

    loop = method([1, 1, 0, 1])
    loop |= {"stops": np.array([0.0, 2, 5, 1]), "duration": np.array([3.0, 4, 12, 5])}
    loop |= {"tick_p50": np.array([0.02, 0.022, 0.018, 0.03]), "tick_p99": np.full(4, 0.031)}
    loop["tick_p99"][2] = 0.055
    loop["tick_first"] = np.array([0.2, 0.3, 0.25, 1.5])
    loop["replan_late"] = np.array([0.0, 0.0, 1.25, 0.0])
    text = report_markdown(
        {"default": method([1, 0, 1, 1]), "closed-loop": loop}, np.array(["shelf"] * 4), ""
    )
    section = text.split("## Closed loop: ticks")[1].split("\n## ")[0]
    rows = [line for line in section.splitlines() if line.startswith("| ") and "---" not in line]
    assert rows[1:] == ["| closed-loop | 2 | 5 | 21.0 | 55.0 | 275.0 / 1500.0 | 1.25 | 4.00 |"]
    assert "## Closed loop" not in report_markdown({"default": method([1])}, np.array(["bin"]), "")


def test_each_methods_success_carries_its_bootstrap_interval():
    from cfplan.evaluation.report import report_markdown

    arrays = {"default": method([1, 0, 1, 1]), "learned": method([1, 1, 1, 1])}
    text = report_markdown(arrays, np.array(["shelf"] * 4), "")
    rows = {line.split(" | ")[0]: line for line in text.splitlines() if line.startswith("| ")}
    assert "| 75% [" in rows["| default"] and "| 100% [100%, 100%] |" in rows["| learned"]


def test_scenes_with_a_mover_say_how_it_was_judged():
    from cfplan.evaluation.report import MOVING_DEFINITIONS, report_markdown

    runs, family = {"default": method([1, 0])}, np.array(["bin", "bin"])
    moving = report_markdown(runs, family, "", np.array(["cross", "none"]))
    assert MOVING_DEFINITIONS in moving and "## Success by moving obstacle" in moving
    for motion in (None, np.array(["none", "none"])):
        assert MOVING_DEFINITIONS not in report_markdown(runs, family, "", motion)
