"""The living map on rendered frames: an obstacle appears at once and is gone a few frames
after it left, space the arm hid becomes seen when the arm moves, one frame agrees with the
single-image map, and updates allocate nothing that grows."""

import tracemalloc

import numpy as np

from cfplan.config import load_config
from cfplan.core.geometry import BOX, make_primitive
from cfplan.perception.fusion import LiveMap
from cfplan.perception.robot_mask import robot_mask
from cfplan.perception.visibility import UNSEEN, behind_arm_depth, build_visibility
from cfplan.robot.kinematics import arm_spheres
from cfplan.sim.camera import Camera
from cfplan.storage.camera import CameraFile

CFG = load_config(None, ["camera.width=320", "camera.height=240"])
HOME = np.array(CFG.robot.home_q)
BOX_AT = (0.55, 0.25, 0.35)


def camera_file(camera: Camera) -> CameraFile:
    return CameraFile(camera.width, camera.height, camera.K, 0.001, camera.base_T_camera)


def frame(world, camera, q):
    """(depth, arm pixels, arm spheres) of the world seen with the arm at q."""
    world.set_q(q)
    depth = camera.render(world).depth
    return depth, robot_mask(camera_file(camera), q, depth), arm_spheres(q)


def new_map() -> LiveMap:
    pc = CFG.perception
    return LiveMap(pc.workspace.lo, pc.workspace.hi, pc.voxel_pitch, pc.voxel_radius, pc.max_depth)


def farthest_from_eye(live: LiveMap, eye: np.ndarray, at) -> float:
    """How far from the camera eye (3,) the map's voxels within 0.2 m of at (3,) reach."""
    v = live.voxels()
    near = v[np.abs(v[:, :3] - np.asarray(at)).max(axis=1) < 0.2, :3]
    return float(np.linalg.norm(near - eye, axis=1).max())


def near_box(voxels: np.ndarray) -> int:
    return int((np.abs(voxels[:, :3] - BOX_AT).max(axis=1) < 0.12).sum())


def test_an_obstacle_appears_at_once_and_is_gone_after_it_left(world):
    camera = Camera.from_config(CFG.camera)
    live = new_map()
    world.set_obstacles(make_primitive(BOX, BOX_AT, (0.08, 0.08, 0.08)))
    live.update(*frame(world, camera, HOME)[:2], camera.K, camera.base_T_camera)
    assert near_box(live.voxels()) > 5
    live.update(*frame(world, camera, HOME)[:2], camera.K, camera.base_T_camera)
    world.set_obstacles(make_primitive(BOX, (3.0, 3.0, 3.0), (0.01, 0.01, 0.01)))  # moved away
    left = []
    for _ in range(5):
        live.update(*frame(world, camera, HOME)[:2], camera.K, camera.base_T_camera)
        left.append(near_box(live.voxels()))
    assert left[0] > 0 and left[-1] == 0  # cleared by the frames that see through


def test_space_the_arm_hid_becomes_seen_when_it_moves(world):
    camera = Camera.from_config(CFG.camera)
    world.set_obstacles(make_primitive(BOX, BOX_AT, (0.08, 0.08, 0.08)))
    live = new_map()
    depth, arm, spheres = frame(world, camera, HOME)
    live.update(depth, arm, camera.K, camera.base_T_camera, spheres)
    hidden = ~live.seen.copy()
    moved = HOME.copy()
    moved[0] += 1.2  # the arm swings round joint 1, out of its own shadow
    depth, arm, spheres = frame(world, camera, moved)
    live.update(depth, arm, camera.K, camera.base_T_camera, spheres)
    uncovered = hidden & live.seen
    assert uncovered.sum() > 50 and live.unseen_share() < float(hidden.mean())


