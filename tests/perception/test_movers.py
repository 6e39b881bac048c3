"""Movers from frame to frame: clusters of cells matched to the last frame's, their velocities
from how their centroids moved, and the check of an arm's motion against where they will be;
on rendered frames, a box that moves in is a mover from its first frame of returns, a box
seen from the first frame is not."""

import numpy as np
import pytest

from cfplan.config import load_config
from cfplan.core.geometry import BOX, make_primitive
from cfplan.perception.fusion import LiveMap
from cfplan.perception.movers import MoverPrediction, MoverTracker, predicted_clearance
from cfplan.perception.robot_mask import robot_mask
from cfplan.sim.camera import Camera
from cfplan.storage.camera import CameraFile
from tests.perception.test_fusion import farthest_from_eye

PITCH, RADIUS = 0.04, 0.02
CFG = load_config(None, ["camera.width=320", "camera.height=240"])
HOME = np.array(CFG.robot.home_q)


def box_cells(corner, size=3):
    """A size^3 block of cells from corner (3,) int: (centres (N, 3), returns, cells)."""
    cells = np.array(np.meshgrid(*[np.arange(size)] * 3, indexing="ij")).reshape(3, -1).T
    cells = cells + np.asarray(corner)
    return (cells + 0.5) * PITCH, np.full(len(cells), 5), cells


def shifted(frame, offset):
    centres, returns, cells = frame
    return centres + offset, returns, cells


def test_a_translating_cluster_gets_its_velocity_in_two_frames():
    tracker = MoverTracker(RADIUS)
    frame = box_cells((10, 10, 10))
    tracker.update(*frame, t=0.0)
    first = tracker.movers()
    assert len(first) == 1 and first[0].frames == 1 and not first[0].velocity.any()
    tracker.update(*shifted(frame, (0.03, 0.0, -0.01)), t=0.1)
    (mover,) = tracker.movers()
    assert mover.frames == 2 and np.allclose(mover.velocity, (0.3, 0.0, -0.1))
    assert mover.spheres.shape == (27, 4) and np.all(mover.spheres[:, 3] == RADIUS)


def test_two_apart_are_two_movers_and_a_jump_is_a_new_one():
    tracker = MoverTracker(RADIUS)
    a, b = box_cells((5, 5, 5)), box_cells((30, 30, 5), size=2)
    both = [np.concatenate([x, y]) for x, y in zip(a, b, strict=True)]
    tracker.update(*both, t=0.0)
    assert [len(m.spheres) for m in tracker.movers()] == [27, 8]
    tracker.update(*shifted(a, (0.5, 0.0, 0.0)), t=0.1)  # 5 m/s: no match, a new mover
    (mover,) = tracker.movers()
    assert mover.frames == 1 and not mover.velocity.any()


def test_the_check_meets_a_mover_coming_at_the_arm_not_one_going_away():
    arm = np.tile([[0.0, 0.0, 0.0, 0.05]], (26, 1, 1))  # one sphere at rest, 0.5 s
    times = 0.02 * np.arange(26)
    tracker = MoverTracker(RADIUS)
    for k, x in enumerate((0.30, 0.27)):  # 0.3 m/s towards the arm, 0.3 m off
        tracker.update(np.array([[x, 0.0, 0.0]]), np.array([5]), np.array([[7, 0, 0]]), t=0.1 * k)
    coming = predicted_clearance(arm, times, tracker.movers(), MoverPrediction())
    assert coming < 0.0  # it covers the 0.2 m gap within 0.5 s
    now = predicted_clearance(arm[:1], times[:1], tracker.movers(), MoverPrediction())
    assert now > 0.15  # clear of where it is now
    away = MoverTracker(RADIUS)
    for k, x in enumerate((0.27, 0.30)):
        away.update(np.array([[x, 0.0, 0.0]]), np.array([5]), np.array([[7, 0, 0]]), t=0.1 * k)
    assert predicted_clearance(arm, times, away.movers(), MoverPrediction()) > 0.15


def nothing_seen(points):
    return np.zeros(len(points), np.bool_)


def everything_seen(points):
    return np.ones(len(points), np.bool_)


