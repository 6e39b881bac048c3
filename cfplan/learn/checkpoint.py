"""Model checkpoints: weights, normalisation, config and schema version in one file; and the
inference API used by evaluate and plan."""

from __future__ import annotations

import contextlib
import json
import pickle
import zipfile
from pathlib import Path

import numpy as np
import torch

from cfplan.config import Config, config_to_yaml
from cfplan.core.validate import has_shape
from cfplan.errors import StoreError
from cfplan.learn.pointnet import PointNet2Regressor
from cfplan.learn.portable import PORTABLE_KIND, PORTABLE_SCHEMA
from cfplan.learn.predictor import Predictor
from cfplan.learn.targets import GainNormaliser
from cfplan.planner.gains import N_GAINS
from cfplan.storage.atomic import atomic_write
from cfplan.storage.version import code_version, stored_config

MODEL_KIND = "cfplan.model"
MODEL_SCHEMA = 1


def save_checkpoint(
    path: str | Path, model: torch.nn.Module, normaliser: GainNormaliser, cfg: Config, **extra
) -> None:
    """Write atomically (temporary file, then rename): a crash never leaves half a file."""
    path = Path(path)
    state = {
        "kind": MODEL_KIND,
        "schema_version": MODEL_SCHEMA,
        "code_version": code_version(),
        "config": config_to_yaml(cfg),
        "model": {k: v.detach().cpu() for k, v in model.state_dict().items()},
        "normaliser": normaliser.state(),
        **extra,
    }
    atomic_write(path, lambda tmp: torch.save(state, tmp))


def read_checkpoint(path: str | Path) -> dict:
    path = Path(path)
    if not path.exists():
        raise StoreError(f"checkpoint not found: {path}")
    if not zipfile.is_zipfile(path):  # torch.save writes a zip archive
        raise StoreError(f"{path} is not a readable cfplan checkpoint (not a torch file)")
    try:
        # weights_only: tensors and plain data only. A pickle that would build any other
        # object (and so could run code on load) is refused before it runs.
        state = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise StoreError(
            f"{path} is not a cfplan checkpoint: it holds objects other than tensors and "
            "plain data (a file that could run code when loaded); it was not loaded"
        ) from None
    except Exception as exc:  # torch raises many types for a foreign or corrupt file
        raise StoreError(
            f"{path} is not a readable cfplan checkpoint ({type(exc).__name__})"
        ) from None
    if not isinstance(state, dict) or state.get("kind") != MODEL_KIND:
        raise StoreError(f"{path} is not a cfplan model checkpoint")
    version = state.get("schema_version")
    if version != MODEL_SCHEMA:
        raise StoreError(
            f"{path} has model schema version {version}; this cfplan reads version "
            f"{MODEL_SCHEMA}: retrain with this version"
        )
    _check_contents(state, path)
    return state


def _check_contents(state: dict, path: Path) -> None:
    """The keys a predictor reads, of the types it reads them as, and finite: a StoreError
    naming the first that is missing or wrong (a hand-edited or foreign dict)."""

    def refuse(what: str) -> None:
        raise StoreError(f"{path} is not a usable cfplan checkpoint: {what}")

    if not isinstance(state.get("config"), str):
        refuse("its 'config' is missing or not text")
    weights = state.get("model")
    if not isinstance(weights, dict) or not weights:
        refuse("its 'model' weights are missing")
    for name, value in weights.items():
        if not isinstance(value, torch.Tensor):
            refuse(f"weight '{name}' is not a tensor")
        if value.is_floating_point() and not bool(torch.isfinite(value).all()):
            refuse(f"weight '{name}' holds NaN or infinite values")
    normaliser = state.get("normaliser")
    if not isinstance(normaliser, dict):
        refuse("its 'normaliser' is missing")
    for key in ("mean", "std"):
        _finite_array(normaliser.get(key), (N_GAINS,), f"normaliser '{key}'", refuse)
    if np.min(normaliser["std"]) <= 0:
        refuse("its normaliser 'std' must be positive")
    if "bank" in state:
        _finite_array(state["bank"], (-1, N_GAINS), "'bank'", refuse)
    if state.get("model_type") == "critic":
        _finite_array(state.get("cost_scale"), (2,), "'cost_scale'", refuse)
        _finite_array(state.get("pool"), (-1, N_GAINS), "'pool'", refuse)


