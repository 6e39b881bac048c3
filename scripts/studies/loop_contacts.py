"""Where the closed loop's executed path first touches the true scene (static or the mover):
the link, when, how deep, and what the living map held at the contact point in the frame
before (free, unseen or occupied; how far the nearest voxel sphere; the loop's status),
and the ticks at which the map first counted that cell seen.

    python scripts/studies/loop_contacts.py --scenes D.h5 [--scenes-at 5,8,39] [--set KEY=VALUE]

The scenes as docs/closed_loop.md makes them (gen-scenes ... --set scenes.motion=mixed);
the loop as evaluate's closed-loop row runs it (the shipped model)."""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

import numpy as np

from cfplan.api import SHIPPED_MODEL
from cfplan.config import load_config
from cfplan.control import reactive
from cfplan.evaluation import judge
from cfplan.evaluation.methods import gain_sources
from cfplan.robot import kinematics as kin
from cfplan.scenes.generate import mover_box
from cfplan.sim.world import SimWorld
from cfplan.storage.scenes import ScenesFile

SETTINGS = ["perception.voxel_radius=0.02", "scenes.family=mixed", "scenes.motion=mixed"]
STATE = {0: "unseen", 1: "free", 2: "occupied"}


def record_ticks(snapshots: list):
    """Wrap ReactivePlanner.step: each tick's time, voxels, seen/unseen map and status."""
    step = reactive.ReactivePlanner.step

    def recorded(self, depth, camera, q, t):
        command = step(self, depth, camera, q, t)
        vis = self.map.visibility()
        snapshots.append(
            dict(t=t, voxels=self.map.voxels(), state=vis.state.copy(), lo=vis.lo,
                 pitch=vis.pitch, status=command.status, clearance=command.clearance)
        )  # fmt: skip
        return command

    reactive.ReactivePlanner.step = recorded


def executed_path() -> dict:
    """Wrap judge._judged: the executed joint path and its times."""
    seen: dict = {}
    judged = judge._judged

    def keep(world, rec, q, ee, contact, cfg, *args, **kwargs):
        seen.update(q=q, t=np.asarray(kwargs.get("times")))
        return judged(world, rec, q, ee, contact, cfg, *args, **kwargs)

    judge._judged = keep
    return seen


def first_contact(world, rec, q, t):
    """(sample index, PyBullet contact point) of the first contact along the path, the
    mover where it is at each sample; None where none lies on a sample."""
    obstacles = set(world.obstacles)
    for i in range(len(q)):
        if rec.mover is not None:
            world.move_obstacle(world.mover, rec.mover.position_at(float(t[i])))
        world.set_q(q[i])
        world.client.performCollisionDetection()
        points = [
            p for p in world.client.getContactPoints(bodyA=world.robot)
            if p[2] in obstacles and p[8] <= 0.0
        ]  # fmt: skip
        if points:
            return i, min(points, key=lambda p: p[8])
    return None


def describe(world, rec, q, t, snapshots) -> str:
    found = first_contact(world, rec, q, t)
    if found is None:
        return "touches between the executed samples"
    i, point = found
    body = "the mover" if rec.mover is not None and point[2] == world.mover else "the static scene"
    x = np.asarray(point[6])
    before = [s for s in snapshots if s["t"] <= t[i]][-1]
    cell = tuple(np.floor((x - before["lo"]) / before["pitch"]).astype(int))
    voxels = before["voxels"]
    nearest = np.inf
    if len(voxels):
        nearest = (np.linalg.norm(voxels[:, :3] - x, axis=1) - voxels[:, 3]).min()
    first_seen = next((s["t"] for s in snapshots if s["state"][cell] != 0), None)
    to_goal = np.linalg.norm(kin.ee_position(q[i]) - rec.goal)
    return (
        f"{body}, link {point[3]} at t={t[i]:.2f} s (of {t[-1]:.2f}), {to_goal * 100:.1f} cm "
        f"from the goal, at {np.round(x, 3).tolist()}, {-point[8] * 100:.1f} cm deep there; "
        f"the frame at {before['t']:.1f} s: "
        f"cell {STATE.get(int(before['state'][cell]), '?')}, nearest voxel sphere "
        f"{nearest * 100:.1f} cm, status {before['status']}; the cell first seen at "
        f"{'never' if first_seen is None else f'{first_seen:.1f} s'}"
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", type=Path, required=True)
    parser.add_argument("--scenes-at", default="", help="comma-separated indices (default all)")
    parser.add_argument("--set", action="append", default=[])
    args = parser.parse_args()
    cfg = load_config(None, SETTINGS + args.set)
    snapshots: list = []
    record_ticks(snapshots)
    path = executed_path()
    with contextlib.ExitStack() as stack, SimWorld() as world, ScenesFile(args.scenes) as sf:
        sources = gain_sources(["closed-loop"], cfg, args.scenes, SHIPPED_MODEL, None, None, stack)
        picked = [int(k) for k in args.scenes_at.split(",") if k] or list(sf.indices)
        for k in picked:
            snapshots.clear()
            rec = sf.read(k).with_voxel_radius(cfg.perception.voxel_radius)
            world.set_obstacles(rec.primitives)
            if rec.mover is not None:
                world.add_mover(mover_box(rec.mover, 0.0))
            run = judge.run_closed_loop(world, rec, sources["closed-loop"], cfg)
            if run.metrics["contact"] >= 1:
                where = describe(world, rec, path["q"], path["t"], snapshots)
                print(f"scene {k} ({rec.family}, {rec.mover.kind if rec.mover else '-'}): {where}")
            if rec.mover is not None:
                world.move_obstacle(world.mover, rec.mover.position_at(0.0))


if __name__ == "__main__":
    main()
