"""Target normalisation: log of the (positive) gains, standardised with training statistics.
The inverse lives with the model, so inference returns real gains."""

from __future__ import annotations

import numpy as np

from cfplan.planner import gains as G  # noqa: N812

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


def gain_bank(gains: np.ndarray, normaliser: GainNormaliser, size: int = 16) -> np.ndarray:
    """Up to `size` representative training labels (size, 36), most typical first: greedily
    the label with the most other labels within the median pairwise distance (normalised
    log space), then its neighbours are set aside. Candidates to verify at plan time beside
    the network's prediction; deterministic in the labels."""
    z = normaliser.encode(np.asarray(gains, float))
    if len(z) == 0:
        return np.zeros((0, z.shape[1] if z.ndim == 2 else 36))
    d = np.linalg.norm(z[:, None] - z[None], axis=-1)
    radius = np.median(d[np.triu_indices(len(z), 1)]) if len(z) > 1 else 0.0
    near = d <= radius
    free = np.ones(len(z), bool)
    chosen: list[int] = []
    while free.any() and len(chosen) < size:
        support = (near & free[None]).sum(axis=1) * free  # only free labels count, and lead
        best = int(np.argmax(support))
        chosen.append(best)
        free &= ~near[best]
        free[best] = False
    return np.asarray(gains, float)[chosen]


def leader_weights(shares: np.ndarray) -> np.ndarray:
    """Loss weights (S, 36) from leader shares (S, 7): each agent's five gains weigh what
    share of the rollout it led (gains of an agent that never led changed nothing the arm
    did, so any value fits them); r_d, shared by all agents, weighs 1."""
    shares = np.asarray(shares, float)
    w = np.ones((len(shares), G.N_GAINS))
    for name in G.GROUPS:
        w[:, G.group_slice(name)] = shares
    return w
