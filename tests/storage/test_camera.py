"""Camera files and depth PNGs: what is written is read back, and a camera built in code is
checked like one read from a file."""

import numpy as np
import pytest

from cfplan.errors import CfplanError
from cfplan.storage.camera import CameraFile, read_camera, read_depth, write_camera, write_depth_png

K = np.array([[200.0, 0, 80], [0, 200.0, 60], [0, 0, 1]])


def test_camera_and_depth_round_trip(tmp_path):
    pose = np.eye(4)
    pose[:3, 3] = (1.2, -0.3, 0.9)
    write_camera(tmp_path / "camera.yaml", 160, 120, K, 0.001, pose)
    cam = read_camera(tmp_path / "camera.yaml")
    assert (cam.width, cam.height, cam.depth_scale) == (160, 120, 0.001)
    np.testing.assert_allclose(cam.K, K)
    np.testing.assert_allclose(cam.base_T_camera, pose)
    depth = np.random.default_rng(0).uniform(0.3, 2.5, (120, 160)).astype(np.float32)
    depth[5, 7] = 0.0  # no return
    write_depth_png(tmp_path / "depth.png", depth, 0.001)
    back = read_depth(tmp_path / "depth.png", cam)
    assert back[5, 7] == 0.0
    assert np.abs(back - depth).max() <= 0.0005 + 1e-6  # millimetre units, rounded


def test_a_depth_image_of_another_size_is_refused(tmp_path):
    write_camera(tmp_path / "camera.yaml", 160, 120, K, 0.001, np.eye(4))
    write_depth_png(tmp_path / "depth.png", np.ones((60, 80), np.float32), 0.001)
    with pytest.raises(CfplanError):
        read_depth(tmp_path / "depth.png", read_camera(tmp_path / "camera.yaml"))


def test_a_camera_built_in_code_is_checked():
    bent = np.eye(4)
    bent[0, 0] = 2.0  # not a rotation
    with pytest.raises(CfplanError):
        CameraFile(160, 120, K, 0.001, bent)
    with pytest.raises(CfplanError):
        CameraFile(160, 120, K, 5.0, np.eye(4))  # depth_scale of 5 m per unit