def test_one_frame_sees_what_the_single_image_map_sees(world):
    camera = Camera.from_config(CFG.camera)
    world.set_obstacles(make_primitive(BOX, BOX_AT, (0.08, 0.08, 0.08)))
    depth, arm, spheres = frame(world, camera, HOME)
    live = new_map()
    live.update(depth, arm, camera.K, camera.base_T_camera, spheres)
    pc = CFG.perception
    single = build_visibility(
        depth, arm, camera.K, camera.base_T_camera, pc.workspace.lo, pc.workspace.hi,
        pc.voxel_pitch, pc.max_depth, 3, arm_spheres=spheres,
    )  # fmt: skip
    seen_single = single.state != UNSEEN
    agree = np.mean(seen_single == live.seen)
    assert agree > 0.99 and live.visibility().state.shape == single.state.shape


def test_updates_allocate_nothing_that_grows(world):
    camera = Camera.from_config(CFG.camera)
    depth, arm, spheres = frame(world, camera, HOME)
    live = new_map()
    for _ in range(3):  # compiled and warmed
        live.update(depth, arm, camera.K, camera.base_T_camera, spheres)
    tracemalloc.start()
    live.update(depth, arm, camera.K, camera.base_T_camera, spheres)
    first = tracemalloc.get_traced_memory()[0]
    for _ in range(30):
        live.update(depth, arm, camera.K, camera.base_T_camera, spheres)
    grown = tracemalloc.get_traced_memory()[0] - first
    tracemalloc.stop()
    assert grown < 64 * 1024 and live.frames == 34


def test_a_box_that_moves_in_where_space_was_seen_free_is_grown_for_a_while(world):
    """mover_margin: cells that turn occupied where rays had seen them free hold a mover;
    their spheres are larger for mover_window frames. A box seen from the first frame (its
    cells never seen free) keeps the plain radius."""
    camera = Camera.from_config(CFG.camera)
    pc = CFG.perception
    live = LiveMap(pc.workspace.lo, pc.workspace.hi, pc.voxel_pitch, pc.voxel_radius,
                   pc.max_depth, mover_margin=0.05, mover_window=3)  # fmt: skip
    here = make_primitive(BOX, BOX_AT, (0.06, 0.06, 0.06))
    world.set_obstacles(make_primitive(BOX, (0.55, -0.25, 0.35), (0.05, 0.05, 0.05)))  # static
    for _ in range(3):  # the box's place seen free
        live.update(*frame(world, camera, HOME)[:2], camera.K, camera.base_T_camera)
    world.set_obstacles(here.concat(make_primitive(BOX, (0.55, -0.25, 0.35), (0.05, 0.05, 0.05))))
    radii = []
    for _ in range(7):
        live.update(*frame(world, camera, HOME)[:2], camera.K, camera.base_T_camera)
        v = live.voxels()
        at_box = np.abs(v[:, :3] - BOX_AT).max(axis=1) < 0.1
        static = np.abs(v[:, :3] - (0.55, -0.25, 0.35)).max(axis=1) < 0.1
        assert static.any() and np.all(v[static, 3] == pc.voxel_radius)
        if at_box.any():  # the seen-free belief takes a frame or two to turn
            radii.append(round(float(v[at_box, 3].max()), 6))
    grown = round(pc.voxel_radius + 0.05, 6)
    assert radii[:3] == [grown] * 3 and radii[3:] and set(radii[3:]) == {pc.voxel_radius}


