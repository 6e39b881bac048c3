"""The planner, rollout, cost and verify sections check their own ranges when loaded."""

import pytest

from cfplan.config import load_config
from tests.config.conftest import refused


@pytest.mark.parametrize(
    "override, key",
    [
        ("planner.gains.r_d=3", "planner.gains.r_d"),
        ("planner.gains.k_v=[1, 1, 1]", "planner.gains.k_v"),  # not one per agent
        ("planner.tick=0.001", "planner.tick"),  # below dt
        ("planner.heuristics=[goal, goal, goal, goal, goal, goal, teleport]", "planner.heuristics"),
        ("rollout.stop_distance=0.5", "rollout.stop_distance"),
        ("cost.w_cl=-1", "cost.w_cl"),
        ("cost.success_distance=0.5", "cost.success_distance"),
        ("verify.give_way_time=-1", "verify.give_way_time"),
        ("verify.unseen=maybe", "verify.unseen"),
    ],
)
def test_bad_values_are_refused_naming_the_key(override, key):
    refused(override, key)


def test_one_number_fills_every_agent():
    assert load_config(None, ["planner.gains.k_cf=3"]).planner.gains.k_cf == (3.0,) * 7
