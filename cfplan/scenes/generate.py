"""One whole scene in the simulator: a family's obstacles (or the paper's clutter), a start
the arm can take, a goal reached by IK, a camera, the rendered depth image and what
perception makes of it. A function of (config, root seed, index) alone, so any worker
count gives the same scenes."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cfplan.config import Config, ScenesConfig
from cfplan.core.geometry import BOX, Primitives, clearance, make_primitive
from cfplan.errors import CfplanError
from cfplan.perception.depth import Perception, perceive
from cfplan.robot.kinematics import arm_spheres
from cfplan.scenes import families, sampling
from cfplan.scenes.motion import MOTIONS, STAY_CLEAR, Mover, sample_mover, swept_points
from cfplan.scenes.sampling import Scene, scene_rng
from cfplan.sim.camera import Camera, CameraImage
from cfplan.sim.world import SimWorld

IK_TOLERANCE = 0.01  # m: a goal counts as reachable if IK puts the end effector this close


@dataclass(frozen=True)
class GeneratedScene:
    scene: Scene
    start_ee: np.ndarray
    camera: Camera  # the one this scene was rendered with
    image: CameraImage
    perception: Perception


def fixed_camera(cfg: Config) -> Camera | None:
    """The one camera of every scene, or None where each scene draws its own pose."""
    placement, family = cfg.camera.placement, cfg.scenes.family
    if placement == "fixed" or (placement == "auto" and family == "paper"):
        return Camera.from_config(dataclasses.replace(cfg.camera, placement="fixed"))
    return None


def scene_camera(cfg: Config, rng: np.random.Generator, view, goal: np.ndarray) -> Camera:
    """A scene's own camera: placement shell or shoulder as configured; auto: a shoulder
    camera for camera.shoulder_share of the scenes, else shell (round the workcell's view).
    With shoulder_share 0 no extra number is drawn: earlier datasets regenerate as made."""
    cc = cfg.camera
    if cc.placement == "auto" and cc.shoulder_share > 0 and rng.uniform() < cc.shoulder_share:
        cc = dataclasses.replace(cc, placement="shoulder")
    return Camera.from_config(cc, rng, view, goal)


def camera_rng(seed: int, index: int) -> np.random.Generator:
    """The generator of scene `index`'s camera pose (placement 'shell')."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, 1)))


def generate_one(
    world: SimWorld, camera: Camera | None, cfg: Config, seed: int, index: int
) -> GeneratedScene:
    """Scene `index` of the run with root `seed`: a function of (cfg, seed, index) alone.
    camera: the fixed camera, or None where each scene draws its own."""
    rng = scene_rng(seed, index)
    sc = cfg.scenes
    # its own stream: static scenes stay as they were; drawn on across the scene's attempts
    mover_rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index, 2)))
    family = families.draw_family(rng, sc)  # once per scene: rejections do not bias the mix
    for attempt in range(1, sc.max_attempts + 1):
        if family == "paper":
            found = _try_scene(world, rng, cfg, seed, index)
        else:
            found = _try_cell(world, rng, cfg, family, seed, index)
        if found is None:
            continue
        scene, view = found
        world.set_obstacles(scene.primitives)
        world.set_q(scene.start_q)
        start_ee = world.ee_position()
        if sc.motion != "none":
            mover = _draw_mover(sc, mover_rng, scene, start_ee)
            if mover is None:  # no motion of that kind fits this scene: another scene
                continue
            scene = dataclasses.replace(scene, mover=mover)
            world.add_mover(mover_box(mover, 0.0))  # where the first frame sees it
        scene = dataclasses.replace(scene, attempts=attempt)
        break
    else:
        moving = (
            f" with a {sc.motion} motion clear of the arm's start" if sc.motion != "none" else ""
        )
        hint = f"scenes.{family} for a workcell"
        if family != "paper" and sc.ik_random_seeds == 0 and family != "crate":
            hint += "; scenes.ik_random_seeds=30 for goals deep inside one"
        raise CfplanError(
            f"scene {index} ({family}): no valid scene{moving} in {sc.max_attempts} attempts; "
            f"widen the ranges in the 'scenes' config section ({hint})"
        )
    if camera is None:  # its own stream: the scene's draws stay as they are
        camera = scene_camera(cfg, camera_rng(seed, index), view, scene.goal)
    image = camera.render(world)
    keep = image.body != world.robot
    K, T = camera.K, camera.base_T_camera
    perception = perceive(image.depth, K, T, cfg.perception, rng, keep, scene.goal)
    return GeneratedScene(scene, start_ee, camera, image, perception)


