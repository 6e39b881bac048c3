"""Can one prediction choose among the bank? Three measurements on a bank's outcomes
(`cfplan label-bank`) on training and test scenes:

1. the ceiling: each bank vector's test success, the best one (best fixed) and the best of
   the bank per scene;
2. a chooser with no network: k nearest training scenes in 28 geometric features of what
   plan time knows (the voxels near the goal and the straight segment to it, occupancy in
   six directions round the goal, start and goal), picking the vector that succeeded most
   among them (shrunk towards its overall success by alpha scenes); 5-fold
   cross-validation on the training scenes, then the test scenes;
3. how stable an outcome is: the first --perturbed bank vectors rolled out again on every
   test scene with their gains changed by 1 % (seeded Gaussian, relative), and how many
   outcomes flip.

    python scripts/studies/study_choice.py --data data/mixed2cm [--perturbed 4] [--workers 2]

Needs DATA/train_scenes.h5, train_bank.h5, test_scenes.h5 and test_bank.h5.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from cfplan.storage.outcomes import OutcomesFile
from cfplan.storage.scenes import ScenesFile

NEAR_GOAL = (0.1, 0.2, 0.3)  # m: voxel counts within these of the goal
NEAR_SEGMENT = (0.05, 0.1, 0.2)  # m: ... and of the straight start-goal segment
CONE_REACH, CONE_WIDTH = 0.3, 0.12  # m: occupancy along each axis direction from the goal


def segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points p (N, 3) from the segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / max(float(ab @ ab), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[:, None] * ab), axis=1)


def scene_features(voxels: np.ndarray, start: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """(28,) features of voxels (V, 4), the start end-effector point and the goal (3,)."""
    centres, radii = voxels[:, :3], voxels[:, 3]
    to_goal = np.linalg.norm(centres - goal, axis=1) - radii
    to_segment = segment_distance(centres, start, goal) - radii
    out = [to_goal.min(), *[(to_goal < r).sum() for r in NEAR_GOAL]]
    out += [to_segment.min(), *[(to_segment < r).sum() for r in NEAR_SEGMENT]]
    out += [*goal, *start, np.linalg.norm(goal - start), len(centres)]
    rel = centres - goal
    for axis in range(3):
        lateral = np.linalg.norm(np.delete(rel, axis, axis=1), axis=1)
        for sign in (1.0, -1.0):
            along = sign * rel[:, axis]
            inside = (along > 0) & (along < CONE_REACH) & (lateral < CONE_WIDTH)
            out += [along[inside].min() if inside.any() else CONE_REACH, inside.sum()]
    return np.array(out, float)


def features_of(scenes: Path, indices: np.ndarray) -> np.ndarray:
    with ScenesFile(scenes) as sf:
        rows = []
        for k in indices:
            rec = sf.read(int(k))
            rows.append(scene_features(rec.voxels, rec.start_ee, rec.goal))
    return np.array(rows)


def nearest_choice(
    query: np.ndarray, ref: np.ndarray, success: np.ndarray, k: int, alpha: float
) -> np.ndarray:
    """The bank column (Q,) each query row (Q, F) picks from its k nearest ref rows (R, F)
    and their successes (R, V); ties go to the vector better on all of ref."""
    prior = success.mean(axis=0)
    dist = ((query[:, None, :] - ref[None]) ** 2).sum(axis=-1)
    nearest = np.argsort(dist, axis=1, kind="stable")[:, :k]
    score = (success[nearest].sum(axis=1) + alpha * prior) / (k + alpha)
    return np.argmax(score + 1e-9 * prior, axis=1)


def cross_validated(x: np.ndarray, success: np.ndarray, k: int, alpha: float) -> float:
    folds = np.random.default_rng(0).permutation(len(x)) % 5
    picks = np.empty(len(x), int)
    for f in range(5):
        held = folds == f
        picks[held] = nearest_choice(x[held], x[~held], success[~held], k, alpha)
    return float(success[np.arange(len(x)), picks].mean())


def perturbed_outcomes(job: tuple) -> list[tuple[int, int, bool, bool]]:
    """(scene row, vector, stored success, success with perturbed gains) for one scene."""
    from cfplan.sim.check import judged_rollout
    from cfplan.sim.world import SimWorld

    scenes, row, index, bank, stored, noise, cfg = job
    with ScenesFile(scenes) as sf, SimWorld() as world:
        rec = sf.read(index).with_voxel_radius(cfg.perception.voxel_radius)
        world.set_obstacles(rec.primitives)
        out = []
        for v in range(len(noise)):
            gains = bank[v] * (1.0 + 0.01 * noise[v])
            success = judged_rollout(world, rec, gains, cfg).cost.success
            out.append((row, v, bool(stored[v]), bool(success)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", type=Path, default=Path("data/mixed2cm"))
    parser.add_argument("--perturbed", type=int, default=4)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    t0 = time.perf_counter()
    with OutcomesFile(args.data / "train_bank.h5") as f:
        train = f.read_all()
    with OutcomesFile(args.data / "test_bank.h5") as f:
        test, cfg = f.read_all(), f.config
    if not np.allclose(train.bank, test.bank):
        raise SystemExit("the two outcomes files hold different banks")
    s_train, s_test = train.success.astype(float), test.success.astype(float)
    best = int(np.argmax(s_train.sum(axis=0)))
    print(f"bank success on the test scenes: {', '.join(f'{s:.1%}' for s in s_test.mean(0))}")
    print(
        f"best fixed (vector {best}, the best on the training scenes): "
        f"{s_test[:, best].mean():.1%}; best of the bank per scene: {s_test.max(1).mean():.1%}"
    )
    x_train = features_of(args.data / "train_scenes.h5", train.indices)
    x_test = features_of(args.data / "test_scenes.h5", test.indices)
    mu, sd = x_train.mean(axis=0), x_train.std(axis=0) + 1e-9
    z_train, z_test = (x_train - mu) / sd, (x_test - mu) / sd
    print("\nnearest training scenes (28 features): success of the pick")
    print(f"{'k':>4} {'alpha':>6} {'5-fold CV (train)':>18} {'test':>6}")
    for k, alpha in ((5, 20), (10, 5), (20, 5), (80, 0)):
        cv = cross_validated(z_train, s_train, k, alpha)
        picks = nearest_choice(z_test, z_train, s_train, k, alpha)
        on_test = s_test[np.arange(len(picks)), picks].mean()
        print(f"{k:>4} {alpha:>6} {cv:>18.1%} {on_test:>6.1%}")
    noise = np.random.default_rng(1).normal(size=(args.perturbed, len(train.bank[0])))
    jobs = [
        (args.data / "test_scenes.h5", r, int(k), test.bank, test.success[r], noise, cfg)
        for r, k in enumerate(test.indices)
    ]
    with ProcessPoolExecutor(args.workers) as pool:
        rows = np.array([o for out in pool.map(perturbed_outcomes, jobs) for o in out])
    stored, again = rows[:, 2].astype(bool), rows[:, 3].astype(bool)
    print(
        f"\ngains changed by 1 %: {len(rows)} outcomes ({args.perturbed} vectors x "
        f"{len(jobs)} test scenes), {np.mean(stored != again):.1%} flip; "
        f"{np.sum(stored & ~again)} of {stored.sum()} successes fail, "
        f"{np.sum(~stored & again)} of {(~stored).sum()} failures succeed"
    )
    print(f"(whole study {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
