"""`cfplan bank-fixed`: fixed baselines from a bank's outcomes on training scenes
(`cfplan label-bank`): the bank vector that succeeded on the most scenes (OUT/best_bank.yaml,
for evaluate's --fixed) and, per family, the one that succeeded on the most of that family's
scenes (OUT/family/F.yaml, for --fixed-family). Ties: the lower median J over the scenes it
succeeded on, then the lower index. What a learned choice among the bank must beat."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfplan.errors import CfplanError
from cfplan.storage.gains import save_gains_yaml
from cfplan.storage.guard import FOLDER, check_output
from cfplan.storage.outcomes import OutcomesFile
from cfplan.storage.run_outputs import prepare_out
from cfplan.storage.scenes import ScenesFile


@dataclass(frozen=True)
class BankChoice:
    """The chosen bank index and its success share, overall and per family."""

    overall: tuple[int, float]
    per_family: dict[str, tuple[int, float]]
    n_scenes: int


def best_vector(success: np.ndarray, cost: np.ndarray) -> int:
    """The column of success (S, V) with the most successes; ties: lower median J, index."""
    wins = success.sum(axis=0)
    tied = np.flatnonzero(wins == wins.max())
    medians = [np.median(cost[success[:, v], v]) if wins[v] else np.inf for v in tied]
    return int(tied[int(np.argmin(medians))])


def run(scenes: Path, outcomes: Path, out: Path) -> BankChoice:
    check_output(out, FOLDER, {"--scenes": scenes, "--outcomes": outcomes})
    with ScenesFile(scenes) as sf, OutcomesFile(outcomes) as of:
        of.check_scenes(sf.fingerprint, scenes)
        got = of.read_all()
        family = np.array([sf.read(int(k)).family for k in got.indices])
    if len(got.indices) == 0:
        raise CfplanError(f"{outcomes} holds no outcomes yet; run label-bank first")
    out = prepare_out(out)
    (out / "family").mkdir(exist_ok=True)
    v = best_vector(got.success, got.cost)
    share = float(got.success[:, v].mean())
    note = f"bank vector {v}: succeeded on {share:.1%} of {len(family)} training scenes"
    save_gains_yaml(out / "best_bank.yaml", got.bank[v], note=note)
    per_family = {}
    for name in sorted(set(family.tolist())):
        rows = family == name
        k = best_vector(got.success[rows], got.cost[rows])
        per_family[name] = (k, float(got.success[rows, k].mean()))
        note = f"bank vector {k}: succeeded on {per_family[name][1]:.1%} of {rows.sum()} {name}"
        save_gains_yaml(out / "family" / f"{name}.yaml", got.bank[k], note=note + " scenes")
    return BankChoice((v, share), per_family, len(family))