MOVER_ATTEMPTS = 50


def mover_box(mover: Mover, t: float) -> Primitives:
    """The mover as the box primitive where it is at time t (s)."""
    return make_primitive(BOX, mover.position_at(t), mover.half)


def _draw_mover(sc: ScenesConfig, rng, scene: Scene, start_ee) -> Mover | None:
    """A mover of scenes.motion that never touches the arm at its start pose (a robot that
    stays at rest is not hit) and, where it stops, keeps STAY_CLEAR off goal and start; None
    when MOVER_ATTEMPTS draws find none."""
    arm = arm_spheres(scene.start_q)
    for _ in range(MOVER_ATTEMPTS):
        kind = sc.motion if sc.motion != "mixed" else str(rng.choice(MOTIONS))
        mover = sample_mover(kind, rng, start_ee, scene.goal, sc.mover_speed, sc.block_time)
        boxes = [make_primitive(BOX, c, mover.half) for c in swept_points(mover)]
        clear = min(float((clearance(arm[:, :3], b) - arm[:, 3]).min()) for b in boxes)
        rest = mover.p[-1]
        stays_clear = min(np.linalg.norm(rest - scene.goal), np.linalg.norm(rest - start_ee))
        if clear > 0.02 and (kind == "cross" or stays_clear >= STAY_CLEAR):
            return mover
    return None


def _try_scene(world: SimWorld, rng: np.random.Generator, cfg: Config, seed: int, index: int):
    """A paper scene (pillar, wall, desk, floating primitives) and no workcell view, or None."""
    sc = cfg.scenes
    furniture = sampling.sample_furniture(rng, sc)

    def goal(start_q, start_ee):
        return _sample_goal(world, rng, sc, furniture, start_q, start_ee)

    def count() -> int:
        return sampling.sample_floating_count(rng, sc)

    clear = (sc.blockers, sc.goal_clearance, sc.arm_clearance)
    found = _assemble(world, rng, cfg, furniture, goal, count, clear)
    if found is None:
        return None
    prims, start_q, goal_p, goal_q = found
    return Scene(prims, start_q, goal_p, seed, index, goal_q), None


def _try_cell(world: SimWorld, rng, cfg: Config, family: str, seed: int, index: int):
    """A workcell scene of `family` and its camera view (focus, azimuth), or None."""
    sc = cfg.scenes
    layout = families.sample_layout(family, rng, sc)

    def goal(start_q, start_ee):
        return _sample_surface_goal(world, rng, cfg, layout, start_q, start_ee)

    def count() -> int:
        return int(rng.integers(sc.clutter[0], sc.clutter[1] + 1))

    clear = (0, sc.surface_distance[0], sc.goal_arm_clearance)
    found = _assemble(world, rng, cfg, layout.primitives, goal, count, clear)
    if found is None:
        return None
    prims, start_q, goal_p, goal_q = found
    scene = Scene(prims, start_q, goal_p, seed, index, goal_q, family)
    return scene, (layout.focus, layout.view_azimuth)


def _assemble(world, rng, cfg: Config, structure: Primitives, sample_goal, count, clear):
    """Start, goal and floating primitives round a fixed structure, drawn in this order:
    (primitives, start_q, goal, goal_q), or None. clear: (blockers, the floating
    primitives' clearance to the goal, the arm's clearance at the goal pose)."""
    sc = cfg.scenes
    world.set_obstacles(structure)
    start_q = _sample_start(world, rng, sc, cfg.robot.home_q, structure)
    if start_q is None:
        return None
    start_ee = world.ee_position()
    found = sample_goal(start_q, start_ee)
    if found is None:
        return None
    goal, goal_q = found
    blockers, goal_clearance, goal_arm_clearance = clear
    prims = _add_floating(
        world,
        rng,
        sc,
        structure,
        (start_q, start_ee),
        (goal, goal_q),
        count(),
        blockers,
        goal_clearance,
        goal_arm_clearance,
    )
    if prims is None:
        return None
    return prims, start_q, goal, goal_q


def _sample_start(world, rng, sc: ScenesConfig, home_q, prims: Primitives) -> np.ndarray | None:
    for _ in range(sc.max_attempts):
        q = sampling.sample_start_q(rng, sc, home_q, world.q_lower, world.q_upper)
        world.set_q(q)
        ee = world.ee_position()
        if ee[2] < 0.1 or clearance(ee, prims)[0] < sc.start_clearance:
            continue
        if not world.arm_clearance_below(sc.arm_clearance):
            return q
    return None