def test_a_static_box_the_arm_passed_in_front_of_is_no_mover(world):
    """Rays of the arm's pixels carried past the arm (verify.behind_arm continue) mark the
    cells behind it free; when the arm has passed, the box they hid returns. Cells no ray
    saw free itself keep the plain radius (the replanning baseline re-planned 14 times
    round such a box when it counted as a mover; before, all 28 of the box's cells were
    grown here). Nor do the cells of its silhouette's edge that rays past it grazed while
    its returns were hidden: they were believed free for a frame or two, not for long
    (fusion.MOVER_FROM; 13 cells without that rule)."""
    camera = Camera.from_config(CFG.camera)
    pc = CFG.perception
    live = LiveMap(pc.workspace.lo, pc.workspace.hi, pc.voxel_pitch, pc.voxel_radius,
                   pc.max_depth, mover_margin=0.05, mover_window=20)  # fmt: skip
    world.set_obstacles(make_primitive(BOX, BOX_AT, (0.06, 0.06, 0.06)))
    depth, arm, _ = frame(world, camera, HOME)
    view = [(depth, arm, None)] * 3  # seen, occupied
    hidden = (depth > 0) & ~arm & (depth < 1.6)  # the box and what is near it
    in_front = np.where(hidden, depth - 0.3, depth).astype(np.float32)  # "the arm", 30 cm
    carry = np.where(hidden, depth + 0.4, np.nan).astype(np.float32)  # to what is round it
    view += [(in_front, arm | hidden, carry)] * 6  # behind the arm: carried free
    view += [(depth, arm, None)] * 4  # back in view
    for d, a, c in view:
        live.update(d, a, camera.K, camera.base_T_camera, None, c)
    v = live.voxels()
    at_box = np.abs(v[:, :3] - BOX_AT).max(axis=1) < 0.1
    assert hidden.sum() > 100 and at_box.sum() > 5
    assert np.all(v[at_box, 3] == pc.voxel_radius)


def test_a_box_the_arm_hides_stays_in_the_map_while_hidden(world):
    """Rays carried past the arm (verify.behind_arm continue) assume free space behind the
    arm where nothing was seen; they do not clear what frames saw there: a box the arm
    moved in front of stays while hidden, but for the edge cells that rays beside it graze
    (all 28 of its cells were cleared after four such frames before: the closed loop drove
    the arm into a dropped box that its own arm hid)."""
    camera = Camera.from_config(CFG.camera)
    live = new_map()
    world.set_obstacles(make_primitive(BOX, BOX_AT, (0.06, 0.06, 0.06)))
    depth, arm, _ = frame(world, camera, HOME)
    for _ in range(3):
        live.update(depth, arm, camera.K, camera.base_T_camera)
    seen_box = near_box(live.voxels())
    hidden = (depth > 0) & ~arm & (depth < 1.6)
    in_front = np.where(hidden, depth - 0.3, depth).astype(np.float32)
    carry = np.where(hidden, depth + 0.4, np.nan).astype(np.float32)
    for _ in range(8):
        live.update(in_front, arm | hidden, camera.K, camera.base_T_camera, None, carry)
    assert hidden.sum() > 100 and seen_box > 5
    assert near_box(live.voxels()) >= seen_box // 2


def test_surface_depth_gives_a_static_box_a_hidden_side_and_never_where_rays_saw_free(world):
    """A box seen from the first frame is no mover: mover_depth adds nothing behind it;
    surface_depth does, along the camera's rays, and only in cells this frame saw no ray
    pass through."""
    camera = Camera.from_config(CFG.camera)
    pc = CFG.perception
    maps = {
        depth: LiveMap(pc.workspace.lo, pc.workspace.hi, pc.voxel_pitch, pc.voxel_radius,
                       pc.max_depth, mover_depth=0.1, surface_depth=depth)  # fmt: skip
        for depth in (0.0, 0.1)
    }
    world.set_obstacles(make_primitive(BOX, BOX_AT, (0.05, 0.05, 0.05)))
    for _ in range(4):
        depth, arm, _ = frame(world, camera, HOME)
        for live in maps.values():
            live.update(depth, arm, camera.K, camera.base_T_camera)
    eye = camera.base_T_camera[:3, 3]
    reach = {depth: farthest_from_eye(live, eye, BOX_AT) for depth, live in maps.items()}
    assert reach[0.1] > reach[0.0] + 0.05
    live = maps[0.1]
    added = live.voxels()[int(live.occupied().sum()) :, :3]
    cells = np.floor((added - live.lo) / live.pitch).astype(int)
    seen_free = live.seen & ~live.occupied()
    assert len(added) > 10 and not seen_free[cells[:, 0], cells[:, 1], cells[:, 2]].any()


