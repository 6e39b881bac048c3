"""Training the gain predictor: Adam + cosine schedule, early stopping, best and last
checkpoints, resume, and the validation error next to the obvious baselines."""

from __future__ import annotations

import math
import os
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from cfplan.config import Config, replace_section
from cfplan.errors import CfplanError
from cfplan.learn.checkpoint import read_checkpoint, save_checkpoint
from cfplan.learn.critic import train_critic
from cfplan.learn.dataset import GainDataset, augment, load_dataset, split
from cfplan.learn.pointnet import PointNet2Regressor
from cfplan.learn.predictor import centred
from cfplan.learn.report import TrainReport
from cfplan.learn.targets import GainNormaliser, gain_bank
from cfplan.planner import gains as G  # noqa: N812
from cfplan.planner.gains import default_gains
from cfplan.storage.version import stored_config


def last_path(out: Path) -> Path:
    return out.with_name(out.stem + ".last" + out.suffix)


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise CfplanError("--device cuda was asked for, but CUDA is not available here")
    if name not in ("cpu",) and not name.startswith("cuda"):
        raise CfplanError(f"--device must be cpu, cuda or auto, got '{name}'")
    return torch.device(name)


def train_model(
    scenes: str | Path,
    labels: str | Path,
    out: str | Path,
    cfg: Config,
    device: str = "auto",
    progress: bool = False,
    shares: dict[int, np.ndarray] | None = None,
) -> TrainReport:
    """shares: the leader shares the `leader` target needs (label.leaders)."""
    tc = cfg.train
    dev = resolve_device(device)
    out = Path(out)
    if not out.parent.is_dir():
        raise CfplanError(f"cannot write {out}: folder {out.parent} does not exist")
    for existing in (out, last_path(out)):
        if existing.exists():
            _check_same_settings(existing, cfg)
    if tc.target in ("critic", "choice"):
        return train_critic(scenes, labels, out, cfg, dev, progress)
    data = load_dataset(scenes, labels, tc.successful_only, tc.target, tc.robust_k, shares)
    if len(data) < 2:
        raise CfplanError(f"need at least 2 labelled scenes to train, found {len(data)}")
    dev = rank_device(dev, os.environ)
    owns_group = _join_process_group(dev)
    try:
        report = _fit(data, Path(out), cfg, dev, progress)
        if owns_group:  # no rank returns before rank 0 has written the checkpoint
            torch.distributed.barrier()
        return report
    finally:
        # Leaving the group before exit: a gloo rank that exits inside it can abort in
        # interpreter shutdown (SIGABRT), failing a run whose work is done.
        if owns_group:
            torch.distributed.destroy_process_group()


def _fit(
    data: GainDataset, out: Path, cfg: Config, dev: torch.device, progress: bool
) -> TrainReport:
    tc = cfg.train
    rank, world = _rank_and_world()
    train_rows, val_rows = split(len(data), tc.val_fraction, tc.seed)
    train_set, val_set = data.subset(train_rows), data.subset(val_rows)
    normaliser = GainNormaliser.fit(train_set.gains)
    torch.manual_seed(tc.seed)
    model = PointNet2Regressor(tc.network).to(dev)
    opt = torch.optim.Adam(model.parameters(), lr=tc.lr, weight_decay=tc.weight_decay)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(tc.epochs, 1))
    resume = last_path(out)
    started_fresh = not resume.exists() and not out.exists()
    start_epoch, stale, report = _resumed(resume, model, opt, sched)
    net = model
    if world > 1:
        ids = [dev.index] if dev.type == "cuda" else None
        net = nn.parallel.DistributedDataParallel(model, device_ids=ids)
    centre = np.asarray(tc.centre, np.float32)
    targets = normaliser.encode(train_set.gains).astype(np.float32)
    val_targets = normaliser.encode(val_set.gains).astype(np.float32)
    t_start = time.perf_counter()
    epochs_now = 0
    if stale >= tc.patience:  # the run had stopped early: resuming adds no epoch
        start_epoch = tc.epochs
    bar = tqdm(
        range(start_epoch, tc.epochs),
        desc="training",
        unit="epoch",
        disable=not progress or rank != 0,
        initial=start_epoch,
        total=tc.epochs,
    )
    for epoch in bar:
        train_loss = _train_epoch(net, opt, train_set, targets, centre, tc, epoch, rank, world, dev)
        sched.step()
        val_loss = _mse(model, val_set, val_targets, centre, dev)
        if world > 1:  # every rank must take rank 0's early-stopping decision
            shared = torch.tensor([val_loss], device=dev)
            torch.distributed.broadcast(shared, 0)
            val_loss = float(shared.item())
        if not (math.isfinite(train_loss) and math.isfinite(val_loss)):
            _diverged(out, resume, epoch, started_fresh)
        epochs_now += 1
        report.train_loss.append(train_loss)
        report.val_loss.append(val_loss)
        report.epochs_run = epoch + 1
        improved = val_loss < report.best_val - 1e-9
        if improved:
            report.best_val, report.best_epoch, stale = val_loss, epoch, 0
        else:
            stale += 1
        if rank == 0:
            if improved:
                save_checkpoint(out, model, normaliser, cfg, epoch=epoch, best_val=val_loss)
            _save_last(resume, model, normaliser, cfg, epoch, stale, report, opt, sched)
        bar.set_postfix(train=f"{train_loss:.3f}", val=f"{val_loss:.3f}")
        if stale >= tc.patience:
            break
    bar.close()
    report.seconds_per_epoch = (time.perf_counter() - t_start) / max(epochs_now, 1)
    report.is_main = rank == 0
    if rank == 0:
        report.metrics = _finish_best(out, model, normaliser, train_set, val_set, cfg, dev)
    return report


