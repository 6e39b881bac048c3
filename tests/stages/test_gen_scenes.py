import numpy as np
import pybullet
import pytest

from cfplan.config import replace_section
from cfplan.core.geometry import clearance
from cfplan.scenes.sampling import straight_line_blocked
from cfplan.sim.world import SimWorld
from cfplan.stages.gen_scenes import run as generate_scenes
from cfplan.storage.scenes import ScenesFile


def read_all(path):
    with ScenesFile(path) as f:
        return {k: f.read(k) for k in f.indices}


def assert_same_scene(a, b):
    for name in ("depth", "points", "voxels", "start_q", "goal", "intrinsics", "base_T_camera"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    np.testing.assert_array_equal(a.primitives.position, b.primitives.position)


def test_same_seed_gives_identical_scenes(smoke_cfg, smoke_scenes, tmp_path):
    again = tmp_path / "again.h5"
    generate_scenes(smoke_cfg, 4, 123, again)
    first, second = read_all(smoke_scenes), read_all(again)
    assert sorted(first) == [0, 1, 2, 3]
    for k in first:
        assert_same_scene(first[k], second[k])


def test_scene_k_does_not_depend_on_n(smoke_cfg, smoke_scenes, tmp_path):
    bigger = tmp_path / "eight.h5"
    generate_scenes(smoke_cfg, 8, 123, bigger)
    assert_same_scene(read_all(smoke_scenes)[2], read_all(bigger)[2])


def test_resume_generates_only_the_missing_scenes(smoke_cfg, smoke_scenes, tmp_path):
    path = tmp_path / "grow.h5"
    assert generate_scenes(smoke_cfg, 2, 123, path) == (2, 0)
    assert generate_scenes(smoke_cfg, 4, 123, path) == (2, 2)
    grown, ref = read_all(path), read_all(smoke_scenes)
    for k in range(4):
        assert_same_scene(grown[k], ref[k])


def test_every_scene_is_valid(smoke_cfg, smoke_scenes):
    sc, ws = smoke_cfg.scenes, smoke_cfg.perception.workspace
    with SimWorld() as world:
        probe_shape = world.client.createCollisionShape(pybullet.GEOM_SPHERE, radius=0.01)
        probe = world.client.createMultiBody(0.0, probe_shape)
        for rec in read_all(smoke_scenes).values():
            world.set_obstacles(rec.primitives)
            world.set_q(rec.start_q)
            assert world.arm_min_distance(0.1) > 0.0, "start arm touches an obstacle"
            assert clearance(rec.goal, rec.primitives)[0] >= sc.goal_clearance
            q_goal = world.inverse_kinematics(rec.goal, rec.start_q)
            world.set_q(q_goal)
            assert np.linalg.norm(world.ee_position() - rec.goal) < 0.01
            assert world.arm_min_distance(0.1) > 0.0, "goal arm touches an obstacle"
            world.set_q(rec.start_q)
            np.testing.assert_allclose(world.ee_position(), rec.start_ee)
            assert rec.points.shape == (2500, 3)
            assert np.all(np.isfinite(rec.points))
            near_robot = 0
            for p in rec.points:
                world.client.resetBasePositionAndOrientation(probe, p.tolist(), [0, 0, 0, 1])
                near_robot += bool(world.client.getClosestPoints(world.robot, probe, 0.0))
            assert near_robot == 0, "points within 1 cm of the robot"
            assert len(rec.voxels) > 0
            assert np.all(rec.voxels[:, :3] >= np.array(ws.lo))
            assert np.all(rec.voxels[:, :3] <= np.array(ws.hi))
            assert rec.depth.shape == (smoke_cfg.camera.height, smoke_cfg.camera.width)
            n_floating = len(rec.primitives) - 3
            assert sc.n_floating[0] <= n_floating <= sc.n_floating[1]


def test_other_seed_on_existing_file_is_refused(smoke_cfg, smoke_scenes):
    from cfplan.errors import StoreError

    with pytest.raises(StoreError, match="root_seed"):
        generate_scenes(smoke_cfg, 4, 999, smoke_scenes)


CELLS = ["shelf", "cubby", "cage", "bin", "table"]


@pytest.fixture(scope="module")
def cell_scenes(tmp_path_factory, smoke_cfg):
    """Two smoke scenes of every workcell family, seed 9."""
    root = tmp_path_factory.mktemp("cells")
    paths = {}
    for family in CELLS:
        paths[family] = root / f"{family}.h5"
        cfg = replace_section(smoke_cfg, "scenes", family=family)
        generate_scenes(cfg, 2, 9, paths[family])
    return paths


@pytest.mark.parametrize("family", CELLS)
def test_workcell_scenes_have_pre_grasp_goals_and_clear_arm_poses(smoke_cfg, cell_scenes, family):
    sc = smoke_cfg.scenes
    lo, hi = sc.surface_distance
    with SimWorld() as world:
        for rec in read_all(cell_scenes[family]).values():
            assert rec.family == family
            gap = clearance(rec.goal, rec.primitives)[0]
            assert lo - 1e-9 <= gap <= hi + 1e-9
            assert rec.goal_clearance == pytest.approx(gap)
            assert rec.straight_blocked == straight_line_blocked(
                rec.start_ee, rec.goal, rec.primitives
            )
            assert rec.attempts >= 1
            world.set_obstacles(rec.primitives)
            world.set_q(rec.goal_q)
            assert np.linalg.norm(world.ee_position() - rec.goal) <= 0.01
            assert world.arm_min_distance(0.1) >= sc.goal_arm_clearance - 1e-6
            world.set_q(rec.start_q)
            assert world.arm_min_distance(0.1) >= sc.arm_clearance - 1e-6
            assert len(rec.voxels) > 0


def test_workcell_scene_k_depends_on_config_family_seed_and_k_only(
    smoke_cfg, cell_scenes, tmp_path
):
    cfg = replace_section(smoke_cfg, "scenes", family="bin")
    path = tmp_path / "bins.h5"
    generate_scenes(cfg, 3, 9, path)
    assert_same_scene(read_all(cell_scenes["bin"])[1], read_all(path)[1])
    other = tmp_path / "tables.h5"
    generate_scenes(replace_section(smoke_cfg, "scenes", family="table"), 1, 9, other)
    assert not np.array_equal(read_all(other)[0].goal, read_all(path)[0].goal)


def test_mixed_stores_each_scenes_family(smoke_cfg, tmp_path):
    cfg = replace_section(smoke_cfg, "scenes", family="mixed")
    path = tmp_path / "mixed.h5"
    generate_scenes(cfg, 6, 4, path)
    drawn = {rec.family for rec in read_all(path).values()}
    assert len(drawn) >= 2 and drawn <= {"paper", *CELLS}


def test_resume_checks_only_the_sections_that_make_scenes(smoke_cfg, tmp_path):
    """A setting that does not change scenes (train, planner) may differ on resume; one
    that does (camera) is refused. The fingerprint labels check follows the same rule."""
    from cfplan.errors import StoreError

    path = tmp_path / "grow.h5"
    generate_scenes(smoke_cfg, 1, 5, path)
    with ScenesFile(path) as f:
        before = f.fingerprint
    other = replace_section(smoke_cfg, "train", epochs=3)
    other = replace_section(other, "planner", approach_distance=0.25)
    assert generate_scenes(other, 2, 5, path) == (1, 1)
    with ScenesFile(path) as f:
        assert f.fingerprint == before
    with pytest.raises(StoreError, match="scene_config"):
        generate_scenes(replace_section(smoke_cfg, "camera", width=80), 3, 5, path)
