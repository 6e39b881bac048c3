"""Which of a model's bank vectors succeed on which scene, judged as evaluate's K = 1 rows
are (evaluate.run_gains: the planner on the true scene, densely re-checked).

    python scripts/bank_outcomes.py --scenes S.h5 --model M.pt --out OUT.npz
        [--part i/n] [--scenes-limit N]

Writes OUT.npz (atomically, after every 10 scenes; a rerun resumes): indices (S,),
success (S, V), cost (S, V), bank (V, 36). --part i/n takes every n-th scene from the i-th,
so n processes share the work; merge the parts with --merge OUT part files.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from cfplan.config import load_config
from cfplan.learn.predictor import load_model
from cfplan.sim.world import SimWorld
from cfplan.stages.evaluate import _warm_up, run_gains
from cfplan.storage.atomic import atomic_write
from cfplan.storage.scenes import ScenesFile


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", type=Path)
    parser.add_argument("--model", type=Path, default=Path("runs/portfolio/model.pt"))
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--part", default="0/1")
    parser.add_argument("--limit", type=int, default=None, help="the first N scenes only")
    parser.add_argument("--merge", nargs="*", type=Path, default=None)
    args = parser.parse_args()
    if args.merge is not None:
        return merge(args.merge, args.out)
    part, parts = (int(x) for x in args.part.split("/"))
    cfg = load_config(None, ["scenes.family=mixed"])
    bank = np.asarray(load_model(args.model).bank, float)
    with ScenesFile(args.scenes) as sf, SimWorld() as world:
        indices = sf.indices[: args.limit][part::parts]
        success = np.zeros((len(indices), len(bank)), bool)
        cost = np.full((len(indices), len(bank)), np.inf)
        done = 0
        if args.out.exists():
            kept = np.load(args.out)
            if np.array_equal(kept["bank"], bank) and np.array_equal(kept["indices"], indices):
                done = int(kept["done"])
                success[:done], cost[:done] = kept["success"][:done], kept["cost"][:done]
        radius = cfg.perception.voxel_radius
        _warm_up(world, sf.read(indices[0]).with_voxel_radius(radius), cfg)
        t0 = time.perf_counter()
        for s in range(done, len(indices)):
            rec = sf.read(indices[s]).with_voxel_radius(radius)
            world.set_obstacles(rec.primitives)
            for v, gains in enumerate(bank):
                m = run_gains(world, rec, gains, cfg).metrics
                success[s, v], cost[s, v] = bool(m["success"]), m["J"]
            if (s + 1) % 10 == 0 or s + 1 == len(indices):
                save(
                    args.out,
                    indices=np.asarray(indices),
                    success=success,
                    cost=cost,
                    bank=bank,
                    done=s + 1,
                )
                rate = (time.perf_counter() - t0) / (s + 1 - done)
                print(
                    f"{s + 1}/{len(indices)} scenes ({rate:.1f} s per scene); success per "
                    f"vector {np.round(success[: s + 1].mean(axis=0), 2).tolist()}",
                    flush=True,
                )


def save(path: Path, **arrays) -> None:
    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)

    atomic_write(path, write)


def merge(parts: list[Path], out: Path) -> None:
    loaded = [np.load(p) for p in parts]
    for p, k in zip(parts, loaded, strict=True):
        if int(k["done"]) != len(k["indices"]):
            sys.exit(f"{p} is not finished ({int(k['done'])}/{len(k['indices'])})")
    indices = np.concatenate([k["indices"] for k in loaded])
    order = np.argsort(indices)
    save(
        out,
        indices=indices[order],
        bank=loaded[0]["bank"],
        done=len(indices),
        **{f: np.concatenate([k[f] for k in loaded])[order] for f in ("success", "cost")},
    )
    print(f"wrote {out}: {len(indices)} scenes")


if __name__ == "__main__":
    sys.exit(main())
