"""Portable models: a trained network's weights with batch norm folded into the layer before
it, in one .npz (learn.checkpoint.export_portable writes it), and the PointNet++ forward pass
(learn.pointnet) in numpy with numba for the sampling and grouping: it plans without
importing torch (about 1.5 s of a plan's process) and runs on one thread.

Layers are stored as W (C_in, C_out) float32 and b (C_out,) float32 under
"{block}.{branch}.{layer}.W/b" for the set-abstraction MLPs (block sa1, sa2, sa3) and
"head.{layer}.W/b" for the head; every layer but the head's last is followed by a ReLU.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cfplan.config import Config
from cfplan.core.jit import kernel
from cfplan.errors import StoreError
from cfplan.learn.predictor import CriticChoice, Predictor
from cfplan.learn.targets import GainNormaliser
from cfplan.storage.version import stored_config

PORTABLE_KIND = "cfplan.model.portable"
PORTABLE_SCHEMA = 1


@kernel
def farthest_point_sample(xyz: np.ndarray, n: int) -> np.ndarray:
    """Indices (n,) of a farthest-point sample of xyz (N, 3) float32, starting at the point
    farthest from the centroid: learn.pointnet.farthest_point_sample, in float32 as there."""
    count = xyz.shape[0]
    centroid = np.zeros(3, np.float32)
    for i in range(count):
        for a in range(3):
            centroid[a] += xyz[i, a]
    for a in range(3):
        centroid[a] = np.float32(centroid[a] / np.float32(count))
    dist = np.empty(count, np.float32)
    farthest, best = 0, np.float32(-1.0)
    for i in range(count):
        d = _d2(xyz, i, centroid[0], centroid[1], centroid[2])
        dist[i] = np.inf
        if d > best:
            farthest, best = i, d
    idx = np.empty(n, np.int64)
    for k in range(n):
        idx[k] = farthest
        cx, cy, cz = xyz[farthest, 0], xyz[farthest, 1], xyz[farthest, 2]
        farthest, best = 0, np.float32(-1.0)
        for i in range(count):
            d = _d2(xyz, i, cx, cy, cz)
            if d < dist[i]:
                dist[i] = d
            if dist[i] > best:
                farthest, best = i, dist[i]
    return idx


@kernel(inline="always")
def _d2(xyz, i, cx, cy, cz):
    dx, dy, dz = xyz[i, 0] - cx, xyz[i, 1] - cy, xyz[i, 2] - cz
    return dx * dx + dy * dy + dz * dz


@kernel
def ball_query(xyz: np.ndarray, centres: np.ndarray, radius: float, k: int) -> np.ndarray:
    """Indices (S, k) of the k nearest points of xyz (N, 3) within radius of each centre
    (S, 3); slots without a neighbour repeat the nearest point (learn.pointnet.ball_query:
    the set is the same, the order within it may differ, and the network max-pools it)."""
    count = xyz.shape[0]
    k = min(k, count)
    r2 = radius * radius
    out = np.empty((centres.shape[0], k), np.int64)
    d = np.empty(count, np.float32)
    inside = np.empty(count, np.int64)
    for s in range(centres.shape[0]):
        nearest, m = 0, 0
        for i in range(count):
            d[i] = _d2(xyz, i, centres[s, 0], centres[s, 1], centres[s, 2])
            if d[i] < d[nearest]:
                nearest = i
            if d[i] <= r2:
                inside[m] = i
                m += 1
        if m > k:  # keep the k nearest of those inside
            order = np.argsort(d[inside[:m]], kind="mergesort")[:k]
            chosen = inside[:m][order]
            m = k
        else:
            chosen = inside[:m]
        for j in range(k):
            out[s, j] = chosen[j] if j < m else nearest
    return out


def mlp(x: np.ndarray, layers: list[tuple[np.ndarray, np.ndarray]], last_relu: bool = True):
    """x (..., C_in) float32 through folded layers [(W (C_in, C_out), b (C_out,)), ...],
    each followed by a ReLU (the last one only if last_relu) -> (..., C_out)."""
    lead = x.shape[:-1]
    h = np.ascontiguousarray(x, np.float32).reshape(-1, x.shape[-1])
    for i, (w, b) in enumerate(layers):
        h = dense(h, w, b, last_relu or i < len(layers) - 1)
    return h.reshape(*lead, h.shape[-1])


@kernel(fastmath=True)
def dense(x: np.ndarray, w: np.ndarray, b: np.ndarray, relu: bool) -> np.ndarray:
    """x (M, C_in) @ w (C_in, C_out) + b, ReLU'd if relu, float32 on one thread: numpy's
    matmul would use BLAS threads, which a busy second core slows down (as torch's did)."""
    rows, c_in = x.shape
    c_out = w.shape[1]
    out = np.empty((rows, c_out), np.float32)
    for r in range(rows):
        row = out[r]
        for o in range(c_out):
            row[o] = b[o]
        for i in range(c_in):
            xi = x[r, i]
            wi = w[i]
            for o in range(c_out):
                row[o] += xi * wi[o]
        if relu:
            for o in range(c_out):
                row[o] = max(row[o], np.float32(0.0))
    return out


class PortableNetwork:
    """The PointNet2Regressor forward pass (eval mode) from folded layers: points (P, 3)
    centred float32 -> the global scene feature (C,) (encode), and head inputs (M, C_in)
    -> outputs (M, C_out) (head)."""

    def __init__(self, cfg: Config, arrays: dict[str, np.ndarray]):
        net = cfg.train.network
        self.levels = [
            (net.sa1_points, list(net.sa1_radii), net.sa1_samples),
            (net.sa2_points, list(net.sa2_radii), net.sa2_samples),
        ]
        self.sa = [
            [_layers(arrays, f"sa{level}.{branch}") for branch in range(len(radii))]
            for level, (_, radii, _) in enumerate(self.levels, start=1)
        ]
        self.sa3 = _layers(arrays, "sa3.0")
        self.head_layers = _layers(arrays, "head")

    def encode(self, points: np.ndarray) -> np.ndarray:
        xyz = np.ascontiguousarray(points, np.float32)
        feats = None
        for (npoint, radii, nsample), branches in zip(self.levels, self.sa, strict=True):
            centres = xyz[farthest_point_sample(xyz, npoint)]
            outs = []
            for radius, layers in zip(radii, branches, strict=True):
                idx = ball_query(xyz, centres, np.float32(radius), nsample)  # (S, k)
                local = (xyz[idx] - centres[:, None]) / np.float32(radius)
                if feats is not None:
                    local = np.concatenate([local, feats[idx]], -1)
                outs.append(mlp(local, layers).max(axis=1))  # (S, C)
            xyz, feats = centres, np.concatenate(outs, -1)
        return mlp(np.concatenate([xyz, feats], -1), self.sa3).max(axis=0)

    def head(self, x: np.ndarray) -> np.ndarray:
        return mlp(np.asarray(x, np.float32), self.head_layers, last_relu=False)


def _layers(arrays: dict[str, np.ndarray], prefix: str) -> list[tuple[np.ndarray, np.ndarray]]:
    layers = []
    while f"{prefix}.{len(layers)}.W" in arrays:
        i = len(layers)
        layers.append((arrays[f"{prefix}.{i}.W"], arrays[f"{prefix}.{i}.b"]))
    if not layers:
        raise StoreError(f"the portable model lacks the layers of {prefix}")
    return layers


class PortablePredictor(Predictor):
    """A portable regressor: gains from points and a task, as learn.checkpoint.GainPredictor."""

    def __init__(self, meta: dict, arrays: dict[str, np.ndarray]):
        config = stored_config(meta["config"], "the portable model")
        normaliser = GainNormaliser(arrays["normaliser.mean"], arrays["normaliser.std"])
        super().__init__(config, normaliser, arrays["bank"])
        self.meta = meta
        self.network = PortableNetwork(config, arrays)

    def outputs(self, points: np.ndarray, task: np.ndarray) -> np.ndarray:
        feats = np.stack([self.network.encode(p) for p in points])
        return self.network.head(np.concatenate([feats, task], -1))


class PortableCritic(CriticChoice, PortablePredictor):
    """A portable critic: the choice among its pool, as learn.critic.CriticPredictor."""

    def __init__(self, meta: dict, arrays: dict[str, np.ndarray]):
        super().__init__(meta, arrays)
        self.pool = np.asarray(arrays["pool"], float).reshape(-1, 36)

    def critic_outputs(self, points: np.ndarray, task: np.ndarray, z: np.ndarray) -> np.ndarray:
        feats = self.network.encode(points[0])
        n = z.shape[1]
        rows = np.concatenate([np.tile(feats, (n, 1)), np.tile(task[0], (n, 1)), z[0]], -1)
        return self.network.head(rows)


def read_portable(path: str | Path) -> PortablePredictor:
    """A portable model file -> its predictor; StoreError if it is not one this cfplan reads."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        meta = json.loads(str(arrays.pop("meta")))
    except (OSError, ValueError, KeyError) as exc:
        raise StoreError(
            f"{path} is not a readable portable model ({type(exc).__name__})"
        ) from None
    if meta.get("kind") != PORTABLE_KIND:
        raise StoreError(f"{path} is not a cfplan portable model")
    if meta.get("schema_version") != PORTABLE_SCHEMA:
        raise StoreError(
            f"{path} has portable schema version {meta.get('schema_version')}; this cfplan "
            f"reads version {PORTABLE_SCHEMA}: export the checkpoint again"
        )
    if meta.get("model_type") == "critic":
        return PortableCritic(meta, arrays)
    return PortablePredictor(meta, arrays)
