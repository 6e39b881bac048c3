"""cfplan run --stream: the shipped example stream replayed frame by frame reaches its goal;
the commands and the summary are written whole."""

import csv
import json
from pathlib import Path

import numpy as np

from cfplan.robot.kinematics import ee_position
from cfplan.stages.run_stream import COMMAND_COLUMNS, RunStreamRequest, run
from cfplan.storage.stream import read_stream

STREAM = Path(__file__).resolve().parents[2] / "examples" / "stream"


def test_the_example_stream_is_replayed_to_its_goal(tmp_path, smoke_cfg):
    from cfplan.config import load_config

    cfg = load_config(None, ["camera.width=320", "camera.height=240"])
    result = run(RunStreamRequest(stream=STREAM, out=tmp_path / "run", gains="default"), cfg)
    assert result.reached
    with open(tmp_path / "run" / "commands.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == COMMAND_COLUMNS and len(rows) == len(result.statuses) + 1
    last_q = np.array([float(v) for v in rows[-1][7:14]])
    goal = read_stream(STREAM).goal
    assert np.linalg.norm(ee_position(last_q) - goal) <= cfg.rollout.stop_distance + 1e-6
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["final_status"] == "reached" and summary["frames"] == len(result.statuses)


def test_gif_writes_one_frame_per_tick_and_the_commands_keep_the_limits(tmp_path):
    """With the shipped model (which recorded the stream) the loop commands what the stream's
    joint states followed: no resync, every sample within the limits."""
    from PIL import Image

    from cfplan.config import load_config
    from cfplan.stages.run_stream import RunStreamRequest

    cfg = load_config(None, ["camera.width=320", "camera.height=240"])
    out = tmp_path / "run"
    result = run(RunStreamRequest(stream=STREAM, out=out, gif=True), cfg)
    with Image.open(out / "map.gif") as gif:
        assert gif.n_frames == len(result.statuses)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["worst_limit_ratio"] <= 0.8 + 1e-6 and summary["resyncs"] == 0
    assert not result.limit_problem


def test_the_stream_as_a_ros2_bag_gives_the_same_commands(tmp_path):
    """The example stream written as a ROS 2 bag and replayed with --goal: every command as
    from the folder (the bag's times start at 0, as the folder's do)."""
    import pytest

    pytest.importorskip("rosbags")
    from cfplan.config import load_config
    from cfplan.storage.rosbag import write_bag

    cfg = load_config(None, ["camera.width=320", "camera.height=240"])
    folder = read_stream(STREAM)
    assert folder.t[0] == 0.0
    write_bag(tmp_path / "bag", folder.camera, list(folder.frames()))
    runs = {}
    for name, path in (("folder", STREAM), ("bag", tmp_path / "bag")):
        request = RunStreamRequest(stream=path, out=tmp_path / f"run_{name}", gains="default",
                                   goal=folder.goal)  # fmt: skip
        runs[name] = run(request, cfg)
    assert runs["bag"].statuses == runs["folder"].statuses
    folder_rows = (tmp_path / "run_folder" / "commands.csv").read_text().splitlines()
    bag_rows = (tmp_path / "run_bag" / "commands.csv").read_text().splitlines()
    strip = [",".join(r.split(",")[:3] + r.split(",")[7:]) for r in folder_rows]  # no timings
    assert [",".join(r.split(",")[:3] + r.split(",")[7:]) for r in bag_rows] == strip