def tracked(tracker, seen_through=nothing_seen):
    """A one-cell mover at 0.3 m/s along x over two frames (t = 0, 0.1)."""
    for k, x in enumerate((0.30, 0.33)):
        cells = (np.array([[x, 0.0, 0.0]]), np.array([5]), np.array([[7 + k, 0, 0]]))
        tracker.update(*cells, t=0.1 * k, seen_through=seen_through)
    return tracker


def no_cells():
    return np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros((0, 3), np.int64)


def test_a_mover_gone_unseen_moves_on_and_a_frame_that_sees_through_it_ends_it():
    tracker = tracked(MoverTracker(RADIUS))
    tracker.update(*no_cells(), t=0.2, seen_through=nothing_seen)  # behind the arm, say
    moving = [m for m in tracker.movers() if m.velocity.any()]
    assert len(moving) == 1 and np.isclose(moving[0].unseen_for, 0.1)
    assert np.allclose(moving[0].spheres[0, :3], (0.36, 0.0, 0.0))
    gone = tracked(MoverTracker(RADIUS))
    gone.update(*no_cells(), t=0.2, seen_through=everything_seen)
    assert gone.movers() == []
    old = tracked(MoverTracker(RADIUS))
    old.update(*no_cells(), t=0.2)  # told nothing of what the frame saw: gone as before
    assert old.movers() == []


def test_where_a_mover_went_unseen_stays_until_seen_through_or_the_arm_stands_there():
    tracker = tracked(MoverTracker(RADIUS))
    for k in range(2, 14):  # 1.2 s unseen: it no longer moves on, its trace stays
        tracker.update(*no_cells(), t=0.1 * k, seen_through=nothing_seen)
    assert tracker.movers() == []
    xs = tracker.trace()[:, 0]
    assert np.isclose(xs.min(), 0.33) and xs.max() > 0.6  # from last seen to where it went
    arm_over_the_start = np.array([[0.33, 0.0, 0.0, 0.05]])
    tracker.update(*no_cells(), t=1.4, seen_through=nothing_seen, arm=arm_over_the_start)
    assert tracker.trace()[:, 0].min() > 0.37
    tracker.update(*no_cells(), t=1.5, seen_through=everything_seen)
    assert len(tracker.trace()) == 0


def test_told_where_the_arm_hid_the_frame_only_a_mover_that_went_there_moves_on():
    hidden = tracked(MoverTracker(RADIUS))
    hidden.update(*no_cells(), t=0.2, seen_through=nothing_seen, behind_arm=everything_seen)
    assert len(hidden.movers()) == 1 and len(hidden.trace())
    elsewhere = tracked(MoverTracker(RADIUS))
    elsewhere.update(*no_cells(), t=0.2, seen_through=nothing_seen, behind_arm=nothing_seen)
    assert elsewhere.movers() == [] and len(elsewhere.trace()) == 0


def test_a_slow_mover_gone_unseen_is_taken_to_have_stopped_where_the_map_holds_it():
    tracker = MoverTracker(RADIUS)
    for k, x in enumerate((0.300, 0.302)):  # 0.02 m/s
        cells = (np.array([[x, 0.0, 0.0]]), np.array([5]), np.array([[7, 0, 0]]))
        tracker.update(*cells, t=0.1 * k, seen_through=nothing_seen)
    tracker.update(*no_cells(), t=0.2, seen_through=nothing_seen)
    assert tracker.movers() == [] and len(tracker.trace()) == 0


def test_a_mover_seen_once_is_grown_in_every_direction():
    tracker = MoverTracker(RADIUS)
    tracker.update(np.array([[0.3, 0.0, 0.0]]), np.array([5]), np.array([[7, 0, 0]]), t=0.0)
    arm = np.tile([[0.3, 0.2, 0.0, 0.05]], (26, 1, 1))  # beside it, 0.2 m off
    times = 0.02 * np.arange(26)
    assert predicted_clearance(arm, times, tracker.movers(), MoverPrediction()) < 0.0
    slow = MoverPrediction(new_speed=0.1)
    assert predicted_clearance(arm, times, tracker.movers(), slow) > 0.0


