"""Where the closed loop touches on scenes with a moving obstacle: for each scene whose
executed path touches the true scene, whether it touched the static scene or the mover,
and for the mover: when, how fast the arm moved (joint-space speed round that instant)
and how fast the mover did.

    python scripts/studies/mover_contacts.py --scenes D.h5 [--n 40] [--set KEY=VALUE]

The scenes as docs/closed_loop.md makes them (gen-scenes ... --set scenes.motion=mixed);
the loop as evaluate's closed-loop row runs it (the shipped model). The executed joint path
and its times are taken where the judge receives them (judge._judged is wrapped)."""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

import numpy as np

from cfplan.api import SHIPPED_MODEL
from cfplan.config import load_config
from cfplan.evaluation import judge
from cfplan.evaluation.methods import gain_sources
from cfplan.scenes.generate import mover_box
from cfplan.sim.world import SimWorld
from cfplan.storage.scenes import ScenesFile

SETTINGS = ["perception.voxel_radius=0.02", "scenes.family=mixed", "scenes.motion=mixed"]


def executed_paths():
    """Wrap judge._judged: what it is handed last (joint path, times, static contact)."""
    seen: dict = {}
    judged = judge._judged

    def keep(world, rec, q, ee, contact, cfg, *args, **kwargs):
        seen.update(q=q, t=kwargs.get("times"), static=contact)
        return judged(world, rec, q, ee, contact, cfg, *args, **kwargs)

    judge._judged = keep
    return seen


def first_mover_contact(world, rec, q, t) -> str:
    for i in range(len(q)):
        world.move_obstacle(world.mover, rec.mover.position_at(float(t[i])))
        if world.contact_at(q[i]):
            a, b = max(i - 5, 0), min(i + 5, len(q) - 1)
            arm = np.linalg.norm(q[b] - q[a]) / max(t[b] - t[a], 1e-9)
            p0, p1 = (rec.mover.position_at(float(t[i]) + d) for d in (-0.05, 0.05))
            mover = np.linalg.norm(np.asarray(p1) - np.asarray(p0)) / 0.1
            return (
                f"the mover at t={t[i]:.2f} s (of {t[-1]:.2f}); arm {arm:.2f} rad/s, "
                f"mover {mover:.2f} m/s"
            )
    return "no mover contact found"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", type=Path, required=True)
    parser.add_argument("--n", type=int, default=40)
    parser.add_argument("--set", action="append", default=[])
    args = parser.parse_args()
    cfg = load_config(None, SETTINGS + args.set)
    seen = executed_paths()
    with contextlib.ExitStack() as stack, SimWorld() as world, ScenesFile(args.scenes) as sf:
        sources = gain_sources(["closed-loop"], cfg, args.scenes, SHIPPED_MODEL, None, None, stack)
        for k in sf.indices[: args.n]:
            rec = sf.read(k).with_voxel_radius(cfg.perception.voxel_radius)
            world.set_obstacles(rec.primitives)
            if rec.mover is not None:
                world.add_mover(mover_box(rec.mover, 0.0))
            run = judge.run_closed_loop(world, rec, sources["closed-loop"], cfg)
            if run.metrics["contact"] < 1:
                continue
            kind = rec.mover.kind if rec.mover is not None else "-"
            where = "the static scene" if seen["static"] else first_mover_contact(
                world, rec, seen["q"], np.asarray(seen["t"])
            )
            print(f"scene {k} ({rec.family}, {kind}): touched {where}", flush=True)
            if rec.mover is not None:
                world.move_obstacle(world.mover, rec.mover.position_at(0.0))


if __name__ == "__main__":
    main()
