import pytest

from cfplan.config import config_from_yaml, config_to_yaml, load_config
from cfplan.errors import ConfigError


def test_defaults_load_and_round_trip_through_yaml():
    cfg = load_config()
    assert cfg.perception.n_points == 2500
    assert config_from_yaml(config_to_yaml(cfg)) == cfg


def test_file_and_override_are_applied(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("camera:\n  width: 320\n")
    cfg = load_config(path, ["camera.height=240", "scenes.n_floating=[6, 7]"])
    assert cfg.camera.width == 320
    assert cfg.camera.height == 240
    assert cfg.scenes.n_floating == (6, 7)


def test_override_of_nested_dataclass_field():
    cfg = load_config(None, ["perception.workspace.lo=[-1, -1, 0]"])
    assert cfg.perception.workspace.lo == (-1.0, -1.0, 0.0)


@pytest.mark.parametrize(
    "override, key",
    [
        ("camera.widht=10", "camera.widht"),
        ("nosuchsection.x=1", "nosuchsection"),
        ("perception.workspace.low=[0,0,0]", "perception.workspace.low"),
    ],
)
def test_unknown_keys_are_rejected_by_name(override, key):
    with pytest.raises(ConfigError, match=f"unknown config key '{key}'"):
        load_config(None, [override])


def test_unknown_key_in_file_is_rejected(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("scenes:\n  n_flaoting: [1, 2]\n")
    with pytest.raises(ConfigError, match="scenes.n_flaoting"):
        load_config(path)


@pytest.mark.parametrize(
    "override",
    ["camera.width=wide", "camera.width=1.5", "scenes.n_floating=[1]", "camera.fov_deg=true"],
)
def test_wrong_types_are_rejected(override):
    with pytest.raises(ConfigError):
        load_config(None, [override])


def test_malformed_override_is_rejected():
    with pytest.raises(ConfigError, match="section.key=value"):
        load_config(None, ["camera.width"])


def test_one_number_fills_a_per_agent_list():
    cfg = load_config(None, ["planner.gains.k_cf=20"])
    assert cfg.planner.gains.k_cf == (20.0,) * 7
    assert cfg.planner.gains.k_r == load_config().planner.gains.k_r
    with pytest.raises(ConfigError, match="must be a list"):
        load_config(None, ["planner.gains.k_cf=high"])


def test_a_retired_key_names_its_successor_and_old_files_stay_readable():
    """verify.guide_time (a time budget) gave way to verify.guide_iterations: a user's config
    is told the new key; a file made before (its stored config holds the old key) is read."""
    with pytest.raises(ConfigError, match="retired: use verify.guide_iterations"):
        load_config(None, ["verify.guide_time=5"])
    old = config_to_yaml(load_config()).replace("verify:\n", "verify:\n  guide_time: 5.0\n")
    assert "guide_time" in old
    assert config_from_yaml(old) == load_config()
