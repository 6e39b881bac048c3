"""The closed loop's ticks per scene as evaluate's closed-loop row runs them (the shipped
model): each scene's tick p50 and p99 after the first tick (the lockstep wait for a re-plan
left out, as evaluate leaves it out) and its slowest ticks with their parts' timings.

    python scripts/studies/loop_ticks.py --scenes D.h5 [--scenes-at 9,7] [--slowest 5]

The scenes as docs/closed_loop.md makes them (gen-scenes ... --set scenes.motion=mixed)."""

from __future__ import annotations

import argparse
import contextlib
import time
from pathlib import Path

import numpy as np

from cfplan.api import SHIPPED_MODEL
from cfplan.config import load_config
from cfplan.control import reactive
from cfplan.evaluation import judge
from cfplan.evaluation.methods import gain_sources
from cfplan.scenes.generate import mover_box
from cfplan.sim.world import SimWorld
from cfplan.storage.scenes import ScenesFile

SETTINGS = ["perception.voxel_radius=0.02", "scenes.family=mixed", "scenes.motion=mixed"]


def record_ticks(ticks: list) -> None:
    """Wrap ReactivePlanner.step: each tick's own time (s), frame time, status, commitment
    and timings (ms)."""
    step = reactive.ReactivePlanner.step

    def recorded(self, depth, camera, q, t):
        t0 = time.perf_counter()
        command = step(self, depth, camera, q, t)
        own = time.perf_counter() - t0 - command.timings.get("replan_wait_s", 0.0)
        parts = {k: round(v * 1e3, 1) for k, v in command.timings.items()}
        ticks.append((own, t, command.status, self.commitment, parts))
        return command

    reactive.ReactivePlanner.step = recorded


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", type=Path, required=True)
    parser.add_argument("--scenes-at", default="", help="comma-separated indices (default all)")
    parser.add_argument("--slowest", type=int, default=0, help="ticks to list per scene")
    parser.add_argument("--set", action="append", default=[])
    args = parser.parse_args()
    cfg = load_config(None, SETTINGS + args.set)
    ticks: list = []
    record_ticks(ticks)
    with contextlib.ExitStack() as stack, SimWorld() as world, ScenesFile(args.scenes) as sf:
        sources = gain_sources(["closed-loop"], cfg, args.scenes, SHIPPED_MODEL, None, None, stack)
        for k in [int(k) for k in args.scenes_at.split(",") if k] or list(sf.indices):
            ticks.clear()
            rec = sf.read(k).with_voxel_radius(cfg.perception.voxel_radius)
            world.set_obstacles(rec.primitives)
            if rec.mover is not None:
                world.add_mover(mover_box(rec.mover, 0.0))
            judge.run_closed_loop(world, rec, sources["closed-loop"], cfg)
            steady = np.array([tick[0] for tick in ticks[1:]] or [ticks[0][0]]) * 1e3
            kind = rec.mover.kind if rec.mover is not None else "static"
            p50, p99 = np.median(steady), np.percentile(steady, 99)
            print(f"scene {k} ({rec.family}, {kind}): {len(ticks)} ticks, "
                  f"p50 {p50:.1f} ms, p99 {p99:.1f} ms")  # fmt: skip
            slowest = sorted(ticks[1:], key=lambda tick: -tick[0])[: args.slowest]
            for own, t, status, commitment, parts in slowest:
                print(f"  {own * 1e3:6.1f} ms at t={t:.1f} s, {status}, {commitment}: {parts}")
            if rec.mover is not None:
                world.move_obstacle(world.mover, rec.mover.position_at(0.0))


if __name__ == "__main__":
    main()
