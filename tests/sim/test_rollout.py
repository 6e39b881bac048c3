"""The rollout in PyBullet: tracking, contacts, manipulability, determinism."""

import numpy as np
import pytest

from cfplan.config import load_config, replace_section
from cfplan.core.geometry import BOX, Primitives, make_primitive
from cfplan.planner import gains as G  # noqa: N812
from cfplan.planner.field import approach_fade
from cfplan.planner.gains import default_gains
from cfplan.planner.manipulability import (
    smallest_singular,
)
from cfplan.planner.pmaf import PMAF
from cfplan.robot import kinematics as kin
from cfplan.robot.clearance import CONTACT_SCREEN, arm_primitive_clearance, primitive_args
from cfplan.robot.distance import VoxelGrid
from cfplan.sim.rollout import ArmAwareCost, run_rollout
from cfplan.storage.scenes import ScenesFile

CFG = load_config()
Q_READY = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])


def test_the_sphere_model_screen_misses_no_mesh_contact(world):
    """The rollout asks PyBullet about contact only where the arm's spheres come within
    CONTACT_SCREEN of a primitive: every configuration PyBullet calls touching, and every
    one its meshes come within the screen, must be inside it (the spheres cover the
    meshes)."""
    slab = make_primitive(BOX, (0.45, 0.0, 0.35), (0.02, 0.3, 0.3))
    world.set_obstacles(slab)
    truth = primitive_args(slab)
    rng = np.random.default_rng(5)
    touching = 0
    for _ in range(300):
        q = Q_READY + rng.normal(0.0, 0.35, 7)
        world.set_q(q)
        spheres = arm_primitive_clearance(kin.arm_spheres(q), truth)
        mesh = world.arm_min_distance(0.1)
        if 0.0 <= mesh < 0.1:  # clear of the slab: the spheres are nearer than the meshes
            assert spheres <= mesh + 1e-9
        if world.in_contact():
            touching += 1
            assert spheres <= CONTACT_SCREEN
        assert world.contact_at(q) == world.in_contact()
    assert touching >= 10  # the sample reaches the slab


def test_a_rollout_whose_arm_touches_an_obstacle_is_never_a_success(world):
    world.set_obstacles(Primitives.empty())
    world.set_q(Q_READY)
    start = world.ee_position()
    goal = start + np.array([0.0, 0.35, 0.0])
    # A slab across the straight path that the planner cannot see (no voxels given).
    slab = make_primitive(BOX, start + np.array([0.0, 0.17, 0.0]), (0.3, 0.01, 0.3))
    world.set_obstacles(slab)
    r = run_rollout(world, slab, np.zeros((0, 4)), Q_READY, goal, default_gains(CFG.planner), CFG)
    assert r.contact and not r.cost.success
    assert r.cost.J >= CFG.cost.contact_penalty
    assert r.t[-1] < 2.0  # stopped at the contact, not at the time limit


def test_rollout_reaches_an_open_goal_and_is_deterministic(world):
    world.set_obstacles(make_primitive(BOX, (5, 5, 5), (0.1, 0.1, 0.1)))
    world.set_q(Q_READY)
    goal = world.ee_position() + np.array([0.1, -0.25, 0.05])
    prims = make_primitive(BOX, (5, 5, 5), (0.1, 0.1, 0.1))
    runs = [
        run_rollout(
            world, prims, np.zeros((0, 4)), Q_READY, goal, default_gains(CFG.planner), CFG, seed=4
        )
        for _ in range(2)
    ]
    a, b = runs
    assert a.reached and a.cost.success and not a.contact
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.ee, b.ee)
    assert np.linalg.norm(a.ee[-1] - goal) <= CFG.rollout.stop_distance + 1e-9


def test_gains_change_the_rollout_on_a_generated_scene(world, smoke_scenes, smoke_cfg):
    with ScenesFile(smoke_scenes) as f:
        rec = f.read(0)
    world.set_obstacles(rec.primitives)
    base = default_gains(smoke_cfg.planner)
    results = {}
    for name, scale in (("default", 1.0), ("slow", 0.3)):
        p = base.copy()
        p[G.group_slice("k_p")] *= scale
        results[name] = run_rollout(
            world, rec.primitives, rec.voxels, rec.start_q, rec.goal, p, smoke_cfg
        )
    assert results["slow"].t[-1] > results["default"].t[-1]
    assert results["default"].cost.J != results["slow"].cost.J


def test_manipulability_gain_keeps_the_arm_away_from_singularity(world):
    # From a nearly stretched arm, the straight way to the goal passes close to a singular
    # pose; k_manip must keep sigma_min up along the way (the prior implementation's
    # k_manip gains were dead).
    world.set_obstacles(Primitives.empty())
    q0 = np.array([0.0, 0.3, 0.0, -0.2, 0.0, 0.3, 0.785])
    goal = np.array([0.35, 0.3, 0.45])
    lowest = []  # smallest sigma_min on the approach
    for k_manip in (0.0, 5.0):
        p = default_gains(CFG.planner)
        p[G.group_slice("k_manip")] = k_manip
        r = run_rollout(world, Primitives.empty(), np.zeros((0, 4)), q0, goal, p, CFG)
        # The force fades out near the goal (the goal must stay reachable): compare the
        # approach, beyond the fade distance.
        far = np.linalg.norm(r.ee - goal, axis=1) > CFG.planner.approach_distance
        assert r.reached
        lowest.append(min(smallest_singular(world.jacobian(q))[0] for q in r.q[far]))
    assert lowest[1] > lowest[0] + 0.05, lowest


