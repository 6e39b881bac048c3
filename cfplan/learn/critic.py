"""The critic target: a network that scores (scene points, task, gains) with the probability
that the rollout succeeds and its cost J. It learns from every evaluation of every labelled
scene's search (56 per scene, failures too) instead of one label per scene, and plans by
scoring a pool of gain vectors (the successful training labels, the default gains) and
taking the best: a choice among vectors that worked somewhere, never an extrapolation."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from cfplan.config import Config, NetworkConfig
from cfplan.errors import CfplanError
from cfplan.learn.checkpoint import GainPredictor, one_thread, read_checkpoint, save_checkpoint
from cfplan.learn.dataset import augment, split
from cfplan.learn.pointnet import PointNet2Regressor
from cfplan.learn.predictor import CriticChoice, centred
from cfplan.learn.report import TrainReport
from cfplan.learn.targets import GainNormaliser, gain_bank
from cfplan.planner.gains import N_GAINS, default_gains
from cfplan.storage.labels import LabelsFile
from cfplan.storage.outcomes import OutcomesFile
from cfplan.storage.scenes import ScenesFile

CRITIC = "critic"  # the checkpoint's model_type
EVALS_PER_STEP = 16  # evaluations of each scene in one training batch
MAX_POOL = 512  # gain vectors scored at plan time


@dataclass(frozen=True)
class Evaluations:
    """Every evaluation of the labelled scenes: indices (S,), points (S, P, 3), task (S, 6),
    gains (S, E, 36), success (S, E), cost (S, E), label (S, 36) each scene's best gains,
    label_success (S,)."""

    indices: np.ndarray
    points: np.ndarray
    task: np.ndarray
    gains: np.ndarray
    success: np.ndarray
    cost: np.ndarray
    label: np.ndarray
    label_success: np.ndarray

    def __len__(self) -> int:
        return len(self.indices)

    def subset(self, rows: np.ndarray) -> Evaluations:
        return Evaluations(*(getattr(self, f)[rows] for f in self.__dataclass_fields__))


def scene_inputs(recs: list) -> tuple[np.ndarray, np.ndarray]:
    """The network's inputs of scene records: points (S, P, 3) and tasks (S, 6) = start
    end effector, goal (float32)."""
    points = np.stack([rec.points for rec in recs]).astype(np.float32)
    tasks = np.stack([np.concatenate([rec.start_ee, rec.goal]) for rec in recs])
    return points, tasks.astype(np.float32)


def load_evaluations(scenes: str | Path, labels: str | Path) -> Evaluations:
    """The search histories of every labelled scene (the first E evaluations of each, E the
    shortest history), with the scenes' points and tasks."""
    with ScenesFile(scenes) as sf, LabelsFile(labels) as lf:
        lf.check_scenes(sf.fingerprint, scenes)
        recs = [(lf.read(k), sf.read(k)) for k in lf.indices]
    if not recs:
        raise CfplanError(f"{labels} holds no labels to train on")
    e = min(len(lab.history_cost) for lab, _ in recs)
    return Evaluations(
        np.array([lab.index for lab, _ in recs]),
        *scene_inputs([rec for _, rec in recs]),
        np.stack([lab.history_gains[:e] for lab, _ in recs]),
        np.stack([lab.history_success[:e] for lab, _ in recs]).astype(bool),
        np.stack([lab.history_cost[:e] for lab, _ in recs]),
        np.stack([lab.gains for lab, _ in recs]),
        np.array([lab.success for lab, _ in recs]),
    )


class CriticNet(nn.Module):
    """PointNet++ scene encoder once per scene, then a head per gain vector:
    (B, P, 3), (B, 6), (B, E, 36) normalised log-gains -> (B, E, 2): success logit and
    standardised log J."""

    def __init__(self, cfg: NetworkConfig):
        super().__init__()
        self.net = PointNet2Regressor(cfg, task_dim=6 + N_GAINS, out_dim=2)

    def forward(self, points: torch.Tensor, task: torch.Tensor, gains: torch.Tensor):
        feats = self.net.encode(points)
        b, e = gains.shape[:2]
        x = torch.cat([feats[:, None].expand(b, e, -1), task[:, None].expand(b, e, -1), gains], -1)
        return self.net.head(x.reshape(b * e, -1)).reshape(b, e, 2)


@dataclass
class CostScale:
    """mean and std of log J over the training evaluations that succeeded."""

    mean: float
    std: float

    @staticmethod
    def fit(cost: np.ndarray, success: np.ndarray) -> CostScale:
        logs = np.log(np.maximum(cost[success], 1e-6))
        if not len(logs):
            return CostScale(0.0, 1.0)
        return CostScale(float(logs.mean()), float(max(logs.std(), 1e-6)))

    def encode(self, cost: np.ndarray) -> np.ndarray:
        return (np.log(np.maximum(cost, 1e-6)) - self.mean) / self.std