def test_a_box_that_moves_in_is_a_mover_from_its_first_returns_a_static_one_never(world):
    camera = Camera.from_config(CFG.camera)
    frames = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    pc = CFG.perception
    live = LiveMap(pc.workspace.lo, pc.workspace.hi, pc.voxel_pitch, pc.voxel_radius, pc.max_depth)
    static = make_primitive(BOX, (0.55, -0.25, 0.35), (0.05, 0.05, 0.05))
    world.set_obstacles(static)
    world.set_q(HOME)

    def seen():
        depth = camera.render(world).depth
        live.update(depth, robot_mask(frames, HOME, depth), camera.K, camera.base_T_camera)
        return live.mover_cells()[0]

    for _ in range(4):  # the box's place seen free
        assert len(seen()) == 0
    world.set_obstacles(static.concat(make_primitive(BOX, (0.55, 0.25, 0.35), (0.05, 0.05, 0.05))))
    centres = seen()
    assert len(centres) > 3 and np.all(np.abs(centres - (0.55, 0.25, 0.35)).max(axis=1) < 0.1)


@pytest.mark.parametrize("free_frames", [1, 2])
def test_a_box_that_moves_in_within_the_first_frames_is_a_mover(world, free_frames):
    """Seen free in every frame so far (once, twice) is enough at the start: nothing can
    have been seen through three times yet."""
    camera = Camera.from_config(CFG.camera)
    frames = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    pc = CFG.perception
    live = LiveMap(pc.workspace.lo, pc.workspace.hi, pc.voxel_pitch, pc.voxel_radius, pc.max_depth)
    world.set_obstacles(make_primitive(BOX, (0.55, -0.25, 0.35), (0.05, 0.05, 0.05)))
    world.set_q(HOME)
    for k in range(free_frames + 1):
        if k == free_frames:
            world.set_obstacles(make_primitive(BOX, (0.55, 0.25, 0.35), (0.05, 0.05, 0.05)))
        depth = camera.render(world).depth
        live.update(depth, robot_mask(frames, HOME, depth), camera.K, camera.base_T_camera)
    centres = live.mover_cells()[0]
    assert len(centres) > 3 and np.all(np.abs(centres - (0.55, 0.25, 0.35)).max(axis=1) < 0.1)


def test_a_box_come_to_rest_keeps_a_hidden_side_where_space_was_seen_free(world):
    """mover_depth: the space behind a box that moved in was seen free before it came;
    while the box hides it the map holds spheres there (along the camera's rays), also once
    the box is no longer new. Without it, only the faces the camera sees."""
    camera = Camera.from_config(CFG.camera)
    frames = CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)
    pc = CFG.perception
    at = np.array([0.55, 0.25, 0.35])
    maps = {
        depth: LiveMap(pc.workspace.lo, pc.workspace.hi, pc.voxel_pitch, pc.voxel_radius,
                       pc.max_depth, mover_window=3, mover_depth=depth)  # fmt: skip
        for depth in (0.0, 0.1)
    }
    world.set_q(HOME)
    world.set_obstacles(make_primitive(BOX, (3.0, 3.0, 3.0), (0.01, 0.01, 0.01)))  # nothing
    for k in range(14):  # seen free for 4 frames, then the box for 10
        if k == 4:
            world.set_obstacles(make_primitive(BOX, at, (0.05, 0.05, 0.05)))
        depth = camera.render(world).depth
        for live in maps.values():
            live.update(depth, robot_mask(frames, HOME, depth), camera.K, camera.base_T_camera)
    eye = camera.base_T_camera[:3, 3]
    farthest = {depth: farthest_from_eye(live, eye, at) for depth, live in maps.items()}
    assert farthest[0.1] > farthest[0.0] + 0.05


