"""Training on a tiny real dataset: smoke scenes labelled by a 2-rollout random search."""

from pathlib import Path

import numpy as np
import pytest
import torch

from cfplan.config import load_config
from cfplan.errors import CfplanError, StoreError
from cfplan.label.run import LabelRequest, label_scenes
from cfplan.learn.checkpoint import MODEL_KIND, read_checkpoint
from cfplan.learn.dataset import load_dataset
from cfplan.learn.models import load_model
from cfplan.learn.train import last_path, train_model
from cfplan.stages.gen_scenes import run as generate_scenes
from cfplan.storage.records import LABELS_KIND, LABELS_SCHEMA, RecordWriter
from tests.conftest import SMOKE, run_cli

OVERFIT = [
    "train.rotate_z=false",
    "train.jitter=0.0",
    "train.network.dropout=0.0",
    "train.lr=0.003",
    "train.batch=8",  # one batch: batch norm over 3-4 samples leaves a noise floor
    "train.val_fraction=0.125",
    "train.patience=1000",
    "train.successful_only=false",
]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    root = tmp_path_factory.mktemp("tiny")
    cfg = load_config(SMOKE, ["label.evals=2", "label.batch=2", "label.optimizer=random"])
    scenes, labels = root / "scenes.h5", root / "labels.h5"
    generate_scenes(cfg, 8, 21, scenes)
    label_scenes(LabelRequest(scenes=scenes, out=labels), cfg)
    return scenes, labels


QUICK = ["--batch", "4", "--device", "cpu", "--set", "train.successful_only=false"]


def train_args(tiny, out, *extra: str) -> list[str]:
    """`cfplan train` arguments on the tiny dataset, CPU, smoke config."""
    scenes, labels = tiny
    return [
        "train",
        "--scenes",
        str(scenes),
        "--labels",
        str(labels),
        "--out",
        str(out),
        "--config",
        str(SMOKE),
        *extra,
    ]


@pytest.mark.slow
def test_a_tiny_dataset_is_overfit(tiny, tmp_path):
    scenes, labels = tiny
    cfg = load_config(SMOKE, [*OVERFIT, "train.epochs=40"])
    report = train_model(scenes, labels, tmp_path / "m.pt", cfg, device="cpu")
    assert report.train_loss[-1] < 0.1 * report.train_loss[0], report.train_loss
    assert set(report.metrics) >= {"model", "mean label", "default gains"}


def test_checkpoint_round_trip_and_resume(tiny, tmp_path):
    scenes, labels = tiny
    out = tmp_path / "m.pt"
    first = train_model(
        scenes, labels, out, load_config(SMOKE, [*OVERFIT, "train.epochs=1"]), device="cpu"
    )
    assert first.epochs_run == 1 and last_path(out).exists()
    resumed = train_model(
        scenes, labels, out, load_config(SMOKE, [*OVERFIT, "train.epochs=2"]), device="cpu"
    )
    assert resumed.epochs_run == 2
    assert resumed.train_loss[:1] == first.train_loss  # continued, not restarted
    assert len(resumed.train_loss) == 2
    data = load_dataset(scenes, labels, successful_only=False)
    a, b = load_model(out), load_model(out)
    pa = a.predict(data.points[:3], data.task[:3])
    np.testing.assert_array_equal(pa, b.predict(data.points[:3], data.task[:3]))
    assert pa.shape == (3, 36) and np.all(pa > 0)
    np.testing.assert_allclose(a.predict(data.points[0], data.task[0]), pa[0], rtol=1e-5)


