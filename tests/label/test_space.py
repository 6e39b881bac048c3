import numpy as np
import pytest

from cfplan.config import load_config, replace_section
from cfplan.label import space as S  # noqa: N812
from cfplan.planner.gains import default_gains

CFG = load_config()


@pytest.mark.parametrize("kind", S.SPACES)
def test_default_gains_lie_inside_both_spaces(kind):
    lc = replace_section(CFG, "label", space=kind).label
    S.check_inside(lc, default_gains(CFG.planner))
    lo, hi = S.bounds(lc)
    assert len(lo) == len(S.parameter_names(kind)) == (36 if kind == "per_agent" else 6)
    assert np.all(lo < hi)


def test_shared_point_expands_to_36_gains():
    x = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 0.3])
    p = S.to_gains(x, "shared")
    assert p.shape == (36,)
    np.testing.assert_array_equal(p[:7], 1.0)
    np.testing.assert_array_equal(p[28:35], 5.0)
    assert p[35] == 0.3
    np.testing.assert_array_equal(S.from_gains(p, "shared"), x)


def test_out_of_bounds_gains_are_named():
    p = default_gains(CFG.planner)
    p[14] = 1000.0
    with pytest.raises(ValueError, match="k_cf_0 = 1000"):
        S.check_inside(CFG.label, p)


def test_hebo_space_is_log_scale_for_gains_only():
    params = S.hebo_params(CFG.label)
    assert {p["type"] for p in params[:-1]} == {"pow"}
    assert params[-1]["name"] == "r_d" and params[-1]["type"] == "num"
