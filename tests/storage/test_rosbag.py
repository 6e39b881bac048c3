"""A recorded stream as a ROS 2 bag: read as the folder stream it was written from; the
joint states interpolated to the frames' times; what is missing named in one line."""

from pathlib import Path

import numpy as np
import pytest

from cfplan.errors import CfplanError
from cfplan.storage.stream import read_stream

pytest.importorskip("rosbags")

from cfplan.storage.rosbag import write_bag  # noqa: E402

STREAM = Path(__file__).resolve().parents[2] / "examples" / "stream"


@pytest.fixture(scope="module")
def folder():
    return read_stream(STREAM)


def test_a_bag_reads_back_as_the_folder_stream_it_was_written_from(folder, tmp_path):
    frames = list(folder.frames())[:6]
    write_bag(tmp_path / "bag", folder.camera, frames)
    bag = read_stream(tmp_path / "bag")
    np.testing.assert_allclose(bag.t, folder.t[:6] - folder.t[0], atol=1e-9)
    np.testing.assert_allclose(bag.q, folder.q[:6], atol=1e-12)
    np.testing.assert_array_equal(bag.camera.K, folder.camera.K)
    # writable, as a folder stream's: a read-only K would compile the perception kernels twice
    assert bag.camera.K.flags.writeable
    np.testing.assert_allclose(bag.camera.base_T_camera, folder.camera.base_T_camera, atol=1e-12)
    assert bag.goal is None  # a bag holds no task: run --stream takes --goal
    for (_, want, _), (_, got, _) in zip(frames, bag.frames(), strict=True):
        np.testing.assert_array_equal(got, want)  # millimetres both ways


def test_joint_states_are_interpolated_to_each_frame(folder, tmp_path):
    (_, depth, _), = list(folder.frames())[:1]
    qa, qb = np.zeros(7), np.linspace(0.1, 0.7, 7)
    joints = [(0.0, qa), (0.2, qb)]
    write_bag(tmp_path / "bag", folder.camera, [(0.05, depth, qa), (0.1, depth, qa)], joints)
    bag = read_stream(tmp_path / "bag")
    np.testing.assert_allclose(bag.q[0], 0.25 * qb, atol=1e-12)
    np.testing.assert_allclose(bag.q[1], 0.5 * qb, atol=1e-12)


def test_without_the_camera_pose_the_bag_is_refused_unless_a_camera_file_gives_it(folder, tmp_path):
    import shutil

    frames = list(folder.frames())[:2]
    write_bag(tmp_path / "bag", folder.camera, frames, tf=False)
    with pytest.raises(CfplanError, match="no static transform"):
        read_stream(tmp_path / "bag")
    shutil.copy(STREAM / "camera.yaml", tmp_path / "bag" / "camera.yaml")
    bag = read_stream(tmp_path / "bag")
    np.testing.assert_allclose(bag.camera.base_T_camera, folder.camera.base_T_camera)


def test_a_damaged_bag_is_one_line(tmp_path):
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "metadata.yaml").write_text("rosbag2_bagfile_information: [\n")
    with pytest.raises(CfplanError, match="cannot read the ROS 2 bag"):
        read_stream(tmp_path / "bag")