def test_bad_inputs(tiny, tmp_path, smoke_scenes):
    scenes, labels = tiny
    cfg = load_config(SMOKE, ["train.epochs=1"])
    with pytest.raises(StoreError, match="other scenes"):
        train_model(smoke_scenes, labels, tmp_path / "m.pt", cfg, device="cpu")
    failed = tmp_path / "failed.h5"
    from cfplan.storage.scenes import ScenesFile

    with ScenesFile(scenes) as sf:
        header = {"config": "{}", "scenes_fingerprint": sf.fingerprint, "scenes_file": "x"}
    with RecordWriter(failed, LABELS_KIND, LABELS_SCHEMA, header) as w:
        w.write(
            0,
            {
                "gains": np.ones(36),
                "cost": np.float64(1),
                "success": np.bool_(False),
                "history_gains": np.ones((1, 36)),
                "history_cost": np.ones(1),
                "history_success": np.zeros(1, bool),
            },
            {"default_cost": 1.0, "default_success": False, "gp_fallbacks": 0},
        )
    with pytest.raises(CfplanError, match="no successful labels"):
        train_model(scenes, failed, tmp_path / "m.pt", cfg, device="cpu")
    other = tmp_path / "other.pt"
    torch.save({"kind": MODEL_KIND, "schema_version": 99}, other)
    with pytest.raises(StoreError, match="schema version 99"):
        load_model(other)


@pytest.mark.slow
def test_cli_train_reports_baselines(tiny, tmp_path):
    out = tmp_path / "cli.pt"
    proc = run_cli(*train_args(tiny, out, "--epochs", "1", *QUICK))
    assert proc.returncode == 0, proc.stderr
    assert "mean label" in proc.stdout and "default gains" in proc.stdout


