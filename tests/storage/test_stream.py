"""A recorded stream: written and read back, and a malformed one refused with its reason."""

import numpy as np
import pytest

from cfplan.errors import CfplanError
from cfplan.storage.camera import CameraFile
from cfplan.storage.stream import read_stream, write_stream

K = np.array([[100.0, 0, 40], [0, 100.0, 30], [0, 0, 1]])
CAMERA = CameraFile(80, 60, K, 0.001, np.eye(4))


def a_stream(folder):
    depth = np.full((60, 80), 1.5, np.float32)
    frames = [(0.1 * k, depth, np.full(7, 0.01 * k) + [0, 0, 0, -2, 0, 2, 0]) for k in range(3)]
    write_stream(folder, CAMERA, (0.4, 0.1, 0.5), frames)


def test_a_stream_round_trips(tmp_path):
    a_stream(tmp_path / "s")
    s = read_stream(tmp_path / "s")
    assert s.t.tolist() == pytest.approx([0.0, 0.1, 0.2]) and s.q.shape == (3, 7)
    np.testing.assert_allclose(s.goal, (0.4, 0.1, 0.5))
    frames = list(s.frames())
    assert len(frames) == 3 and np.allclose(frames[1][1], 1.5) and np.allclose(frames[2][2], s.q[2])


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda d: (d / "frames.csv").write_text("t,file\n0,x.png\n"), "header"),
        (
            lambda d: (d / "frames.csv").write_text(
                (d / "frames.csv").read_text().replace("0.100000", "0.000000")
            ),
            "increase",
        ),
        (lambda d: (d / "camera.yaml").unlink(), "camera.yaml"),
        (lambda d: (d / "task.yaml").write_text("goal: [1, 2]\n"), "goal"),
    ],
)
def test_a_malformed_stream_is_refused(tmp_path, damage, message):
    a_stream(tmp_path / "s")
    damage(tmp_path / "s")
    with pytest.raises(CfplanError, match=message):
        read_stream(tmp_path / "s")