def _sample_goal(world, rng, sc: ScenesConfig, prims, start_q, start_ee):
    """A goal clear of `prims`, far enough from the start, reachable by IK with the whole
    arm clear: (goal, its IK joint configuration), or None."""
    found = None
    for _ in range(sc.max_attempts):
        goal = sampling.sample_goal(rng, sc)
        if np.linalg.norm(goal - start_ee) < sc.goal_min_distance:
            continue
        if clearance(goal, prims)[0] < sc.goal_clearance:
            continue
        q_goal = _clear_ik(world, goal, start_q, sc.arm_clearance)
        if q_goal is not None:
            found = (goal, q_goal)
            break
    world.set_q(start_q)
    return found


def _clear_ik(world, goal: np.ndarray, rest_q: np.ndarray, margin: float):
    """The IK pose (7,) reaching `goal` (from rest_q) with every link `margin` clear of the
    obstacles, or None. Leaves the arm at that pose."""
    q_goal = world.inverse_kinematics(goal, rest_q)
    world.set_q(q_goal)
    reached = np.linalg.norm(world.ee_position() - goal) <= IK_TOLERANCE
    return q_goal if reached and not world.arm_clearance_below(margin) else None


def _sample_surface_goal(world, rng, cfg: Config, layout, start_q, start_ee):
    """A pre-grasp goal in one of the layout's regions, sc.surface_distance from the nearest
    surface, far enough from the start, reached by IK (from the start, then from home, then
    from sc.ik_random_seeds random poses) with every link sc.goal_arm_clearance clear:
    (goal, its joint configuration), or None."""
    sc = cfg.scenes
    lo, hi = sc.surface_distance
    seeds = (start_q, np.asarray(cfg.robot.home_q, float))
    family_seeds = getattr(getattr(sc, layout.family), "ik_random_seeds", 0)
    n_random = max(sc.ik_random_seeds, family_seeds)
    found = None
    for _ in range(sc.max_attempts):
        goal = layout.sample_goal(rng)
        if np.linalg.norm(goal - start_ee) < sc.goal_min_distance:
            continue
        if not lo <= clearance(goal, layout.primitives)[0] <= hi:
            continue
        found = _first_clear_ik(world, goal, seeds, sc.goal_arm_clearance)
        if found is None and n_random > 0:
            # drawn only here, so scenes made without them stay as they were
            rests = rng.uniform(world.q_lower, world.q_upper, (n_random, 7))
            found = _first_clear_ik(world, goal, rests, sc.goal_arm_clearance)
        if found is not None:
            break
    world.set_q(start_q)
    return found


def _first_clear_ik(world, goal: np.ndarray, rests, margin: float):
    """(goal, the first clear IK pose from the rest poses in turn), or None."""
    for rest in rests:
        q_goal = _clear_ik(world, goal, rest, margin)
        if q_goal is not None:
            return goal, q_goal
    return None


def _add_floating(
    world,
    rng,
    sc: ScenesConfig,
    prims,
    start,
    goal,
    wanted: int,
    blockers: int,
    goal_clearance: float,
    goal_arm_clearance: float,
):
    """Add `wanted` floating primitives, the first `blockers` of them near the straight
    segment from start to goal, each clear of the start's end effector (start_clearance),
    the goal (goal_clearance) and the arm at the start (arm_clearance) and at the goal
    (goal_arm_clearance). start, goal: (joint configuration, end-effector position) pairs."""
    (start_q, start_ee), (goal_p, goal_q) = start, goal
    added = 0
    for _ in range(sc.max_attempts):
        if added == wanted:
            break
        if added < blockers:
            candidate = sampling.sample_blocker(rng, sc, start_ee, goal_p)
        else:
            candidate = sampling.sample_floating(rng, sc)
        if clearance(start_ee, candidate)[0] < sc.start_clearance:
            continue
        if clearance(goal_p, candidate)[0] < goal_clearance:
            continue
        body = world.add_obstacle(candidate)
        world.set_q(goal_q)
        near = world.body_near_arm(body, goal_arm_clearance)
        world.set_q(start_q)
        if near or world.body_near_arm(body, sc.arm_clearance):
            world.remove_obstacle(body)
            continue
        prims = prims.concat(candidate)
        added += 1
    return prims if added == wanted else None