@pytest.mark.slow
def test_torchrun_ddp_on_cpu(tiny, tmp_path):
    """The same command under torchrun (2 CPU ranks, gloo): one checkpoint, one report."""
    import subprocess
    import sys
    from pathlib import Path

    out = tmp_path / "ddp.pt"
    torchrun = Path(sys.executable).parent / "torchrun"
    cfplan = Path(sys.executable).parent / "cfplan"
    proc = subprocess.run(
        [
            str(torchrun),
            "--nproc_per_node",
            "2",
            str(cfplan),
            *train_args(tiny, out, "--epochs", "2", *QUICK),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.count("best epoch") == 1  # rank 0 alone reports
    assert load_model(out).predict(np.zeros((2500, 3)), np.zeros(6)).shape == (36,)


def test_each_torchrun_rank_gets_its_own_gpu_and_cpu_ranks_stay_on_cpu():
    from cfplan.learn.train import rank_device

    cpu = torch.device("cpu")
    assert rank_device(cpu, {"WORLD_SIZE": "2", "LOCAL_RANK": "1"}) == cpu
    alone = torch.device("cuda")
    assert rank_device(alone, {}) == alone  # one process: the device as asked
    if torch.cuda.device_count() < 4:  # rank 3 has no GPU of its own
        with pytest.raises(CfplanError, match="--nproc_per_node at most the number of GPUs"):
            rank_device(alone, {"WORLD_SIZE": "4", "LOCAL_RANK": "3"})


@pytest.mark.skipif(torch.cuda.is_available(), reason="asks for CUDA where there is none")
def test_asking_for_cuda_without_it_is_a_user_error(tiny, tmp_path):
    scenes, labels = tiny
    with pytest.raises(CfplanError, match="CUDA is not available"):
        train_model(scenes, labels, tmp_path / "m.pt", load_config(SMOKE), device="cuda")


def test_a_killed_and_resumed_training_equals_an_uninterrupted_one(tiny, tmp_path, monkeypatch):
    """Killed after epoch 2 of 4 (the last checkpoint written, nothing after), then rerun:
    the final weights equal those of an uninterrupted 4-epoch run, bit for bit."""
    from cfplan.learn import train as T  # noqa: N812

    scenes, labels = tiny
    cfg = load_config(SMOKE, [*OVERFIT, "train.epochs=4", "train.patience=10"])
    whole = tmp_path / "whole.pt"
    train_model(scenes, labels, whole, cfg, device="cpu")
    killed = tmp_path / "killed.pt"
    real_save = T.save_checkpoint
    saves = {"n": 0}

    def save_then_die(path, *args, **kwargs):
        real_save(path, *args, **kwargs)
        if Path(path) == last_path(killed):
            saves["n"] += 1
            if saves["n"] == 2:
                raise KeyboardInterrupt  # as if killed right after epoch 2's checkpoint

    monkeypatch.setattr(T, "save_checkpoint", save_then_die)
    with pytest.raises(KeyboardInterrupt):
        train_model(scenes, labels, killed, cfg, device="cpu")
    monkeypatch.undo()
    resumed = train_model(scenes, labels, killed, cfg, device="cpu")
    assert resumed.epochs_run == 4
    a, b = read_checkpoint(whole), read_checkpoint(killed)
    for key in a["model"]:
        assert torch.equal(a["model"][key], b["model"][key]), key
    assert a["best_val"] == b["best_val"]


@pytest.mark.slow
def test_the_leader_target_weighs_each_agent_by_the_share_it_led(tiny, tmp_path):
    """Leader shares come from rolling the labels out again; an agent that never led adds
    nothing to the loss, so training on shares that put all weight on agent 0 fits agent 0's
    gains (and r_d) better than the same run with equal weights does."""
    from cfplan.label.leaders import leader_shares
    from cfplan.learn.dataset import training_indices

    scenes, labels = tiny
    cfg = load_config(SMOKE, [*OVERFIT, "train.epochs=25", "train.target=argmin"])
    kept = training_indices(labels, successful_only=False)
    shares = leader_shares(scenes, labels, kept[:2], cfg)
    for s in shares.values():
        assert s.shape == (7,) and abs(s.sum() - 1) < 1e-9 and np.all(s >= 0)
    only_first = {k: np.eye(7)[0] for k in kept}
    leader_cfg = load_config(SMOKE, [*OVERFIT, "train.epochs=25", "train.target=leader"])
    with pytest.raises(ValueError, match="leader shares"):
        load_dataset(scenes, labels, False, "leader")
    data = load_dataset(scenes, labels, False, "leader", shares=only_first)
    assert data.weights[:, 0].min() == 1 and data.weights[:, 1].max() == 0  # k_p[0], k_p[1]
    assert np.all(data.weights[:, 35] == 1)  # r_d
    weighted = train_model(
        scenes, labels, tmp_path / "w.pt", leader_cfg, device="cpu", shares=only_first
    )
    plain = train_model(scenes, labels, tmp_path / "p.pt", cfg, device="cpu")
    assert weighted.train_loss[-1] < plain.train_loss[-1]
    assert weighted.metrics["model"]["all"]["r2_acting"] != weighted.metrics["model"]["all"]["r2"]
    np.testing.assert_equal(  # NaN when the validation split holds one scene
        plain.metrics["model"]["all"]["r2_acting"], plain.metrics["model"]["all"]["r2"]
    )


def test_a_run_that_stopped_early_resumes_to_the_same_checkpoints(tiny, tmp_path):
    """patience 1 stops the run before its epochs are spent; rerunning the same command
    trains no further epoch: both checkpoints stay as they were."""
    scenes, labels = tiny
    cfg = load_config(SMOKE, [*OVERFIT, "train.epochs=30", "train.patience=1", "train.lr=0.05"])
    out = tmp_path / "m.pt"
    first = train_model(scenes, labels, out, cfg, device="cpu")
    assert first.epochs_run < 30  # it did stop early
    before = read_checkpoint(last_path(out))
    again = train_model(scenes, labels, out, cfg, device="cpu")
    after = read_checkpoint(last_path(out))
    assert again.epochs_run == first.epochs_run
    assert after["epoch"] == before["epoch"]
    for key in before["model"]:
        assert torch.equal(before["model"][key], after["model"][key]), key


def test_a_diverged_run_leaves_nothing_that_blocks_the_rerun(tiny, tmp_path):
    scenes, labels = tiny
    out = tmp_path / "m.pt"
    cfg = load_config(SMOKE, [*OVERFIT, "train.epochs=3", "train.lr=10"])
    with pytest.raises(CfplanError, match="diverged"):
        train_model(scenes, labels, out, cfg, device="cpu")
    assert not out.exists() and not last_path(out).exists()
    train_model(scenes, labels, out, load_config(SMOKE, [*OVERFIT, "train.epochs=1"]), "cpu")
    assert out.exists()
