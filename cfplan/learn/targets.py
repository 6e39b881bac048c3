"""Target normalisation: log of the (positive) gains, standardised with training statistics.
The inverse lives with the model, so inference returns real gains."""

from __future__ import annotations

import numpy as np

LOG_FLOOR = 1e-6  # a gain of exactly 0 (possible in hand-made files) maps to log(1e-6)


class GainNormaliser:
    """mean, std (36,) of log-gains over the training labels."""

    def __init__(self, mean: np.ndarray, std: np.ndarray):
        self.mean = np.asarray(mean, float)
        self.std = np.maximum(np.asarray(std, float), 1e-6)

    @staticmethod
    def fit(gains: np.ndarray) -> GainNormaliser:
        logs = np.log(np.maximum(gains, LOG_FLOOR))
        return GainNormaliser(logs.mean(axis=0), logs.std(axis=0))

    def encode(self, gains: np.ndarray) -> np.ndarray:
        """(S, 36) gains -> (S, 36) standardised log-gains."""
        return (np.log(np.maximum(gains, LOG_FLOOR)) - self.mean) / self.std

    def decode(self, z: np.ndarray) -> np.ndarray:
        """(S, 36) network outputs -> (S, 36) gains."""
        return np.exp(np.asarray(z) * self.std + self.mean)

    def state(self) -> dict:
        return {"mean": self.mean.tolist(), "std": self.std.tolist()}

    @staticmethod
    def from_state(state: dict) -> GainNormaliser:
        return GainNormaliser(np.array(state["mean"]), np.array(state["std"]))