def critic_loss(out, success, cost_z) -> torch.Tensor:
    """Success cross-entropy on every evaluation + the log-cost error on the successes."""
    bce = nn.functional.binary_cross_entropy_with_logits(out[..., 0], success)
    ok = success > 0.5
    mse = ((out[..., 1] - cost_z) ** 2)[ok].mean() if ok.any() else out.sum() * 0.0
    return bce + mse


def load_outcomes(scenes: str | Path, outcomes: str | Path) -> tuple[Evaluations, np.ndarray]:
    """The choice target's data: every scene's outcomes of one bank (label-bank), as
    evaluations of the same V vectors everywhere (gains (S, V, 36)); each scene's label is
    its cheapest successful bank vector (the first vector where none succeeded). Returns
    (evaluations, bank (V, 36))."""
    with ScenesFile(scenes) as sf, OutcomesFile(outcomes) as of:
        of.check_scenes(sf.fingerprint, scenes)
        got = of.read_all()
        recs = [sf.read(int(k)) for k in got.indices]
    if not recs:
        raise CfplanError(f"{outcomes} holds no scenes to train on")
    s, v = got.success.shape
    best = np.argmin(np.where(got.success, got.cost, np.inf), axis=1)
    data = Evaluations(
        got.indices,
        *scene_inputs(recs),
        np.broadcast_to(got.bank, (s, v, N_GAINS)).copy(),
        got.success,
        got.cost,
        got.bank[np.where(got.success.any(axis=1), best, 0)],
        got.success.any(axis=1),
    )
    return data, got.bank


def train_critic(
    scenes: str | Path, labels: str | Path, out: Path, cfg: Config, dev, progress: bool
):
    """Train the critic; writes the best checkpoint (model_type critic) with its pool of
    candidate gains. The critic target learns from the labels' search histories and
    chooses among the successful training labels; the choice target learns from a bank's
    outcomes (labels is then an outcomes file) and chooses among that bank, which is also
    the checkpoint's bank. Deterministic in the config's seed; a rerun starts again."""
    if cfg.train.target == "choice":
        data, bank = load_outcomes(scenes, labels)
    else:
        data, bank = load_evaluations(scenes, labels), None
    return fit_critic(data, bank, Path(labels).name, out, cfg, dev, progress)


def fit_critic(
    data: Evaluations,
    bank: np.ndarray | None,
    source: str,
    out: Path,
    cfg: Config,
    dev,
    progress: bool,
):
    """train_critic on loaded evaluations; bank: the vectors to choose among (None: the
    successful training labels); source names where the evaluations came from."""
    tc = cfg.train
    if len(data) < 2:
        raise CfplanError(f"need at least 2 labelled scenes to train, found {len(data)}")
    train_rows, val_rows = split(len(data), tc.val_fraction, tc.seed)
    train_set, val_set = data.subset(train_rows), data.subset(val_rows)
    normaliser = GainNormaliser.fit(train_set.gains.reshape(-1, N_GAINS))
    scale = CostScale.fit(train_set.cost, train_set.success)
    pool = candidate_pool(train_set, cfg) if bank is None else bank
    torch.manual_seed(tc.seed)
    model = CriticNet(tc.network).to(dev)
    opt = torch.optim.Adam(model.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(tc.epochs, 1))
    centre = np.asarray(tc.centre, np.float32)
    report = TrainReport(0, -1, math.inf)
    stale, t0 = 0, time.perf_counter()
    extra = {"model_type": CRITIC, "cost_scale": [scale.mean, scale.std], "pool": pool.tolist()}
    if bank is not None:
        extra["bank_kind"] = (
            f"the {len(bank)} vectors whose outcomes it learned ({source}): the "
            "network chooses among them; bank + verify tries them in their stored order"
        )
    for epoch in tqdm(range(tc.epochs), desc="critic", unit="epoch", disable=not progress):
        rng = np.random.default_rng(np.random.SeedSequence(tc.seed, spawn_key=(epoch,)))
        losses = _critic_epoch(model, opt, train_set, (normaliser, scale), tc, rng, dev)
        sched.step()
        val = _val_loss(model, val_set, normaliser, scale, centre, dev)
        report.train_loss.append(float(np.mean(losses)) if losses else math.nan)
        report.val_loss.append(val)
        report.epochs_run = epoch + 1
        if val < report.best_val - 1e-9:
            report.best_val, report.best_epoch, stale = val, epoch, 0
            save_checkpoint(out, model, normaliser, cfg, epoch=epoch, best_val=val, **extra)
        else:
            stale += 1
        if stale >= tc.patience:
            break
    report.seconds_per_epoch = (time.perf_counter() - t0) / max(report.epochs_run, 1)
    best = CriticPredictor(read_checkpoint(out))
    # A bank's columns are the same vectors everywhere: its best one on the training scenes
    # is the fixed vector the choice must beat.
    fixed = None if bank is None else int(np.argmax(train_set.success.mean(axis=0)))
    report.metrics = pick_metrics(best, val_set, fixed)
    save_checkpoint(
        out,
        best.model,
        normaliser,
        cfg,
        epoch=report.best_epoch,
        best_val=report.best_val,
        metrics=report.metrics,
        train_rows=train_set.indices.tolist(),
        val_rows=val_set.indices.tolist(),
        bank=(
            gain_bank(train_set.label[train_set.label_success], normaliser)
            if bank is None
            else bank
        ).tolist(),
        **extra,
    )
    return report


