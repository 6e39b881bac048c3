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


DEEP_TABLE = [
    "scenes.table.under_probability=1",
    "scenes.table.under_reach=[0.2,0.4]",
    "scenes.table.top=[0.45,0.6]",
    "scenes.max_attempts=15",
]


def test_random_ik_rests_reach_goals_deep_under_a_table_and_are_drawn_only_when_needed(world):
    """IK from the start and home poses finds no clear pose for goals 0.2-0.4 m under a
    table top (the forearm rises through it); scenes.ik_random_seeds rest poses do. Where
    the two fixed poses suffice, the option draws nothing: those scenes stay as they were."""
    from cfplan.config import load_config
    from cfplan.robot.kinematics import ee_position
    from cfplan.scenes import families
    from cfplan.scenes.generate import _sample_surface_goal

    plain = load_config(None, DEEP_TABLE)
    seeded = load_config(None, [*DEEP_TABLE, "scenes.ik_random_seeds=30"])
    start = np.asarray(plain.robot.home_q, float)
    layout = families.table(np.random.default_rng(3), plain.scenes.table)
    world.set_obstacles(layout.primitives)
    world.set_q(start)
    start_ee = world.ee_position()
    args = (layout, start, start_ee)
    assert _sample_surface_goal(world, np.random.default_rng(4), plain, *args) is None
    found = _sample_surface_goal(world, np.random.default_rng(4), seeded, *args)
    assert found is not None
    goal, q = found
    assert np.linalg.norm(ee_position(q) - goal) <= 0.01
    world.set_q(q)
    assert not world.arm_clearance_below(seeded.scenes.goal_arm_clearance)
    shallow = load_config(None, ["scenes.table.under_probability=0"])
    layout = families.table(np.random.default_rng(3), shallow.scenes.table)
    world.set_obstacles(layout.primitives)
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    more = load_config(None, ["scenes.table.under_probability=0", "scenes.ik_random_seeds=30"])
    first = _sample_surface_goal(world, a, shallow, layout, start, start_ee)
    second = _sample_surface_goal(world, b, more, layout, start, start_ee)
    assert first is not None and second is not None
    np.testing.assert_array_equal(first[0], second[0])
    assert a.random() == b.random()  # the same draws were taken
