"""One whole scene is a function of (config, seed, index): the same in any world, any order."""

import numpy as np

from cfplan.scenes.generate import fixed_camera, generate_one


def test_the_same_scene_whatever_was_generated_before(world, smoke_cfg):
    camera = fixed_camera(smoke_cfg)
    first = generate_one(world, camera, smoke_cfg, 11, 2)
    generate_one(world, camera, smoke_cfg, 11, 5)  # another scene in between
    again = generate_one(world, camera, smoke_cfg, 11, 2)
    assert np.array_equal(first.scene.start_q, again.scene.start_q)
    assert np.array_equal(first.scene.goal, again.scene.goal)
    assert np.array_equal(first.image.depth, again.image.depth)
    assert np.array_equal(first.perception.voxels, again.perception.voxels)


def test_the_start_is_clear_and_the_goal_reached_by_its_pose(world, smoke_cfg):
    from cfplan.robot.kinematics import ee_position

    made = generate_one(world, fixed_camera(smoke_cfg), smoke_cfg, 3, 0)
    world.set_obstacles(made.scene.primitives)
    assert not world.contact_at(made.scene.start_q)
    assert np.linalg.norm(ee_position(made.scene.goal_q) - made.scene.goal) <= 0.01


def test_a_scene_no_motion_fits_is_drawn_again_instead_of_failing_the_run(world):
    """Seed 7500, scene 2 (mixed family, mixed motions): its first scene leaves no room for a
    mover clear of the arm's start (the run used to stop there); another scene is drawn."""
    from cfplan.config import load_config

    cfg = load_config(None, ["scenes.family=mixed", "scenes.motion=mixed"])
    made = generate_one(world, fixed_camera(cfg), cfg, 7500, 2)
    assert made.scene.mover is not None and made.scene.attempts >= 2
    world.set_obstacles(made.scene.primitives)
    world.set_q(made.scene.start_q)
    assert world.arm_min_distance(0.5) > 0.0