def _resumed(resume: Path, model, opt, sched) -> tuple[int, int, TrainReport]:
    """(first epoch to run, epochs without improvement, the report so far): from the last
    checkpoint when there is one (weights, optimiser, schedule and torch's generator
    restored), else from the start."""
    if not resume.exists():
        return 0, 0, TrainReport(0, -1, math.inf)
    state = read_checkpoint(resume)
    torch.set_rng_state(state["torch_rng"])
    model.load_state_dict(state["model"])
    opt.load_state_dict(state["optimizer"])
    sched.load_state_dict(state["scheduler"])
    report = TrainReport(
        state["epoch"] + 1,
        state["best_epoch"],
        state["best_val"],
        state["train_loss"],
        state["val_loss"],
    )
    return state["epoch"] + 1, state["stale"], report


def _save_last(resume: Path, model, normaliser, cfg: Config, epoch, stale, report, opt, sched):
    """The last checkpoint: everything a resumed run needs to equal an uninterrupted one."""
    save_checkpoint(
        resume,
        model,
        normaliser,
        cfg,
        epoch=epoch,
        stale=stale,
        best_epoch=report.best_epoch,
        best_val=report.best_val,
        train_loss=report.train_loss,
        val_loss=report.val_loss,
        optimizer=opt.state_dict(),
        scheduler=sched.state_dict(),
        torch_rng=torch.get_rng_state(),
    )


def _finish_best(out: Path, model, normaliser, train_set, val_set, cfg: Config, dev) -> dict:
    """The best checkpoint again, with its validation metrics, the split and the bank."""
    best = read_checkpoint(out)
    model.load_state_dict(best["model"])
    centre = np.asarray(cfg.train.centre, np.float32)
    metrics = evaluate_split(model, normaliser, val_set, centre, cfg, dev)
    save_checkpoint(
        out,
        model,
        normaliser,
        cfg,
        epoch=best["epoch"],
        best_val=best["best_val"],
        metrics=metrics,
        train_rows=train_set.indices.tolist(),
        val_rows=val_set.indices.tolist(),
        bank=gain_bank(train_set.gains, normaliser).tolist(),
    )
    return metrics


def _diverged(out: Path, resume: Path, epoch: int, started_fresh: bool) -> None:
    """CfplanError for a loss that became NaN or infinite; the checkpoints this run began
    are removed, so that the rerun with other settings (a lower lr) is not refused as a
    resume of this one."""
    if started_fresh:
        resume.unlink(missing_ok=True)
        out.unlink(missing_ok=True)
    raise CfplanError(
        f"training diverged at epoch {epoch + 1} (the loss is not finite); lower train.lr and rerun"
    )


def _check_same_settings(path: Path, cfg: Config) -> None:
    """Refuse to resume or replace a checkpoint made with other settings (more epochs, or
    another patience, extend the same run)."""
    stored = stored_config(read_checkpoint(path)["config"], path)
    budget = {"epochs": cfg.train.epochs, "patience": cfg.train.patience}
    stored = replace_section(stored, "train", **budget)
    for section in ("train", "planner", "perception"):
        if getattr(stored, section) != getattr(cfg, section):
            raise CfplanError(
                f"{path} was trained with other '{section}' settings; rerun with the settings "
                "it was made with to resume, or choose another --out"
            )


