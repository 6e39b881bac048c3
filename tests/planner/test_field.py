"""The field laws on hand-built spheres: no simulator, no randomness."""

import numpy as np
import pytest

from cfplan.config import load_config
from cfplan.constants import HEURISTIC_NAMES
from cfplan.planner.field import (
    GOAL,
    Agent,
    Memory,
    current_vector,
    is_axis_based,
    new_axis,
    repulsion_law,
    steering,
)
from cfplan.planner.obstacles import build_obstacles
from cfplan.planner.pmaf import kernel_params

CFG = load_config().planner


def force_at(x, v, goal, spheres, k, r_d=0.35, heuristic=GOAL):
    """Steering acceleration at x for gains k = (k_p, k_v, k_cf, k_manip, k_r)."""
    obs = build_obstacles(spheres, CFG.agent_radius, 0.2)
    n = len(obs)
    agent = Agent(heuristic, np.asarray(k, float), r_d, np.array([0.0, 1.0, 0.0]), np.zeros(3))
    memory = Memory(np.zeros((n, 3)), np.zeros(n, np.bool_), False)
    acc, clear = steering(
        np.asarray(x, float),
        np.asarray(v, float),
        np.asarray(goal, float),
        agent,
        memory,
        obs.kernel_args(),
        kernel_params(CFG, obs.max_radius),
    )
    return acc, clear


@pytest.mark.parametrize("heuristic", range(len(HEURISTIC_NAMES)))
def test_every_current_vector_is_normal_to_the_obstacle_direction(heuristic):
    rng = np.random.default_rng(heuristic)
    for _ in range(200):
        x, goal, o = rng.normal(size=(3, 3))
        v = rng.normal(size=3)
        u = (o - x) / np.linalg.norm(o - x)
        topo = np.concatenate([rng.normal(size=3), o + rng.normal(0, 0.1, 3)])
        rand_vec = rng.normal(size=3)
        rand_vec /= np.linalg.norm(rand_vec)
        if is_axis_based(heuristic):
            axis = new_axis(heuristic, x, v, goal, u, topo, rand_vec)
            c = current_vector(heuristic, x, v, goal, u, axis, True)
        else:
            c = current_vector(heuristic, x, v, goal, u, np.zeros(3), False)
        assert abs(np.dot(c, u)) < 1e-9
        assert np.isclose(np.linalg.norm(c), 1.0)


def test_had_heuristic_turns_towards_the_side_the_line_passes():
    x, goal = np.zeros(3), np.array([1.0, 0.0, 0.0])
    o = np.array([0.5, -0.05, 0.0])  # centre just right (-y) of the line: pass on +y
    u = (o - x) / np.linalg.norm(o - x)
    axis = new_axis(0, x, np.zeros(3), goal, u, np.concatenate([np.zeros(3), o]), np.ones(3))
    c = current_vector(0, x, np.zeros(3), goal, u, axis, True)
    assert c[1] > 0.9


def test_repulsion_grows_towards_contact_and_vanishes_beyond_the_shell():
    r_d = 0.4
    ds = np.array([0.01, 0.02, 0.05, 0.1, 0.2, 0.39])
    mags = np.array([repulsion_law(d, r_d) for d in ds])
    assert np.all(np.diff(mags) < 0)
    assert repulsion_law(r_d, r_d) == 0.0 and repulsion_law(0.6, r_d) == 0.0
    # Through the whole steering law: a pure-repulsion agent is pushed away, harder when
    # closer, and not at all once the surface distance exceeds r_d.
    sphere = np.array([[0.0, 0.0, 0.0, 0.1]])
    goal = np.array([10.0, 10.0, 10.0])  # far away: no goal fade
    k = (1e-9, 1.0, 0.0, 0.0, 1.0)
    pushes = []
    for dist in (0.2, 0.25, 0.35, 0.56):  # surface distances 0.05, 0.1, 0.2, 0.41
        acc, _ = force_at([dist, 0, 0], [0, 0, 0], goal, sphere, k, r_d=r_d)
        pushes.append(acc[0])
    assert pushes[0] > pushes[1] > pushes[2] > 0
    assert abs(pushes[3]) < 1e-6


