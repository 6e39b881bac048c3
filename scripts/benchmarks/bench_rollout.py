"""Wall time of full PMAF rollouts on generated scenes (one core), and whether gains matter.

    python scripts/benchmarks/bench_rollout.py [--n 20] [--seed 7] [--out DIR] [--profile]
    python scripts/benchmarks/bench_rollout.py --replay data/mixed [--n 4] [--every 2]
        [--set KEY=VALUE]

Prints a percentile table of rollout wall time and control steps per second for the
default gains, then J and success over the same scenes for the default gains and three
other gain vectors. With --out, writes each default-gain rollout's summary.json there.
With --replay DATA: rolls out again the labelling search (every --every-th evaluation of
the first --n labelled training scenes of DATA, with the labels' stored config) and tells how
those rollouts end (goal reached, contact, stalled, time limit): their count, simulated
time and share of the wall time, i.e. where labelling spends its rollout time, the whole
rollout wall time and the sum of their J (the same sum: the same rollouts); --set changes the
stored config (e.g. planner.prediction_steps=60); --profile profiles the replayed rollouts.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import tempfile
import time
from pathlib import Path

from _bench import percentile_table, pin_one_core

pin_one_core()

import numpy as np  # noqa: E402

from cfplan.config import load_config  # noqa: E402
from cfplan.planner import gains as G  # noqa: E402, N812
from cfplan.planner.gains import default_gains  # noqa: E402
from cfplan.sim.rollout import run_rollout  # noqa: E402
from cfplan.sim.world import SimWorld  # noqa: E402
from cfplan.stages.gen_scenes import run as generate_scenes  # noqa: E402
from cfplan.storage.scenes import ScenesFile  # noqa: E402


def gain_variants(cfg) -> dict[str, np.ndarray]:
    base = default_gains(cfg.planner)
    no_cf = base.copy()
    no_cf[G.group_slice("k_cf")] = 0.0
    prior = G.from_groups(
        {"k_p": 2, "k_v": 4, "k_cf": 4, "k_manip": 4, "k_r": [2, 4, 4, 4, 4, 4, 4]}, 0.5
    )
    cautious = base.copy()
    cautious[G.group_slice("k_r")] = 4.0
    cautious[G.group_slice("k_cf")] = 20.0
    cautious[G.R_D] = 0.5
    return {
        "default": base,
        "no circular field (k_cf=0)": no_cf,
        "prior code's defaults": prior,
        "cautious (k_r 4, k_cf 20, r_d 0.5)": cautious,
    }


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--n", type=int, default=20)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--config", default=None)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--replay", type=Path, default=None)
    parser.add_argument("--every", type=int, default=2)
    parser.add_argument("--set", action="append", default=[], help="with --replay: KEY=VALUE")
    args = parser.parse_args()
    if args.replay is not None:
        return replay(args.replay, min(args.n, 1000), args.every, args.set, args.profile)
    cfg = load_config(args.config)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "scenes.h5"
        generate_scenes(cfg, args.n, args.seed, path)
        with ScenesFile(path) as f:
            records = [f.read(k) for k in f.indices]
    variants = gain_variants(cfg)
    results: dict[str, list] = {name: [] for name in variants}
    with SimWorld() as world:
        world.set_obstacles(records[0].primitives)  # warm-up: numba compile / cache load
        r0 = records[0]
        run_rollout(world, r0.primitives, r0.voxels, r0.start_q, r0.goal, variants["default"], cfg)
        profiler = cProfile.Profile() if args.profile else None
        for name, p in variants.items():
            for rec in records:
                world.set_obstacles(rec.primitives)
                if profiler and name == "default":
                    profiler.enable()
                r = run_rollout(world, rec.primitives, rec.voxels, rec.start_q, rec.goal, p, cfg)
                if profiler and name == "default":
                    profiler.disable()
                results[name].append(r)
                if args.out and name == "default":
                    args.out.mkdir(parents=True, exist_ok=True)
                    (args.out / f"scene_{rec.index:03d}_summary.json").write_text(
                        json.dumps(r.summary(), indent=2)
                    )
    default = results["default"]
    walls = [r.wall_time for r in default]
    steps = [len(r.t) - 1 for r in default]
    print(
        f"PMAF rollouts, default gains, {len(default)} generated scenes (seed {args.seed}), "
        "one core"
    )
    print(percentile_table({"rollout wall time": walls}, "s"))
    print(percentile_table({"simulated time": [r.t[-1] for r in default]}, "s"))
    print(
        f"median {np.median(walls):.3f} s, p90 {np.percentile(walls, 90):.3f} s per rollout; "
        f"{sum(steps) / sum(walls):.0f} control steps/s "
        f"({cfg.rollout.control_dt * 1e3:.0f} ms steps, planner ticks every "
        f"{cfg.planner.tick * 1e3:.0f} ms)"
    )
    print()
    head = f"{'gains':<38} {'success':>8} {'contact':>8} {'J p25':>8} {'J p50':>8} {'J p75':>8}"
    print(head)
    print("-" * len(head))
    for name, rs in results.items():
        J = np.array([r.cost.J for r in rs])
        succ = sum(r.cost.success for r in rs)
        cont = sum(r.contact for r in rs)
        q = np.percentile(J, [25, 50, 75])
        print(f"{name:<38} {succ:>4}/{len(rs):<3} {cont:>8} {q[0]:>8.3f} {q[1]:>8.3f} {q[2]:>8.3f}")
    if profiler:
        _print_profile(profiler)


def _print_profile(profiler: cProfile.Profile) -> None:
    buf = io.StringIO()
    pstats.Stats(profiler, stream=buf).sort_stats("tottime").print_stats(12)
    print(buf.getvalue())


def replay(data: Path, n: int, every: int, overrides: list[str], profile: bool = False) -> None:
    from cfplan.config import config_to_yaml
    from cfplan.storage.labels import LabelsFile

    ends: dict[str, list[tuple[float, float]]] = {}
    total_j = 0.0
    with (
        ScenesFile(data / "train_scenes.h5") as sf,
        LabelsFile(data / "train_labels.h5") as lf,
        SimWorld() as world,
        tempfile.TemporaryDirectory() as tmp,
    ):
        # The settings the search ran with (e.g. its stall stop), changed by --set.
        stored = Path(tmp) / "labels_config.yaml"
        stored.write_text(config_to_yaml(lf.config))
        cfg = load_config(stored, overrides)
        first = sf.read(lf.indices[0])  # warm-up: numba compile / cache load, not timed
        world.set_obstacles(first.primitives)
        gains = lf.read(lf.indices[0]).history_gains[0]
        run_rollout(world, first.primitives, first.voxels, first.start_q, first.goal, gains, cfg)
        profiler = cProfile.Profile() if profile else None
        for k in lf.indices[:n]:
            rec, lab = sf.read(k), lf.read(k)
            world.set_obstacles(rec.primitives)
            for gains in lab.history_gains[::every]:
                if profiler:
                    profiler.enable()
                r = run_rollout(
                    world, rec.primitives, rec.voxels, rec.start_q, rec.goal, gains, cfg
                )
                if profiler:
                    profiler.disable()
                end = (
                    "goal reached"
                    if r.reached
                    else "contact"
                    if r.contact
                    else "stalled"
                    if r.stalled
                    else "time limit"
                )
                ends.setdefault(end, []).append((r.wall_time, float(r.t[-1])))
                total_j += r.cost.J
    total = sum(w for rows in ends.values() for w, _ in rows)
    count = sum(len(rows) for rows in ends.values())
    changed = f", with {' '.join(overrides)}" if overrides else ""
    print(f"labelling rollouts replayed: {count} ({n} scenes of {data}, every {every}th{changed})")
    print(f"rollout wall time {total:.2f} s in all; sum of J {total_j:.6f}")
    print(
        f"{'end':<14} {'rollouts':>9} {'sim t p50 [s]':>14} {'wall p50 [s]':>13} {'wall share':>11}"
    )
    for end, rows in sorted(ends.items()):
        walls, sims = np.array(rows).T
        print(
            f"{end:<14} {len(rows):>9} {np.median(sims):>14.2f} {np.median(walls):>13.3f} "
            f"{walls.sum() / total:>11.0%}"
        )
    if profiler:
        _print_profile(profiler)


if __name__ == "__main__":
    t0 = time.perf_counter()
    main()
    print(f"(whole benchmark {time.perf_counter() - t0:.0f} s)")
