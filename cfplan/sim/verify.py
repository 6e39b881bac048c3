"""Verified candidates: plan with several gain vectors against what was perceived, check
each path with the arm's sphere model, keep the cheapest safe one. Shared by `plan --depth
--candidates` and evaluate's verified methods, so both choose the same way; nothing here
sees the true scene."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from cfplan.config import Config
from cfplan.core.geometry import SPHERE, Primitives
from cfplan.perception.visibility import VisibilityMap
from cfplan.planner.guide import Guide
from cfplan.robot.arm import KinematicArm
from cfplan.robot.distance import PathCheck, UnseenExposure, VoxelGrid, check_path, unseen_exposure
from cfplan.sim.rollout import Rollout, joint_path_rollout, run_rollout

PICKS = ("cheapest", "first")


@dataclass(frozen=True)
class Verified:
    """One candidate's plan: its gains (36,), the rollout and the whole-arm check."""

    gains: np.ndarray
    rollout: Rollout
    check: PathCheck
    safe_success: bool  # reached, no arm contact, and (verify.unseen refuse) seen space only
    check_seconds: float
    exposure: UnseenExposure | None = None  # through unseen space (with a visibility map)
    reached: bool = False  # within cost.success_distance of the goal
    guided: bool = False  # it followed the guide (verify.guide)
    guide_path: bool = False  # the guide's own path (tried where following it failed)

    @property
    def clear_of_seen(self) -> bool:
        """Reached with no arm contact against what the camera saw."""
        return self.reached and not (self.check.contact or self.rollout.contact)

    @property
    def unverified(self) -> bool:
        """Clear of what was seen, but refused: it passes through unseen space."""
        return self.clear_of_seen and not self.safe_success


def spheres_as_primitives(voxels: np.ndarray) -> Primitives:
    """Voxel spheres (N, 4) as primitives: the only geometry a plan from perception knows."""
    n = len(voxels)
    size = np.zeros((n, 3))
    size[:, 0] = voxels[:, 3]
    quat = np.tile([0.0, 0.0, 0.0, 1.0], (n, 1))
    return Primitives(np.full(n, SPHERE, np.int64), voxels[:, :3].copy(), quat, size)


def verify_candidates(
    options: list[np.ndarray],
    voxels: np.ndarray,
    start_q: np.ndarray,
    goal: np.ndarray,
    cfg: Config,
    seed: int = 0,
    grid: VoxelGrid | None = None,
    pick: str = "cheapest",
    visibility: VisibilityMap | None = None,
    guide: Callable[[], Guide | None] | None = None,
) -> tuple[int, list[Verified]]:
    """Plan with each gain vector (36,) against the voxels (N, 4), check each path densely;
    returns the index of the chosen plan and the result of every candidate tried.

    pick "cheapest": all are tried, the cheapest safe success is chosen (else the cheapest
    plan, safe ones and then lower J first). pick "first": they are tried in the order
    given and the first safe success is chosen at once (the latency of one plan when the
    first proposal is safe; the same fallback when none is).

    A candidate with another behind it gives way to it once it stalls (verify.
    give_way_time): a rollout only ends earlier, so a candidate that succeeds plans the
    same path either way, and the time of a stuck one goes to the next.

    visibility: what the camera saw (perception.visibility); each path's passage through unseen
    space is measured, and with verify.unseen refuse a path deeper in it than
    verify.unseen_tolerance is no safe success.

    guide() -> Guide or None: the guide one more candidate (the first gain vector's)
    follows, planned when verify.guide asks for it (fallback or auto: after the others,
    where none is a safe success; always: before them); None where no guide is found.
    Where that candidate is no safe success either, the guide's own path is checked."""
    if pick not in PICKS:
        raise ValueError(f"pick must be one of {', '.join(PICKS)}, got {pick!r}")
    policy = "never" if guide is None else cfg.verify.guide.replace("auto", "fallback")
    grid = grid if grid is not None else VoxelGrid.build(voxels)
    plan = _Candidates(voxels, start_q, goal, cfg, seed, grid, visibility)
    results: list[Verified] = []

    def guided() -> None:
        path = guide()
        if path is None:
            return
        results.append(plan.verified(options[0], last=True, guide=path))
        if not results[-1].safe_success:  # the sampler's path itself, checked the same way
            own = joint_path_rollout(path.q, goal, plan.obstacles, cfg)
            results.append(plan.checked(own, options[0], guided=True, guide_path=True))

    if policy == "always":
        guided()
    for i, gains in enumerate(options):
        if pick == "first" and any(v.safe_success for v in results):
            break
        last = i == len(options) - 1 and policy != "fallback"
        results.append(plan.verified(gains, last))
    if policy == "fallback" and not any(v.safe_success for v in results):
        guided()
    order = sorted(range(len(results)), key=lambda i: (not results[i].safe_success, _j(results[i])))
    return order[0], results


class _Candidates:
    """Plans and checks one candidate at a time against the same perceived scene."""

    def __init__(self, voxels, start_q, goal, cfg: Config, seed, grid, visibility):
        self.voxels, self.start_q, self.goal, self.cfg, self.seed = voxels, start_q, goal, cfg, seed
        self.grid, self.visibility = grid, visibility
        self.arm = KinematicArm()
        self.obstacles = spheres_as_primitives(voxels)
        self.impatient = giving_way(cfg)

    def verified(self, gains, last: bool, guide: Guide | None = None) -> Verified:
        """The rollout of gains (the last candidate runs to the time limit, the others give
        way at a stall) and its whole-arm check."""
        cfg = self.cfg
        r = run_rollout(
            self.arm, self.obstacles, self.voxels, self.start_q, self.goal, gains,
            cfg if last else self.impatient, self.seed, guide,
        )  # fmt: skip
        return self.checked(r, gains, guide is not None)

    def checked(self, r: Rollout, gains, guided: bool, guide_path: bool = False) -> Verified:
        """A rollout's whole-arm check. guide_path: r is the guide's own path (gains: those of
        the guided candidate it stands in for)."""
        cfg = self.cfg
        t0 = time.perf_counter()
        check = check_path(r.q, self.grid, fine=cfg.verify.fine_arm_check)
        reached = r.cost.goal_distance <= cfg.cost.success_distance
        safe = reached and not (check.contact or r.contact)
        exposure = None
        if self.visibility is not None:
            tolerance = cfg.verify.unseen_tolerance
            exposure = unseen_exposure(r.q, r.t, self.visibility, tolerance)
            if cfg.verify.unseen == "refuse" and exposure.exceeds(tolerance):
                safe = False
        seconds = time.perf_counter() - t0
        gains = np.asarray(gains, float)
        return Verified(gains, r, check, safe, seconds, exposure, reached, guided, guide_path)


def giving_way(cfg: Config) -> Config:
    """cfg with the rollout ending at a stall of verify.give_way_time, or of its own
    rollout.stall_time where that is shorter (0: unchanged)."""
    patience, own = cfg.verify.give_way_time, cfg.rollout.stall_time
    if patience <= 0:
        return cfg
    stall = patience if own <= 0 else min(own, patience)
    return replace(cfg, rollout=replace(cfg.rollout, stall_time=stall))


def _j(v: Verified) -> float:
    return v.rollout.cost.J
