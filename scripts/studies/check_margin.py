"""Would a clearance margin against the perceived voxels keep verified plans off the true
geometry? Plans each test scene with the default gains against its voxels (sim.verify, as
`plan --depth`) and, for each margin, counts the plans still called safe and, with an
evaluate results file of the same scenes, how their default-gain rollout on the true scene
ended (success, contact).

    python scripts/studies/check_margin.py [--data data/mixed] [--results runs/final/results.h5]
        [--margins 0,0.002,0.004,0.006,0.008,0.01,0.015]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import h5py
import numpy as np

from cfplan.config import load_config
from cfplan.planner.gains import default_gains
from cfplan.sim.verify import verify_candidates
from cfplan.storage.results import method_key
from cfplan.storage.scenes import ScenesFile


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--data", type=Path, default=Path("data/mixed"))
    parser.add_argument("--results", type=Path, default=Path("runs/final/results.h5"))
    parser.add_argument("--margins", default="0,0.002,0.004,0.006,0.008,0.01,0.015")
    args = parser.parse_args()
    cfg = load_config(None, ["scenes.family=mixed"])
    gains = default_gains(cfg.planner)
    rows = []
    with ScenesFile(args.data / "test_scenes.h5") as sf, h5py.File(args.results, "r") as res:
        for k in sf.indices:
            rec = sf.read(k)
            _, tried = verify_candidates([gains], rec.voxels, rec.start_q, rec.goal, cfg)
            true = res[f"scene_{k:06d}"][method_key("default")]
            rows.append(
                (
                    tried[0].safe_success,
                    tried[0].check.clearance_min,
                    true["success"][()],
                    true["contact"][()],
                )
            )
    safe, clear, success, contact = (np.array(c, float) for c in zip(*rows, strict=True))
    print(
        f"default gains, {len(rows)} test scenes: {int(safe.sum())} plans safe against the voxels"
    )
    print(
        f"{'margin [m]':>10} {'safe':>6} {'true success':>13} {'true contact':>13} {'success':>8}"
    )
    for margin in (float(m) for m in args.margins.split(",")):
        kept = (safe == 1) & (clear >= margin)
        print(
            f"{margin:>10.3f} {int(kept.sum()):>6} {success[kept].mean():>13.1%} "
            f"{int(contact[kept].sum()):>13} {(success * kept).sum() / len(rows):>8.1%}"
        )


if __name__ == "__main__":
    sys.exit(main())
