"""Scene randomisation (numpy only): a seeded Generator in, primitives and candidates out.

The checks that need the robot (start arm collision-free, goal reachable) live in
`cfplan.stages.gen_scenes`, which draws candidates from here until they pass.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cfplan.config import BoxRegion, ScenesConfig
from cfplan.core.geometry import (
    BOX,
    CYLINDER,
    SPHERE,
    Primitives,
    clearance,
    make_primitive,
    random_quaternion,
)
from cfplan.scenes.motion import Mover


@dataclass(frozen=True)
class Scene:
    """One planning problem: obstacles, a collision-free start and a reachable goal."""

    primitives: Primitives
    start_q: np.ndarray  # (7,)
    goal: np.ndarray  # (3,)
    seed: int  # root seed of the run
    index: int  # scene index within the run
    goal_q: np.ndarray  # (7,) a collision-free IK pose at the goal (checked at generation)
    family: str = "paper"
    attempts: int = 1  # candidate scenes drawn until this one passed (the rest: rejected)
    mover: Mover | None = None  # an obstacle that moves during the task (scenes.motion)


def straight_line_blocked(start: np.ndarray, goal: np.ndarray, prims: Primitives) -> bool:
    """Whether the straight segment start (3,) -> goal (3,) passes through a primitive
    (checked every 5 mm)."""
    n = max(2, int(np.ceil(np.linalg.norm(goal - start) / 0.005)) + 1)
    points = start + np.linspace(0.0, 1.0, n)[:, None] * (goal - start)
    return bool(len(prims) and clearance(points, prims).min() <= 0.0)


def scene_rng(root_seed: int, index: int) -> np.random.Generator:
    """The scene's own generator: scene k is the same whatever N is or who generates it."""
    return np.random.default_rng(np.random.SeedSequence(entropy=root_seed, spawn_key=(index,)))


def uniform(rng: np.random.Generator, bounds) -> float:
    lo, hi = bounds
    return float(rng.uniform(lo, hi))


def sample_in_box(rng: np.random.Generator, box: BoxRegion) -> np.ndarray:
    return rng.uniform(np.asarray(box.lo), np.asarray(box.hi))


def sample_furniture(rng: np.random.Generator, cfg: ScenesConfig) -> Primitives:
    """A pillar on one side of the robot, a wall on the other, a desk in front."""
    side = 1.0 if rng.random() < 0.5 else -1.0
    pillar_r = uniform(rng, cfg.pillar_radius)
    pillar = make_primitive(
        CYLINDER,
        (
            uniform(rng, (-0.15, 0.25)),
            side * uniform(rng, cfg.pillar_distance),
            cfg.pillar_height / 2,
        ),
        (pillar_r, cfg.pillar_height / 2, 0.0),
    )
    length, thickness, height = cfg.wall_size
    wall = make_primitive(
        BOX,
        (uniform(rng, (0.15, 0.35)), -side * uniform(rng, cfg.wall_distance), height / 2),
        (length / 2, thickness / 2, height / 2),
    )
    depth, width, slab = cfg.desk_size
    top = uniform(rng, cfg.desk_top)
    desk = make_primitive(
        BOX,
        (uniform(rng, cfg.desk_front) + depth / 2, uniform(rng, (-0.1, 0.1)), top - slab / 2),
        (depth / 2, width / 2, slab / 2),
    )
    return pillar.concat(wall).concat(desk)


def sample_floating(rng: np.random.Generator, cfg: ScenesConfig) -> Primitives:
    """One floating cuboid, sphere or cylinder with a random pose and size."""
    kind = int(rng.integers(0, 3))
    position = sample_in_box(rng, cfg.floating_region)
    if kind == SPHERE:
        return make_primitive(SPHERE, position, (uniform(rng, cfg.floating_radius), 0.0, 0.0))
    quaternion = random_quaternion(rng)
    if kind == BOX:
        size = rng.uniform(*cfg.floating_half_extent, size=3)
    else:
        size = (
            uniform(rng, cfg.floating_radius),
            uniform(rng, cfg.floating_cylinder_half_length),
            0.0,
        )
    return make_primitive(kind, position, size, quaternion)


def sample_blocker(
    rng: np.random.Generator, cfg: ScenesConfig, start: np.ndarray, goal: np.ndarray
) -> Primitives:
    """A floating primitive centred near the straight segment start -> goal, so that the
    straight line is blocked and the planner has to go round."""
    prim = sample_floating(rng, cfg)
    t = uniform(rng, (0.35, 0.65))
    centre = start + t * (goal - start) + rng.normal(0.0, cfg.blocker_offset, 3)
    return Primitives(prim.kind, centre[None], prim.quaternion, prim.size)


def sample_floating_count(rng: np.random.Generator, cfg: ScenesConfig) -> int:
    lo, hi = cfg.n_floating
    return int(rng.integers(lo, hi + 1))


def sample_start_q(
    rng: np.random.Generator,
    cfg: ScenesConfig,
    home_q: tuple[float, ...],
    lower: np.ndarray,
    upper: np.ndarray,
) -> np.ndarray:
    """A joint configuration (7,) near home_q (7,), within the joint limits."""
    q = np.asarray(home_q) + rng.uniform(-cfg.start_q_noise, cfg.start_q_noise, 7)
    return np.clip(q, lower, upper)


def sample_goal(rng: np.random.Generator, cfg: ScenesConfig) -> np.ndarray:
    return sample_in_box(rng, cfg.goal_region)
