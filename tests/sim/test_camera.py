"""Camera placement: the paper's fixed camera, or a pose per scene on a shell."""

import numpy as np

from cfplan.config import load_config
from cfplan.sim.camera import Camera, shell_pose
from cfplan.stages.gen_scenes import run as generate_scenes
from cfplan.storage.scenes import ScenesFile
from tests.conftest import SMOKE

SHELL = ["camera.placement=shell"]


def test_shell_poses_lie_on_the_shell_and_look_at_the_target():
    cfg = load_config(None, SHELL).camera
    target = np.array(cfg.target)
    rng = np.random.default_rng(0)
    for _ in range(200):
        T = shell_pose(cfg, rng)
        eye, axis = T[:3, 3], T[:3, 2]
        assert cfg.shell_distance[0] - 1e-9 <= np.linalg.norm(eye - target) <= cfg.shell_distance[1]
        elevation = np.degrees(np.arcsin((eye - target)[2] / np.linalg.norm(eye - target)))
        assert cfg.shell_elevation_deg[0] - 1e-6 <= elevation <= cfg.shell_elevation_deg[1] + 1e-6
        # the optical axis passes within the jitter box of the target
        to_target = target - eye
        miss = np.linalg.norm(to_target - (to_target @ axis) * axis)
        assert miss <= np.sqrt(3) * cfg.target_jitter + 1e-9
        np.testing.assert_allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-12)


def test_fixed_is_the_paper_camera():
    cfg = load_config().camera
    cam = Camera.from_config(cfg)
    np.testing.assert_allclose(cam.base_T_camera[:3, 3], cfg.eye)


def test_shell_scenes_have_their_own_camera_and_stay_a_function_of_the_index(tmp_path):
    cfg = load_config(SMOKE, SHELL)
    generate_scenes(cfg, 3, 11, tmp_path / "a.h5")
    generate_scenes(cfg, 2, 11, tmp_path / "b.h5")
    with ScenesFile(tmp_path / "a.h5") as a, ScenesFile(tmp_path / "b.h5") as b:
        poses = [a.read(k).base_T_camera for k in a.indices]
        for k in b.indices:
            np.testing.assert_array_equal(a.read(k).base_T_camera, b.read(k).base_T_camera)
            np.testing.assert_array_equal(a.read(k).voxels, b.read(k).voxels)
        assert all(len(a.read(k).voxels) > 0 for k in a.indices)
    assert not np.allclose(poses[0], poses[1]) and not np.allclose(poses[1], poses[2])