def rank_device(dev: torch.device, env) -> torch.device:
    """The device of this process: under torchrun with CUDA, GPU LOCAL_RANK of the node (NCCL
    refuses two ranks on one GPU, and every rank would otherwise take GPU 0)."""
    if dev.type != "cuda" or int(env.get("WORLD_SIZE", "1")) <= 1:
        return dev
    local = int(env.get("LOCAL_RANK", "0"))
    if local >= torch.cuda.device_count():
        raise CfplanError(
            f"torchrun started rank {local} on a node with {torch.cuda.device_count()} GPU(s); "
            "give --nproc_per_node at most the number of GPUs, or --device cpu"
        )
    torch.cuda.set_device(local)
    return torch.device("cuda", local)


def _join_process_group(dev: torch.device) -> bool:
    """Under torchrun (WORLD_SIZE > 1), joins the process group (DDP); True when this call
    created it, and so must destroy it."""
    if int(os.environ.get("WORLD_SIZE", "1")) <= 1 or torch.distributed.is_initialized():
        return False
    torch.distributed.init_process_group("nccl" if dev.type == "cuda" else "gloo")
    return True


def _rank_and_world() -> tuple[int, int]:
    if not torch.distributed.is_initialized():
        return 0, 1
    return torch.distributed.get_rank(), torch.distributed.get_world_size()


def _train_epoch(net, opt, data: GainDataset, targets, centre, tc, epoch, rank, world, dev):
    net.train()
    rng = np.random.default_rng(np.random.SeedSequence(tc.seed, spawn_key=(epoch,)))
    order = rng.permutation(len(data))[rank::world]  # each rank its own shard
    losses = []
    for start in range(0, len(order), tc.batch):
        rows = order[start : start + tc.batch]
        if len(rows) < 2:  # batch norm needs two samples
            continue
        pts, task = augment(data.points[rows], data.task[rows], rng, tc.rotate_z, tc.jitter)
        pts, task = centred(pts, task, centre)
        pred = net(torch.from_numpy(pts).to(dev), torch.from_numpy(task).to(dev))
        w = torch.from_numpy(data.weights[rows]).to(dev)
        loss = (w * (pred - torch.from_numpy(targets[rows]).to(dev)) ** 2).sum() / w.sum()
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(loss.item())
    return float(np.mean(losses)) if losses else float("nan")


def predict_normalised(model, data: GainDataset, centre, dev, batch: int = 32) -> np.ndarray:
    model.eval()
    out = []
    with torch.no_grad():
        for start in range(0, len(data), batch):
            pts, task = centred(
                data.points[start : start + batch], data.task[start : start + batch], centre
            )
            out.append(
                model(torch.from_numpy(pts).to(dev), torch.from_numpy(task).to(dev)).cpu().numpy()
            )
    return np.concatenate(out) if out else np.zeros((0, 36))


def _mse(model, data: GainDataset, targets, centre, dev) -> float:
    """The loss on `data`: the weighted mean squared error in normalised log space."""
    err = (predict_normalised(model, data, centre, dev) - targets) ** 2
    return float((data.weights * err).sum() / data.weights.sum())


def evaluate_split(
    model, normaliser: GainNormaliser, data: GainDataset, centre, cfg: Config, dev
) -> dict:
    """Normalised MSE and R^2 per gain group on `data` for the model, the mean training label
    (zero in normalised space) and the default gains; r2_acting weighs each gain by the
    data's loss weights (the leader target's: the gains of agents that led), equal to r2
    for the other targets."""
    truth = normaliser.encode(data.gains)
    predictions = {
        "model": predict_normalised(model, data, centre, dev),
        "mean label": np.zeros_like(truth),
        "default gains": np.tile(
            normaliser.encode(default_gains(cfg.planner)[None]), (len(data), 1)
        ),
    }
    groups = {name: G.group_slice(name) for name in G.GROUPS}
    groups["r_d"] = slice(G.R_D, G.R_D + 1)
    groups["all"] = slice(0, G.N_GAINS)
    metrics: dict = {"n_val": len(data)}
    for method, pred in predictions.items():
        rows = {}
        for gname, sl in groups.items():
            err = (pred[:, sl] - truth[:, sl]) ** 2
            dev2 = (truth[:, sl] - truth[:, sl].mean(axis=0)) ** 2
            w = data.weights[:, sl]
            rows[gname] = {
                "mse": float(err.sum() / err.size),
                "r2": _r2(err.sum(), dev2.sum()),
                "r2_acting": _r2((w * err).sum(), (w * dev2).sum()),
            }
        metrics[method] = rows
    return metrics


def _r2(err: float, tot: float) -> float:
    return float(1 - err / tot) if tot > 0 else float("nan")
