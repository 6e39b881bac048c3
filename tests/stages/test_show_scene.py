"""show-scene draws a scene of every family (in process: the stage, not the CLI)."""

import pytest

from cfplan.config import FAMILIES, replace_section
from cfplan.stages.gen_scenes import run as generate_scenes
from cfplan.stages.show_scene import run as show_scene


@pytest.mark.parametrize("family", FAMILIES)
def test_show_scene_draws_every_family(smoke_cfg, tmp_path, family):
    scenes = tmp_path / f"{family}.h5"
    generate_scenes(replace_section(smoke_cfg, "scenes", family=family), 1, 3, scenes)
    png = show_scene(scenes, 0, tmp_path / f"{family}.png")
    assert png.read_bytes()[:4] == b"\x89PNG" and png.stat().st_size > 10_000
    if family == "paper":  # its own picture it redraws (a user's photo it refuses)
        assert show_scene(scenes, 0, png) == png
