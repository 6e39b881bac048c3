"""The outcomes file schema (`cfplan label-bank`): per scene, what each vector of a fixed
bank of gains did there: success (V,) and cost J (V,), for a bank (V, 36) stored at the
root. The labels of the choice target (learn.critic): dense, with no search noise."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfplan.storage.records import SceneDerivedFile

OUTCOMES_KIND = "cfplan.outcomes"
OUTCOMES_SCHEMA = 1
OUTCOME_SECTIONS = ("robot", "planner", "perception", "rollout", "cost")  # what decides them


@dataclass(frozen=True)
class Outcomes:
    """indices (S,), success (S, V) bool, cost (S, V), bank (V, 36)."""

    indices: np.ndarray
    success: np.ndarray
    cost: np.ndarray
    bank: np.ndarray


class OutcomesFile(SceneDerivedFile):
    """An outcomes file opened for reading."""

    KIND, SCHEMA, MADE = OUTCOMES_KIND, OUTCOMES_SCHEMA, "measured on"

    def __init__(self, path: str | Path):
        super().__init__(path)
        self.bank = np.asarray(self.reader.attrs["bank"], float).reshape(-1, 36)

    def read_all(self) -> Outcomes:
        groups = [self.reader.group(k) for k in self.indices]
        v = len(self.bank)
        return Outcomes(
            np.asarray(self.indices, int),
            np.array([g["success"][()] for g in groups], bool).reshape(-1, v),
            np.array([g["cost"][()] for g in groups], float).reshape(-1, v),
            self.bank,
        )