def test_rollout_config_time_limit_is_respected(world):
    cfg = replace_section(CFG, "rollout", time_limit=0.5)
    world.set_obstacles(make_primitive(BOX, (5, 5, 5), (0.1, 0.1, 0.1)))
    world.set_q(Q_READY)
    goal = world.ee_position() + np.array([0.0, -0.4, 0.0])
    prims = make_primitive(BOX, (5, 5, 5), (0.1, 0.1, 0.1))
    r = run_rollout(world, prims, np.zeros((0, 4)), Q_READY, goal, default_gains(CFG.planner), cfg)
    assert not r.reached and r.t[-1] <= 0.5 + 1e-9


def test_a_contact_the_fine_recheck_finds_is_never_a_success(world):
    from cfplan.sim.check import fine_checked

    world.set_obstacles(Primitives.empty())
    world.set_q(Q_READY)
    start = world.ee_position()
    goal = start + np.array([0.0, 0.3, 0.0])
    free = run_rollout(
        world, Primitives.empty(), np.zeros((0, 4)), Q_READY, goal, default_gains(CFG.planner), CFG
    )
    assert free.cost.success and fine_checked(world, free, goal, CFG) is free
    # a slab 1 cm thick across the path, put there after planning
    world.set_obstacles(make_primitive(BOX, start + np.array([0.0, 0.15, 0.0]), (0.3, 0.005, 0.3)))
    checked = fine_checked(world, free, goal, CFG)
    assert checked.contact and not checked.cost.success
    assert checked.cost.J >= CFG.cost.contact_penalty


def test_a_rollout_that_stops_making_progress_ends_as_stalled(world):
    """A goal beyond the arm's reach: the end effector stops short, and after
    rollout.stall_time (here 3 s; off by default) without 1 cm of progress the rollout ends,
    not at the time limit."""
    world.set_obstacles(Primitives.empty())
    goal = np.array([1.3, 0.0, 0.5])
    none = np.zeros((0, 4))
    gains = default_gains(CFG.planner)
    watchful = replace_section(CFG, "rollout", stall_time=3.0)
    r = run_rollout(world, Primitives.empty(), none, Q_READY, goal, gains, watchful)
    assert r.stalled and not r.reached and not r.cost.success
    assert r.t[-1] < CFG.rollout.time_limit - 1.0
    assert np.linalg.norm(r.ee[-1] - goal) > 0.2
    patient = replace_section(CFG, "rollout", stall_time=0.0, time_limit=6.0)
    r = run_rollout(world, Primitives.empty(), none, Q_READY, goal, gains, patient)
    assert not r.stalled and r.t[-1] == pytest.approx(6.0)


def next_leader(totals: np.ndarray, planner: PMAF) -> int:
    """PMAF.tick's choice from the agents' totals."""
    best = int(np.argmin(totals))
    switch = totals[best] < planner.cfg.hysteresis * totals[planner.leader]
    return best if switch else planner.leader


def test_the_arm_follows_only_paths_that_can_lead_and_the_choice_is_unchanged(
    smoke_scenes, smoke_cfg
):
    with ScenesFile(smoke_scenes) as f:
        rec = f.read(1)
    rng = np.random.default_rng(3)
    gains = default_gains(smoke_cfg.planner) * np.exp(rng.normal(0.0, 0.5, G.N_GAINS))
    planner = PMAF(rec.voxels, rec.goal, gains, smoke_cfg.planner, 0)
    planner.reset(rec.start_ee)
    grid = VoxelGrid.build(rec.voxels)
    # The arm's view of the paths as the rollout has it, and as it has it where the paths
    # end far from the goal (the clearance term in full: the bound is then > 0).
    views = [ArmAwareCost(grid, smoke_cfg, g) for g in (rec.goal, rec.goal + [0.0, 0.0, 3.0])]
    skipped = 0
    for _ in range(30):
        predicted, paths = planner.predict(np.zeros(3))
        for arm in views:
            end = np.linalg.norm(paths[:, -1] - arm.goal, axis=1)
            approach = smoke_cfg.planner.approach_distance
            fade = np.array([approach_fade(e, approach) for e in end])
            extra = arm._extra(rec.start_q, paths, fade)
            # The planner's own costs, and near-equal ones where the arm's cost decides.
            for costs in (predicted, rng.uniform(0.0, 0.05, len(predicted))):
                pruned = arm.totals(rec.start_q, costs, paths, planner.leader)
                full = costs + extra
                kept = np.isfinite(pruned)
                assert kept[planner.leader] and np.array_equal(pruned[kept], full[kept])
                assert next_leader(pruned, planner) == next_leader(full, planner)
                skipped += int((~kept).sum())
        planner.tick()
    assert skipped > 0  # the bound prunes on this scene
