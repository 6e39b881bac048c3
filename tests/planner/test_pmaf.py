"""The whole planner (no arm) on hand-built obstacles."""

import dataclasses

import numpy as np
import pytest

from cfplan.config import load_config
from cfplan.planner import gains as G  # noqa: N812
from cfplan.planner.gains import default_gains
from cfplan.planner.pmaf import PMAF, predict_together, simulate_point

CFG = load_config().planner
START = np.array([0.1, 0.0, 0.5])


def run(spheres, goal, gains=None, seed=0, time_limit=15.0, cfg=CFG):
    gains = default_gains(cfg) if gains is None else gains
    planner = PMAF(spheres, goal, gains, cfg, seed)
    path, _ = simulate_point(planner, START, time_limit, 0.01)
    return path


def clearance(path, spheres):
    d = np.linalg.norm(path[:, None, :] - spheres[None, :, :3], axis=2) - spheres[None, :, 3]
    return (d - CFG.agent_radius).min()


def cup(radius=0.25, centre=(0.5, 0.0, 0.5), pitch=0.04, voxel=0.03):
    """Voxel spheres on a hemispherical cup whose opening faces the start (-x)."""
    pts = []
    n_theta = int(np.pi * radius / pitch)
    for theta in np.linspace(0, np.pi / 2, n_theta):  # 0 at the cup's bottom (+x)
        ring = max(1, int(2 * np.pi * radius * np.sin(theta) / pitch))
        for phi in np.linspace(0, 2 * np.pi, ring, endpoint=False):
            d = np.array([np.cos(theta), np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi)])
            pts.append(np.asarray(centre) + radius * d)
    pts = np.array(pts)
    return np.hstack([pts, np.full((len(pts), 1), voxel)])


def test_goes_round_a_sphere_on_the_straight_line():
    sphere = np.array([[0.5, 0.0, 0.5, 0.1]])
    goal = np.array([0.8, 0.0, 0.5])
    path = run(sphere, goal)
    assert np.linalg.norm(path[-1] - goal) <= 0.03
    assert clearance(path, sphere) > 0.0
    assert np.abs(path[:, 1:] - START[1:]).max() > 0.1  # it left the straight line


def test_circular_field_escapes_a_concave_trap_where_apf_stalls():
    spheres = cup()
    goal = np.array([0.95, 0.0, 0.5])
    apf = default_gains(CFG)
    apf[G.group_slice("k_cf")] = 0.0
    stalled = run(spheres, goal, apf)
    assert np.linalg.norm(stalled[-1] - goal) > 0.2, "pure APF should stall in the cup"
    assert clearance(stalled, spheres) > 0.0
    path = run(spheres, goal)
    assert np.linalg.norm(path[-1] - goal) <= 0.03
    assert clearance(path, spheres) > 0.0


def test_halving_the_voxel_pitch_barely_moves_the_path():
    goal = np.array([0.95, 0.1, 0.5])
    coarse = run(cup(pitch=0.04), goal)
    fine = run(cup(pitch=0.02), goal)
    n = min(len(coarse), len(fine))
    deviation = np.linalg.norm(coarse[:n] - fine[:n], axis=1).max()
    assert deviation < 0.02, deviation


def test_same_seed_same_path_and_random_agents_depend_on_seed():
    spheres = cup()
    goal = np.array([0.95, 0.0, 0.5])
    a, b = run(spheres, goal, seed=3), run(spheres, goal, seed=3)
    np.testing.assert_array_equal(a, b)
    p1 = PMAF(spheres, goal, default_gains(CFG), CFG, seed=1)
    p2 = PMAF(spheres, goal, default_gains(CFG), CFG, seed=2)
    assert not np.allclose(p1.rand_vecs, p2.rand_vecs)


def test_an_unknown_heuristic_is_rejected():
    cfg = dataclasses.replace(CFG, heuristics=("had",) * 6 + ("magic",))
    with pytest.raises(ValueError, match="unknown heuristic 'magic'"):
        PMAF(np.zeros((0, 4)), np.ones(3), default_gains(CFG), cfg)


def test_gain_vector_validation():
    p = default_gains(CFG)
    assert p.shape == (36,) and p[G.R_D] == CFG.gains.r_d
    with pytest.raises(ValueError, match="36 entries"):
        G.validate(p[:35])
    bad = p.copy()
    bad[G.group_slice("k_r")][2] = -1.0
    with pytest.raises(ValueError, match=r"k_r\[2\] is negative"):
        G.validate(bad)
    table = G.per_agent(p)
    assert table.shape == (7, 5)
    np.testing.assert_array_equal(table[:, 2], p[G.group_slice("k_cf")])
    assert G.names()[14] == "k_cf[0]" and G.names()[-1] == "r_d"


def test_several_gain_vectors_predict_together_as_they_do_alone():
    spheres = cup()
    goal = np.array([0.8, 0.0, 0.5])
    base = default_gains(CFG)
    stronger_field = base.copy()
    stronger_field[G.group_slice("k_cf")] *= 3.0
    wider_shell = base.copy()
    wider_shell[-1] = 0.5
    planners = [PMAF(spheres, goal, g, CFG, seed=1) for g in (base, stronger_field, wider_shell)]
    for planner in planners:  # distinct states and frozen axes
        planner.reset(START)
        for _ in range(8):
            planner.tick()
    alone = [planner.predict(np.zeros(3)) for planner in planners[:2]]
    costs, paths = predict_together(planners[:2])
    for i in range(2):
        np.testing.assert_array_equal(costs[i], alone[i][0])
        np.testing.assert_array_equal(paths[i], alone[i][1])
    assert not np.allclose(costs[0], costs[1])  # the gains did change the predictions
    with pytest.raises(ValueError, match="same r_d"):
        predict_together(planners)
    with pytest.raises(ValueError, match="same spheres"):
        predict_together([planners[0], PMAF(spheres[:-1], goal, base, CFG)])
