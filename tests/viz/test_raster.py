"""The Pillow trajectory picture: what it draws where, and that writing one needs no
matplotlib."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from cfplan.config import load_config
from cfplan.sim.rollout import Rollout, path_cost
from cfplan.viz.raster import SIZE, autumn, nice_ticks, trajectory_picture, write_trajectory_picture
from tests.conftest import run_python

ROOT = Path(__file__).resolve().parents[2]


def straight_rollout(goal: np.ndarray) -> Rollout:
    """A 50-step straight end-effector path from (0.3, 0, 0.5) to the goal (3,)."""
    t = np.linspace(0.0, 2.0, 50)
    ee = np.linspace([0.3, 0.0, 0.5], goal, 50)
    clear = np.linspace(0.2, 0.05, 50)
    cost = path_cost(ee, clear, goal, False, load_config())
    zeros = np.zeros(50, np.int64)
    return Rollout(t, np.zeros((50, 7)), ee, ee.copy(), clear, zeros, False, True, cost, 0.1)


def colour_pixels(image: Image.Image, colour, tolerance: int = 40) -> int:
    a = np.asarray(image.convert("RGB"), int)
    return int(np.sum(np.all(np.abs(a - np.asarray(colour)) <= tolerance, axis=2)))


def test_nice_ticks_are_round_and_inside():
    for lo, hi in [(0.0, 0.3), (-0.013, 0.151), (0.0, 4.1), (2.0, 2.0)]:
        ticks = nice_ticks(lo, hi)
        assert len(ticks) >= 1 and np.all(ticks >= lo - 1e-9) and np.all(ticks <= hi + 1e-9)
        steps = np.diff(ticks)
        assert np.allclose(steps, steps[0]) if len(steps) else True
    assert list(nice_ticks(0.0, 0.3, 4)) == [0.0, 0.1, 0.2, 0.3]
    assert "-0" not in [f"{t:g}" for t in nice_ticks(-1e-12, 1.0)]


def test_autumn_runs_from_red_to_yellow():
    c = autumn(np.array([0.0, 0.5, 1.0, 2.0]))
    assert c.tolist() == [[255, 0, 0], [255, 127, 0], [255, 255, 0], [255, 255, 0]]


def test_picture_draws_the_path_and_only_near_voxels():
    goal = np.array([0.6, 0.2, 0.3])
    r = straight_rollout(goal)
    near = np.array([[0.45, 0.1, 0.4, 0.03]])  # on the path: drawn pure red
    far = np.array([[0.45, 0.1, 1.4, 0.03]])  # 1 m above it: left out
    bare = trajectory_picture(r, np.zeros((0, 4)), goal, "t")
    with_near = trajectory_picture(r, near, goal, "t")
    with_far = trajectory_picture(r, far, goal, "t")
    assert bare.size == SIZE
    assert colour_pixels(bare, (31, 119, 180), 10) > 500  # the blue path (and its curve)
    assert colour_pixels(bare, (214, 39, 40), 10) > 50  # the goal star
    assert colour_pixels(with_near, (255, 0, 0), 5) > colour_pixels(bare, (255, 0, 0), 5) + 20
    assert np.array_equal(np.asarray(with_far), np.asarray(bare))


def test_written_atomically_without_matplotlib(tmp_path):
    """plan --depth with its picture, in a fresh interpreter: a PNG, no temporary file
    left beside it, and matplotlib never imported."""
    code = (
        "import sys, numpy as np, yaml\n"
        "from pathlib import Path\n"
        "from cfplan.config import load_config\n"
        "from cfplan.api import EXAMPLES as ex, PlanRequest\n"
        "from cfplan.stages.plan_depth import PlanDepthRequest, run\n"
        f"out = Path({str(tmp_path / 'run')!r})\n"
        "task = yaml.safe_load((ex / 'task_0.yaml').read_text())\n"
        "ask = PlanRequest(goal=task['goal'], start_q=task['start_q'])\n"
        "run(PlanDepthRequest(depth=ex / 'depth_0.png', camera=ex / 'camera_0.yaml', out=out,\n"
        "    plan=ask, gains='default'), load_config())\n"
        "assert 'matplotlib' not in sys.modules, 'matplotlib was imported'\n"
    )
    run_python(code)
    files = sorted(p.name for p in (tmp_path / "run").iterdir())
    assert "trajectory.png" in files and not [f for f in files if "tmp" in f], files
    with Image.open(tmp_path / "run" / "trajectory.png") as im:
        assert im.format == "PNG" and im.size == SIZE
    write_trajectory_picture(
        tmp_path / "again.png",
        straight_rollout(np.ones(3) * 0.5),
        np.zeros((0, 4)),
        np.ones(3) * 0.5,
        "x",
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["again.png", "run"]