def _critic_epoch(model, opt, train_set, scales, tc, rng: np.random.Generator, dev) -> list:
    """One epoch over train_set in batches of tc.batch scenes (augmented, a few evaluations
    of each drawn by rng); scales: the gain normaliser and the cost scale. The losses."""
    normaliser, scale = scales
    centre = np.asarray(tc.centre, np.float32)
    model.train()
    losses = []
    order = rng.permutation(len(train_set))
    for start in range(0, len(order), tc.batch):
        rows = order[start : start + tc.batch]
        if len(rows) < 2:
            continue
        cols = _columns(rng, train_set.gains.shape[1], len(rows))
        pts, task = augment(
            train_set.points[rows], train_set.task[rows], rng, tc.rotate_z, tc.jitter
        )
        pts, task = centred(pts, task, centre)
        pick = (rows[:, None], cols)
        gains = normaliser.encode(train_set.gains[pick].reshape(-1, N_GAINS))
        loss = critic_loss(
            model(
                torch.from_numpy(pts).to(dev),
                torch.from_numpy(task).to(dev),
                _tensor(gains, dev).reshape(*cols.shape, N_GAINS),
            ),
            _tensor(train_set.success[pick], dev),
            _tensor(scale.encode(train_set.cost[pick]), dev),
        )
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    return losses


def _columns(rng: np.random.Generator, evaluations: int, rows: int) -> np.ndarray:
    """Which evaluations of each scene a batch trains on (rows, n): EVALS_PER_STEP drawn at
    random from a search history, or every one when there are no more (a bank's outcomes)."""
    if evaluations <= EVALS_PER_STEP:
        return np.tile(np.arange(evaluations), (rows, 1))
    return np.stack([rng.choice(evaluations, EVALS_PER_STEP) for _ in range(rows)])


def candidate_pool(data: Evaluations, cfg: Config) -> np.ndarray:
    """The gain vectors scored at plan time (N, 36): the default gains, then the successful
    training labels (at most MAX_POOL in all, the first scenes' first)."""
    labels = data.label[data.label_success][: MAX_POOL - 1]
    return np.concatenate([default_gains(cfg.planner)[None], labels])


def pick_metrics(critic: CriticPredictor, data: Evaluations, fixed: int | None = None) -> dict:
    """On held-out scenes, the critic choosing among each scene's own evaluated gains: how
    often its pick succeeded, against evaluation 0 (the default gains), a random pick, the
    best of the search (any success) and, given `fixed`, always evaluation `fixed` (a bank's
    vector that succeeded most often on the training scenes)."""
    picks = [
        int(np.argmax(critic.scores(data.points[i], data.task[i], data.gains[i])))
        for i in range(len(data))
    ]
    rows = np.arange(len(data))
    return {
        "n_val": len(data),
        "pick_success": float(data.success[rows, picks].mean()),
        "default_success": float(data.success[:, 0].mean()),
        "random_success": float(data.success.mean()),
        "best_success": float(data.success.any(axis=1).mean()),
        **({} if fixed is None else {"fixed_success": float(data.success[:, fixed].mean())}),
    }


def _val_loss(model, data: Evaluations, normaliser, scale, centre, dev) -> float:
    model.eval()
    with torch.no_grad():
        pts, task = centred(data.points, data.task, centre)
        z = normaliser.encode(data.gains.reshape(-1, N_GAINS)).reshape(data.gains.shape)
        out = model(_tensor(pts, dev), _tensor(task, dev), _tensor(z, dev))
        loss = critic_loss(out, _tensor(data.success, dev), _tensor(scale.encode(data.cost), dev))
    return float(loss.item())


def _tensor(a: np.ndarray, dev) -> torch.Tensor:
    return torch.from_numpy(np.asarray(a, np.float32)).to(dev)


class CriticPredictor(CriticChoice, GainPredictor):
    """A trained critic as a gains source (the choice is learn.predictor.CriticChoice's; the
    loading, the bank and the mean label, the centre of the evaluations' log-gains, are
    GainPredictor's)."""

    def __init__(self, state: dict, device: str = "cpu"):
        super().__init__(state, device)
        self.scale = CostScale(*state["cost_scale"])
        self.pool = np.asarray(state["pool"], float).reshape(-1, N_GAINS)

    @staticmethod
    def network(cfg: Config) -> nn.Module:
        return CriticNet(cfg.train.network)

    def critic_outputs(self, points: np.ndarray, task: np.ndarray, z: np.ndarray) -> np.ndarray:
        with torch.no_grad(), one_thread():
            dev = self.device
            out = self.model(_tensor(points, dev), _tensor(task, dev), _tensor(z, dev))
        return out[0].cpu().numpy()