def test_the_culled_check_decides_as_every_sphere_against_every_sphere():
    """predicted_clearances culls by each mover's bounding sphere: where the brute force
    finds an overlap it finds the same one, and nowhere else any (200 random cases)."""
    from cfplan.perception.movers import Mover, _predicted, predicted_clearances

    rng = np.random.default_rng(1)
    prediction = MoverPrediction()
    for _ in range(200):
        walk = rng.uniform(-0.3, 0.3, (30, 20, 3)).cumsum(axis=0) * 0.05
        arm = np.concatenate([walk + rng.uniform(-0.3, 0.3, (1, 20, 3)),
                              rng.uniform(0.02, 0.06, (30, 20, 1))], axis=2)  # fmt: skip
        spheres = np.hstack([rng.uniform(-0.1, 0.1, (15, 3)) + rng.uniform(-0.4, 0.4, 3),
                             np.full((15, 1), RADIUS)])  # fmt: skip
        mover = Mover(spheres, rng.uniform(-0.5, 0.5, 3), int(rng.integers(1, 3)))
        times = 0.02 * np.arange(30)
        step = np.linalg.norm(np.diff(arm[:, :, :3], axis=0), axis=2).max(axis=1) / 2
        step = np.maximum(np.r_[step, 0.0], np.r_[0.0, step])
        shift, growth = _predicted(mover, times, prediction)
        centres = spheres[None, :, :3] + shift[:, None, :]
        gaps = np.linalg.norm(arm[:, :, None, :3] - centres[:, None], axis=3)
        brute = (gaps - arm[:, :, None, 3] - spheres[None, None, :, 3]).min(axis=(1, 2))
        brute -= step + growth
        culled = predicted_clearances(arm, times, [mover], prediction)
        touching = brute < 0.0
        assert np.array_equal(culled < 0.0, touching)
        assert np.allclose(culled[touching], brute[touching])


def numpy_clearances(arm, reach, spheres, shift, growth):
    """The arm (T, S, 4), radii grown to reach (T, S), against one mover's spheres (M, 4)
    shifted by shift (T, 3), grown by growth (T,): culled by the mover's bounding sphere as
    the kernel culls, in numpy (the implementation the kernel replaced)."""
    middle = spheres[:, :3].mean(axis=0)
    bound = float(np.max(np.linalg.norm(spheres[:, :3] - middle, axis=1) + spheres[:, 3]))
    to_middle = np.linalg.norm(arm[:, :, :3] - (middle + shift)[:, None, :], axis=2)
    outer = to_middle - reach - bound - growth[:, None]
    t_near, s_near = np.nonzero(outer < 0.0)
    per_state = np.where(outer < 0.0, np.inf, outer).min(axis=1)
    if len(t_near):
        centres = spheres[None, :, :3] + shift[t_near, None, :]
        gaps = np.linalg.norm(arm[t_near, s_near, None, :3] - centres, axis=2)
        clear = gaps - reach[t_near, s_near, None] - spheres[None, :, 3]
        np.minimum.at(per_state, t_near, clear.min(axis=1) - growth[t_near])
    return per_state, middle, bound


def test_the_compiled_check_against_a_mover_equals_numpy_bit_for_bit():
    """perception.movers' kernel returns the clearances of the numpy it replaced, bit for
    bit (200 random arms and movers, 1-80 states, 1-60 arm spheres, 1-90 mover spheres)."""
    from cfplan.perception.movers import _clearances_to_mover

    rng = np.random.default_rng(5)
    for _ in range(200):
        n_t, n_s, n_m = (int(rng.integers(1, k)) for k in (80, 60, 90))
        walk = rng.uniform(-0.3, 0.3, (n_t, n_s, 3)).cumsum(axis=0) * 0.05
        arm = np.concatenate([walk + rng.uniform(-0.3, 0.3, (1, n_s, 3)),
                              rng.uniform(0.02, 0.06, (n_t, n_s, 1))], axis=2)  # fmt: skip
        reach = arm[:, :, 3] + rng.uniform(0.0, 0.01, (n_t, 1))
        spheres = np.hstack([rng.uniform(-0.1, 0.1, (n_m, 3)) + rng.uniform(-0.4, 0.4, 3),
                             np.full((n_m, 1), RADIUS)])  # fmt: skip
        shift = rng.uniform(-0.5, 0.5, 3)[None, :] * (0.02 * np.arange(n_t))[:, None]
        growth = rng.uniform(0.0, 0.02) + 0.1 * 0.02 * np.arange(n_t)
        want, middle, bound = numpy_clearances(arm, reach, spheres, shift, growth)
        got = _clearances_to_mover(arm, reach, spheres, shift, growth, middle, bound)
        assert np.array_equal(got, want)
