import numpy as np
import pytest

from cfplan.config import load_config
from cfplan.errors import CfplanError
from cfplan.planner.gains import default_gains
from cfplan.storage.gains import load_gains, save_gains_yaml

CFG = load_config().planner


def test_yaml_round_trip(tmp_path):
    p = default_gains(CFG) * np.linspace(0.5, 1.5, 36)
    path = tmp_path / "g.yaml"
    save_gains_yaml(path, p, note="test")
    np.testing.assert_allclose(load_gains(str(path), CFG), p, atol=1e-6)


def test_group_form_broadcasts_scalars(tmp_path):
    path = tmp_path / "g.yaml"
    path.write_text("k_p: 2\nk_v: 3\nk_cf: 4\nk_manip: 0\nk_r: [1,1,1,1,1,1,2]\nr_d: 0.3\n")
    p = load_gains(str(path), CFG)
    assert p[0] == 2 and p[7] == 3 and p[34] == 2 and p[35] == 0.3


@pytest.mark.parametrize(
    "text, needle",
    [
        ("k_p: 2\n", "missing key"),
        ("k_p: 2\nk_v: 1\nk_cf: 1\nk_manip: 1\nk_r: 1\nr_d: 0.3\nextra: 1\n", "unknown key"),
        ("gains: [a, b]\n", "must be numbers"),
        ("- 1\n- 2\n", "must hold"),
    ],
)
def test_bad_gain_files(tmp_path, text, needle):
    path = tmp_path / "g.yaml"
    path.write_text(text)
    with pytest.raises(CfplanError, match=needle):
        load_gains(str(path), CFG)