def _finite_array(value, shape: tuple[int, ...], what: str, refuse) -> None:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        refuse(f"{what} is not a numeric array")
    if shape[0] == -1 and a.size == 0:  # an empty bank
        return
    if not has_shape(a, shape):
        refuse(f"{what} has shape {a.shape}, expected {tuple('N' if n < 0 else n for n in shape)}")
    if not np.isfinite(a).all():
        refuse(f"{what} holds NaN or infinite values")


class GainPredictor(Predictor):
    """A trained torch network with its normalisation: real gains from points and a task."""

    def __init__(self, state: dict, device: str = "cpu"):
        config = stored_config(state["config"], "the checkpoint")
        normaliser = GainNormaliser.from_state(state["normaliser"])
        super().__init__(config, normaliser, state.get("bank", []))
        self.model = self.network(self.config)
        try:
            self.model.load_state_dict(state["model"])
        except RuntimeError:  # names or shapes of another network
            raise StoreError(
                "the checkpoint's weights do not fit the network its config describes"
            ) from None
        self.model.to(device).eval()
        self.device = device
        self.state = state

    @staticmethod
    def network(cfg: Config) -> torch.nn.Module:
        """The untrained network of this kind of checkpoint."""
        return PointNet2Regressor(cfg.train.network)

    def outputs(self, points: np.ndarray, task: np.ndarray) -> np.ndarray:
        with torch.no_grad(), one_thread():
            dev = self.device
            z = self.model(torch.from_numpy(points).to(dev), torch.from_numpy(task).to(dev))
        return z.cpu().numpy()


@contextlib.contextmanager
def one_thread():
    """Run torch on one intra-op thread, then restore the count: a plan-time forward pass
    is small, and with a busy second core two threads made it 20x slower (438 ms against
    21.5 ms, scripts/benchmarks/bench_plan.py beside a labelling worker)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def export_portable(predictor: GainPredictor, path: str | Path, source: str = "") -> None:
    """Write the predictor as a portable model (learn.portable: numpy, no torch), atomically:
    each Conv/Linear layer with the batch norm after it folded in, the normaliser, the bank
    (and a critic's pool), the config. source: where the weights came from, for the record."""
    net = getattr(predictor.model, "net", predictor.model)  # the critic wraps the regressor
    arrays: dict[str, np.ndarray] = {}
    for block in ("sa1", "sa2", "sa3"):
        for branch, layers in enumerate(getattr(net, block).mlps):
            _fold(arrays, f"{block}.{branch}", layers)
    _fold(arrays, "head", net.head)
    arrays["normaliser.mean"] = predictor.normaliser.mean
    arrays["normaliser.std"] = predictor.normaliser.std
    arrays["bank"] = predictor.bank
    if hasattr(predictor, "pool"):
        arrays["pool"] = predictor.pool
    meta = {
        "kind": PORTABLE_KIND,
        "schema_version": PORTABLE_SCHEMA,
        "code_version": code_version(),
        "trained_by": predictor.state.get("code_version"),
        "model_type": predictor.state.get("model_type", "regressor"),
        "source": source,
        "config": config_to_yaml(predictor.config),
    }
    arrays["meta"] = np.array(json.dumps(meta))

    def write(tmp: Path) -> None:
        with open(tmp, "wb") as f:  # a file object: savez would append .npz to a name
            np.savez(f, **arrays)

    atomic_write(Path(path), write)


def _fold(arrays: dict[str, np.ndarray], prefix: str, layers: torch.nn.Sequential) -> None:
    """Store each Conv2d (1x1) or Linear of layers as W (C_in, C_out), b (C_out,), with the
    eval-mode BatchNorm that follows it folded in; ReLU and Dropout carry no weights."""
    count = 0
    modules = list(layers)
    for i, module in enumerate(modules):
        if not isinstance(module, torch.nn.Conv2d | torch.nn.Linear):
            continue
        w = module.weight.detach().double().reshape(module.weight.shape[0], -1)
        b = module.bias.detach().double()
        after = modules[i + 1] if i + 1 < len(modules) else None
        if isinstance(after, torch.nn.BatchNorm1d | torch.nn.BatchNorm2d):
            scale = after.weight.detach().double() / torch.sqrt(
                after.running_var.double() + after.eps
            )
            w = w * scale[:, None]
            b = (b - after.running_mean.double()) * scale + after.bias.detach().double()
        arrays[f"{prefix}.{count}.W"] = w.T.contiguous().float().numpy()
        arrays[f"{prefix}.{count}.b"] = b.float().numpy()
        count += 1