def test_circular_field_is_normal_to_motion_and_skips_obstacles_behind():
    sphere = np.array([[0.5, 0.0, 0.0, 0.1]])
    k = (1e-9, 1.0, 1.0, 0.0, 0.0)
    goal = [2.0, 0.0, 0.0]
    v = np.array([0.3, 0, 0])
    ahead, _ = force_at([0.25, 0.02, 0], v, goal, sphere, k)
    attract, _ = force_at([0.25, 0.02, 0], v, goal, np.zeros((0, 4)), k)
    cf = ahead - attract
    assert np.linalg.norm(cf) > 0.1
    assert abs(np.dot(cf, v)) < 1e-9  # normal to the motion: steers, never brakes
    behind, _ = force_at([0.75, 0.02, 0], v, goal, sphere, k)
    np.testing.assert_allclose(behind, attract, atol=1e-12)


def wall_voxels(pitch: float, radius: float = 0.03) -> np.ndarray:
    """A 0.8 m x 0.8 m wall in the plane x = 0.6 sampled as voxel spheres at `pitch`."""
    ys = np.arange(-0.4, 0.4 + 1e-9, pitch)
    yy, zz = np.meshgrid(ys, ys + 0.5)
    centres = np.stack([np.full(yy.size, 0.6), yy.ravel(), zz.ravel()], axis=1)
    return np.hstack([centres, np.full((len(centres), 1), radius)])


def test_force_on_a_probe_barely_depends_on_the_voxel_pitch():
    goal = np.array([1.2, 0.1, 0.55])
    v = [0.3, 0.0, 0.0]
    k = (0, 1, 1, 0, 1)
    for probe in ([0.4, 0.05, 0.5], [0.45, -0.1, 0.6], [0.35, 0.2, 0.45]):
        attract, _ = force_at(probe, v, goal, np.zeros((0, 4)), k)
        forces = []
        for pitch in (0.04, 0.02):
            acc, _ = force_at(probe, v, goal, wall_voxels(pitch), k)
            forces.append(acc - attract)  # the obstacle part alone
        a, b = forces
        assert np.linalg.norm(a) > 0.1  # the wall is felt
        assert np.linalg.norm(a - b) < 0.2 * np.linalg.norm(a), (probe, a, b)


def reference_current(u, axis, pref):
    """The current vector by the book: unit(u x axis) with an axis, else the preferred
    direction's part normal to u."""
    c = np.cross(u, axis) if axis is not None else pref - np.dot(pref, u) * u
    return c / np.linalg.norm(c)


@pytest.mark.parametrize("state", ["frozen axis", "new axis", "no axis"])
def test_steering_matches_the_reference_formula_in_each_axis_state(state):
    """One sphere ahead, no repulsion or manipulability: acceleration = attractor +
    k_cf (d_ref / d)^2 (c - (c . w) w), w the unit velocity, c the current vector."""
    x, v, goal = np.zeros(3), np.array([0.2, 0.05, 0.0]), np.array([1.0, 0.0, 0.0])
    sphere = np.array([[0.3, 0.04, 0.02, 0.05]])
    obs = build_obstacles(sphere, CFG.agent_radius, 0.2)
    k = np.array([4.0, 4.0, 10.0, 0.0, 0.0])
    heuristic = GOAL if state == "no axis" else 0  # 0: HAD, axis-based
    axes, has_axis = np.zeros((1, 3)), np.zeros(1, np.bool_)
    frozen = np.array([0.0, 0.6, 0.8])
    if state == "frozen axis":
        axes[0], has_axis[0] = frozen, True
    params = kernel_params(CFG, obs.max_radius)
    agent = Agent(heuristic, k, 0.35, np.array([0.0, 1.0, 0.0]), np.zeros(3))
    acc, _ = steering(x, v, goal, agent, Memory(axes, has_axis, True), obs.kernel_args(), params)
    u = (sphere[0, :3] - x) / np.linalg.norm(sphere[0, :3] - x)
    if state == "frozen axis":
        axis = frozen
    elif state == "new axis":
        assert has_axis[0]  # frozen on first meeting
        axis = axes[0]
        topo = obs.topology[0]
        np.testing.assert_allclose(axis, new_axis(0, x, v, goal, u, topo, agent.rand_vec))
    else:
        axis = None
    c = reference_current(u, axis, (goal - x) / np.linalg.norm(goal - x))
    w = v / np.linalg.norm(v)
    d = np.linalg.norm(sphere[0, :3] - x) - sphere[0, 3] - CFG.agent_radius
    v_des = (k[0] / k[1]) * (goal - x)
    v_des *= min(1.0, CFG.max_speed / np.linalg.norm(v_des))
    expected = k[1] * (v_des - v) + k[2] * (CFG.reference_distance / d) ** 2 * (c - c @ w * w)
    np.testing.assert_allclose(acc, expected, rtol=1e-12, atol=1e-12)
