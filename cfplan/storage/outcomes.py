"""The outcomes file schema (`cfplan label-bank`): per scene, what each vector of a fixed
bank of gains did there: success (V,) and cost J (V,), for a bank (V, 36) stored at the
root. The labels of the choice target (learn.critic): dense, with no search noise."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfplan.config import Config
from cfplan.errors import StoreError
from cfplan.storage.records import RecordReader, stored_config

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


class OutcomesFile:
    """An outcomes file opened for reading."""

    def __init__(self, path: str | Path):
        self.reader = RecordReader(path, OUTCOMES_KIND, OUTCOMES_SCHEMA)
        self.path = self.reader.path
        self.config: Config = stored_config(self.reader.attrs["config"], self.path)
        self.scenes_fingerprint = str(self.reader.attrs["scenes_fingerprint"])
        self.bank = np.asarray(self.reader.attrs["bank"], float).reshape(-1, 36)

    @property
    def indices(self) -> list[int]:
        return self.reader.indices

    def check_scenes(self, fingerprint: str, scenes_path: str | Path) -> None:
        """StoreError unless these outcomes were measured on the scenes with `fingerprint`."""
        if fingerprint != self.scenes_fingerprint:
            raise StoreError(
                f"{self.path} was measured on other scenes than {scenes_path} "
                f"(made from '{self.reader.attrs.get('scenes_file', '?')}')"
            )

    def read_all(self) -> Outcomes:
        groups = [self.reader.group(k) for k in self.indices]
        v = len(self.bank)
        return Outcomes(
            np.asarray(self.indices, int),
            np.array([g["success"][()] for g in groups], bool).reshape(-1, v),
            np.array([g["cost"][()] for g in groups], float).reshape(-1, v),
            self.bank,
        )

    def close(self) -> None:
        self.reader.close()

    def __enter__(self) -> OutcomesFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
