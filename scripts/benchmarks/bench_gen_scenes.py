"""Scenes per second of `gen-scenes` (default config, 640 x 480), one process.

python scripts/benchmarks/bench_gen_scenes.py [--n 20]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from _bench import percentile_table, pin_one_core

pin_one_core()

from cfplan.config import load_config  # noqa: E402
from cfplan.scenes.generate import generate_one  # noqa: E402
from cfplan.sim.camera import Camera  # noqa: E402
from cfplan.sim.world import SimWorld  # noqa: E402
from cfplan.stages.gen_scenes import run as generate_scenes  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--config", default=None)
    args = parser.parse_args()
    cfg = load_config(args.config)
    camera = Camera.from_config(cfg.camera)
    per_scene = []
    with SimWorld() as world:
        generate_one(world, camera, cfg, 0, 0)  # warm-up (numba compile)
        for k in range(args.n):
            t0 = time.perf_counter()
            generate_one(world, camera, cfg, 1, k)
            per_scene.append(time.perf_counter() - t0)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        generate_scenes(cfg, args.n, 1, Path(tmp) / "scenes.h5")
        total = time.perf_counter() - t0
    print(f"gen-scenes, {cfg.camera.width} x {cfg.camera.height}, one core, {args.n} scenes")
    print(percentile_table({"one scene (sample+render+perceive)": per_scene}, "s"))
    print(f"end to end incl. HDF5 writes: {total:.2f} s -> {args.n / total:.2f} scenes/s")


if __name__ == "__main__":
    main()
