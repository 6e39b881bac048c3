"""The rollout in PyBullet: tracking, contacts, manipulability, determinism."""

import numpy as np
import pytest

from cfplan.config import load_config, replace_section
from cfplan.core.geometry import BOX, Primitives, make_primitive
from cfplan.planner import gains as G  # noqa: N812
from cfplan.planner.gains import default_gains
from cfplan.planner.manipulability import smallest_singular
from cfplan.sim.rollout import dls_step, manipulability_force_direction, run_rollout
from cfplan.sim.world import SimWorld
from cfplan.storage.scenes import ScenesFile

CFG = load_config()
Q_READY = np.array([0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785])


@pytest.fixture(scope="module")
def world():
    with SimWorld() as w:
        yield w


def test_manipulability_force_raises_the_smallest_singular_value(world):
    q = np.array([0.0, 0.5, 0.0, -0.07, 0.0, 0.0, 0.0])  # arm stretched: near singular
    sigma0 = smallest_singular(world.jacobian(q))[0]
    direction = manipulability_force_direction(world, q, CFG.planner.manip_sigma)
    assert np.linalg.norm(direction) > 0.3  # active this close to the singularity
    J = world.jacobian(q)
    dq = dls_step(J, 0.02 * direction / np.linalg.norm(direction), q, q, 0.05, 0.0)
    assert smallest_singular(world.jacobian(q + dq))[0] > sigma0
    dq_away = dls_step(J, -0.02 * direction / np.linalg.norm(direction), q, q, 0.05, 0.0)
    assert smallest_singular(world.jacobian(q + dq_away))[0] < sigma0


def test_manipulability_force_is_off_far_from_singularities(world):
    assert np.all(manipulability_force_direction(world, Q_READY, 0.05) == 0.0)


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
