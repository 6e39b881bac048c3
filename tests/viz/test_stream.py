"""The closed loop's animation: one frame per tick, all framed alike, the status written."""

import numpy as np
from PIL import Image

from cfplan.robot.kinematics import arm_spheres, ee_position
from cfplan.viz.stream import SIZE, Snapshot, stream_frames, write_stream_gif

HOME = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])
GOAL = np.array([0.45, 0.35, 0.35])


def snapshots(n: int) -> list[Snapshot]:
    voxels = np.column_stack(
        [np.random.default_rng(0).uniform(0.3, 0.6, (50, 3)), np.full(50, 0.02)]
    )
    out = []
    for k in range(n):
        q = HOME + 0.05 * k
        status = "moving" if k < n - 1 else "stopped-unsafe"
        out.append(Snapshot(0.1 * k, status, voxels, arm_spheres(q), ee_position(q)))
    return out


def test_one_frame_per_tick_with_the_goal_drawn_in_red():
    frames = stream_frames(snapshots(3), GOAL)
    assert len(frames) == 3 and all(f.size == SIZE for f in frames)
    pixels = np.asarray(frames[0])
    red = (pixels[..., 0] > 200) & (pixels[..., 1] < 60) & (pixels[..., 2] < 60)
    assert red.sum() > 20  # the goal's star
    assert not np.array_equal(np.asarray(frames[0]), np.asarray(frames[2]))  # the arm moved


def test_the_gif_holds_every_frame(tmp_path):
    write_stream_gif(tmp_path / "map.gif", snapshots(4), GOAL, 0.1)
    with Image.open(tmp_path / "map.gif") as gif:
        assert gif.n_frames == 4 and gif.info["duration"] == 100
    assert [p.name for p in tmp_path.iterdir()] == ["map.gif"]  # no temporary left
