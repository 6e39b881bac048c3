"""The 36-vector: its groups, its checks and its names."""

import numpy as np
import pytest

from cfplan.config import load_config
from cfplan.constants import GAIN_GROUPS, N_AGENTS
from cfplan.planner import gains as G  # noqa: N812


def test_groups_round_trip_through_the_vector():
    values = {g: list(np.arange(N_AGENTS) + 10 * i + 1.0) for i, g in enumerate(GAIN_GROUPS)}
    p = G.from_groups(values, r_d=0.3)
    table = G.per_agent(p)
    assert p.shape == (G.N_GAINS,) == (36,) and G.shell_radius(p) == 0.3
    for i, g in enumerate(GAIN_GROUPS):
        np.testing.assert_array_equal(table[:, i], values[g])
        np.testing.assert_array_equal(p[G.group_slice(g)], values[g])
    assert G.names()[G.group_slice("k_cf").start] == "k_cf[0]" and G.names()[-1] == "r_d"


@pytest.mark.parametrize(
    "change, message",
    [({"k_p": -1.0}, "negative"), ({"k_v": 0.0}, "k_v"), ({"r_d": 0.0}, "r_d")],
)
def test_validate_refuses_what_the_planner_cannot_run(change, message):
    p = G.default_gains(load_config().planner).copy()
    if "r_d" in change:
        p[G.R_D] = change["r_d"]
    else:
        name, value = next(iter(change.items()))
        p[G.group_slice(name)][2] = value
    with pytest.raises(ValueError, match=message):
        G.validate(p)


def test_validate_refuses_other_sizes_and_non_finite_values():
    with pytest.raises(ValueError, match="36 entries"):
        G.validate(np.ones(35))
    with pytest.raises(ValueError, match="finite"):
        G.validate(np.full(36, np.nan))
