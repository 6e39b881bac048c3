"""The robot, camera and perception sections check their own ranges when loaded."""

import pytest

from cfplan.config import load_config
from cfplan.errors import ConfigError
from tests.config.conftest import refused


@pytest.mark.parametrize(
    "override, key",
    [
        ("robot.limit_scale=1.2", "robot.limit_scale"),
        ("robot.home_q=[0, 0, 0, 0, 0, 0]", "robot.home_q"),  # six joints
        ("robot.home_q=[0, 0, 0, 0.5, 0, 2, 0]", "robot.home_q"),  # joint 4 above its limit
        ("camera.shell_elevation_deg=[30, 95]", "camera.shell_elevation_deg"),
        ("perception.voxel_radius=0.9", "perception.voxel_radius"),
        ("perception.visibility_pitch=0.001", "perception.visibility_pitch"),
    ],
)
def test_bad_values_are_refused_naming_the_key(override, key):
    refused(override, key)


def test_an_up_vector_along_the_view_is_refused():
    view = ["camera.eye=[0.4, 0, 1.5]", "camera.target=[0.4, 0, 0]"]
    with pytest.raises(ConfigError, match=r"camera\.up"):
        load_config(None, [*view, "camera.up=[0, 0, 1]"])
    assert load_config(None, [*view, "camera.up=[1, 0, 0]"]).camera.up == (1.0, 0.0, 0.0)


def test_limit_scale_one_is_the_robot_itself():
    assert load_config(None, ["robot.limit_scale=1"]).robot.limit_scale == 1.0
