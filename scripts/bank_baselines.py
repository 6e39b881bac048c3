"""Fixed baselines from a bank's outcomes on training scenes (`cfplan label-bank`): the one
bank vector that succeeded on the most training scenes (OUT/best_bank.yaml, for evaluate's
--fixed) and, per family, the bank vector that succeeded on the most of that family's
training scenes (OUT/family/F.yaml, for --fixed-family). Ties: the lower median J over the
scenes it succeeded on, then the lower index. What a learned choice among the bank must beat.

    python scripts/bank_baselines.py --scenes data/mixed2cm/train_scenes.h5
        --outcomes data/mixed2cm/train_bank.h5 --out runs/bank_baselines
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from cfplan.storage.gains import save_gains_yaml
from cfplan.storage.outcomes import OutcomesFile
from cfplan.storage.scenes import ScenesFile


def best_vector(success: np.ndarray, cost: np.ndarray) -> int:
    """The column of success (S, V) with the most successes; ties: lower median J, index."""
    wins = success.sum(axis=0)
    tied = np.flatnonzero(wins == wins.max())
    medians = [np.median(cost[success[:, v], v]) if wins[v] else np.inf for v in tied]
    return int(tied[int(np.argmin(medians))])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--scenes", type=Path, required=True)
    parser.add_argument("--outcomes", type=Path, required=True)
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    with ScenesFile(args.scenes) as sf, OutcomesFile(args.outcomes) as of:
        of.check_scenes(sf.fingerprint, args.scenes)
        got = of.read_all()
        family = np.array([sf.read(int(k)).family for k in got.indices])
    (args.out / "family").mkdir(parents=True, exist_ok=True)
    rate = got.success.mean(axis=0)
    print(
        f"{len(got.indices)} scenes; success per bank vector " + " ".join(f"{r:.0%}" for r in rate)
    )
    v = best_vector(got.success, got.cost)
    save_gains_yaml(
        args.out / "best_bank.yaml",
        got.bank[v],
        note=f"bank vector {v}: succeeded on {rate[v]:.1%} of {len(family)} training scenes",
    )
    print(f"best overall: vector {v} ({rate[v]:.0%})")
    for name in sorted(set(family)):
        rows = family == name
        v = best_vector(got.success[rows], got.cost[rows])
        share = got.success[rows, v].mean()
        save_gains_yaml(
            args.out / "family" / f"{name}.yaml",
            got.bank[v],
            note=f"bank vector {v}: succeeded on {share:.1%} of {rows.sum()} {name} scenes",
        )
        default = got.success[rows, 0].mean()
        print(f"{name}: vector {v} ({share:.0%} of {rows.sum()}; default {default:.0%})")


if __name__ == "__main__":
    sys.exit(main())