def test_a_cell_that_turns_occupied_again_where_a_box_stood_is_no_mover_when_held_static(world):
    """A box seen, then gone (its place seen free), then back: its cells turn occupied where
    rays saw free space. With held_static (perception.mover_again static) they held
    something before and count as what stood there, not a mover; without it, a mover."""
    camera = Camera.from_config(CFG.camera)
    pc = CFG.perception
    maps = {
        held: LiveMap(pc.workspace.lo, pc.workspace.hi, pc.voxel_pitch, pc.voxel_radius,
                      pc.max_depth, held_static=held)  # fmt: skip
        for held in (True, False)
    }
    box = make_primitive(BOX, BOX_AT, (0.06, 0.06, 0.06))
    gone = make_primitive(BOX, (3.0, 3.0, -1.0), (0.01, 0.01, 0.01))  # out of view
    for scene, frames in ((box, 4), (gone, 9), (box, 4)):
        world.set_obstacles(scene)
        for _ in range(frames):
            depth, arm, _ = frame(world, camera, HOME)
            for live in maps.values():
                live.update(depth, arm, camera.K, camera.base_T_camera)
    for held, live in maps.items():
        at_box = np.abs(live.voxels()[:, :3] - BOX_AT).max(axis=1) < 0.1
        assert at_box.any()
        movers = live.mover_cells()[0]
        near = np.abs(movers - BOX_AT).max(axis=1) < 0.1 if len(movers) else np.zeros(0, bool)
        assert near.any() != held


def test_seen_through_is_the_free_space_a_frame_saw_not_a_surface_or_what_it_hides(world):
    camera = Camera.from_config(CFG.camera)
    live = new_map()
    world.set_obstacles(make_primitive(BOX, BOX_AT, (0.08, 0.08, 0.08)))
    live.update(*frame(world, camera, HOME)[:2], camera.K, camera.base_T_camera)
    eye = camera.base_T_camera[:3, 3]
    ray = (np.asarray(BOX_AT) - eye) / np.linalg.norm(np.asarray(BOX_AT) - eye)
    face = live.voxels()[np.abs(live.voxels()[:, :3] - BOX_AT).max(axis=1) < 0.12, :3]
    nearest = face[np.argmin(np.linalg.norm(face - eye, axis=1))]
    in_front = nearest - 0.15 * ray
    behind = np.asarray(BOX_AT) + 0.12 * ray  # past the box: hidden by it
    through = live.seen_through(np.array([in_front, nearest, behind, (9.0, 9.0, 9.0)]))
    assert through.tolist() == [True, False, False, False]


def test_behind_the_arm_holds_the_arms_own_cells_not_what_the_frame_saw(world):
    camera = Camera.from_config(CFG.camera)
    live = new_map()
    world.set_obstacles(make_primitive(BOX, BOX_AT, (0.08, 0.08, 0.08)))
    depth, arm, spheres = frame(world, camera, HOME)
    carried = behind_arm_depth(depth, arm, CFG.perception.ray_stride)
    live.update(depth, arm, camera.K, camera.base_T_camera, spheres, carried)
    eye = camera.base_T_camera[:3, 3]
    inside_arm = spheres[np.argmax(spheres[:, 3]), :3]  # the arm's own cells: hidden
    face = live.voxels()[np.abs(live.voxels()[:, :3] - BOX_AT).max(axis=1) < 0.12, :3]
    nearest = face[np.argmin(np.linalg.norm(face - eye, axis=1))]
    in_front = nearest - 0.15 * (nearest - eye) / np.linalg.norm(nearest - eye)  # seen free
    assert live.behind_arm(np.array([inside_arm, in_front, nearest])).tolist() == [
        True, False, False
    ]
