"""The portable export: it predicts what the torch checkpoint predicts, without torch."""

import numpy as np
import pytest
import torch

from cfplan.config import config_to_yaml, load_config
from cfplan.errors import StoreError
from cfplan.learn import pointnet
from cfplan.learn.checkpoint import MODEL_KIND, MODEL_SCHEMA, GainPredictor, export_portable
from cfplan.learn.critic import CriticNet, CriticPredictor
from cfplan.learn.models import load_model
from cfplan.learn.portable import (
    PortableCritic,
    PortablePredictor,
    ball_query,
    farthest_point_sample,
    read_portable,
)
from cfplan.learn.targets import GainNormaliser
from cfplan.planner.gains import default_gains
from cfplan.storage.guard import PORTABLE_MODEL, file_kind
from tests.conftest import run_cli, run_python

SMALL = ["train.network.sa1_points=64", "train.network.sa2_points=16"]


def scene_cloud(seed: int, n: int = 2500) -> np.ndarray:
    """Box faces and a floor around the workspace, like a perceived cell (float32)."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform([0.1, -0.5, 0.0], [0.9, 0.5, 0.8], (n, 3))
    pts[: n // 3, 2] = 0.0  # a table top
    return pts.astype(np.float32)


def randomised(net: torch.nn.Module, seed: int) -> torch.nn.Module:
    """Weights and batch-norm statistics away from their initial values, so that folding
    the statistics into the layers is tested too."""
    gen = torch.Generator().manual_seed(seed)
    with torch.no_grad():
        for module in net.modules():
            if isinstance(module, torch.nn.BatchNorm1d | torch.nn.BatchNorm2d):
                size = module.num_features
                module.running_mean.copy_(0.3 * torch.randn(size, generator=gen))
                module.running_var.copy_(0.5 + torch.rand(size, generator=gen))
                module.weight.copy_(1 + 0.2 * torch.randn(size, generator=gen))
                module.bias.copy_(0.1 * torch.randn(size, generator=gen))
    return net.eval()


def state_of(net: torch.nn.Module, cfg, **extra) -> dict:
    rng = np.random.default_rng(0)
    labels = default_gains(cfg.planner) * np.exp(rng.normal(0, 0.3, (20, 36)))
    return {
        "kind": MODEL_KIND,
        "schema_version": MODEL_SCHEMA,
        "code_version": "test",
        "config": config_to_yaml(cfg),
        "model": net.state_dict(),
        "normaliser": GainNormaliser.fit(labels).state(),
        "bank": labels[:4],
        **extra,
    }


@pytest.fixture(scope="module")
def regressor():
    torch.manual_seed(3)
    cfg = load_config(None, SMALL)
    return GainPredictor(
        state_of(randomised(pointnet.PointNet2Regressor(cfg.train.network), 1), cfg)
    )


def test_the_export_predicts_the_checkpoints_gains(regressor, tmp_path):
    export_portable(regressor, tmp_path / "m.npz")
    portable = load_model(tmp_path / "m.npz")
    assert isinstance(portable, PortablePredictor)
    points = np.stack([scene_cloud(s) for s in range(3)])
    task = np.random.default_rng(1).uniform(0.2, 0.7, (3, 6))
    ours, theirs = portable.predict(points, task), regressor.predict(points, task)
    np.testing.assert_allclose(np.log(ours), np.log(theirs), atol=1e-4)
    assert np.ptp(np.log(theirs), axis=0).max() > 1e-3  # the scenes give different gains
    np.testing.assert_array_equal(portable.bank, regressor.bank)
    np.testing.assert_allclose(portable.mean_label(), regressor.mean_label())
    single = portable.predict(points[0], task[0])
    np.testing.assert_allclose(single, ours[0], rtol=1e-6)
    assert [c.shape for c in portable.candidates(points[0], task[0], 8)] == [(36,)] * 6


def test_a_critic_export_scores_and_chooses_as_the_critic(tmp_path):
    torch.manual_seed(4)
    cfg = load_config(None, [*SMALL, "train.target=critic"])
    net = randomised(CriticNet(cfg.train.network), 2)
    pool = default_gains(cfg.planner) * np.exp(np.random.default_rng(2).normal(0, 0.5, (30, 36)))
    critic = CriticPredictor(
        state_of(net, cfg, model_type="critic", cost_scale=[0.0, 1.0], pool=pool), "cpu"
    )
    export_portable(critic, tmp_path / "c.npz")
    portable = read_portable(tmp_path / "c.npz")
    assert isinstance(portable, PortableCritic)
    points, task = scene_cloud(5), np.full(6, 0.4)
    np.testing.assert_allclose(
        portable.scores(points, task, pool), critic.scores(points, task, pool), atol=1e-4
    )
    ours = portable.candidates(points, task, 5)
    theirs = critic.candidates(points, task, 5)
    np.testing.assert_array_equal(ours[0], theirs[0])


def test_sampling_and_grouping_match_the_torch_network():
    points = scene_cloud(7)
    fps = farthest_point_sample(points, 128)
    np.testing.assert_array_equal(
        fps, pointnet.farthest_point_sample(torch.from_numpy(points)[None], 128)[0].numpy()
    )
    centres = points[fps]
    ours = ball_query(points, centres, np.float32(0.1), 32)
    theirs = pointnet.ball_query(
        torch.from_numpy(points)[None], torch.from_numpy(centres)[None], 0.1, 32
    )[0].numpy()
    assert [set(a) for a in ours] == [set(b) for b in theirs]  # max pooling sees sets


def test_a_file_that_is_no_portable_model_is_refused(tmp_path):
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, meta=np.array('{"kind": "other"}'))
    with pytest.raises(StoreError, match="not a cfplan portable model"):
        read_portable(foreign)
    text = tmp_path / "notes.npz"
    text.write_text("hello")
    with pytest.raises(StoreError, match="not a readable portable model"):
        read_portable(text)


def test_export_model_writes_a_portable_file_and_keeps_its_input(regressor, tmp_path):
    from cfplan.learn.checkpoint import save_checkpoint

    pt = tmp_path / "m.pt"
    save_checkpoint(pt, regressor.model, regressor.normaliser, regressor.config, epoch=0)
    before = pt.read_bytes()
    proc = run_cli("export-model", "--model", str(pt), "--out", str(tmp_path / "m.npz"))
    assert proc.returncode == 0, proc.stderr
    assert file_kind(tmp_path / "m.npz") == PORTABLE_MODEL and pt.read_bytes() == before
    for out in (pt, tmp_path / "m.npz.d"):
        if out.suffix == ".d":
            out.mkdir()
        proc = run_cli("export-model", "--model", str(pt), "--out", str(out))
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1, proc.stderr
    assert pt.read_bytes() == before


def test_planning_with_the_shipped_model_imports_no_torch():
    code = (
        "import sys, numpy as np\n"
        "from cfplan.api import DepthPlanner, SHIPPED_MODEL\n"
        "from cfplan.learn.models import load_model\n"
        "m = load_model(SHIPPED_MODEL)\n"
        "g = m.predict(np.random.default_rng(0).uniform(0, 1, (2500, 3)), np.full(6, 0.4))\n"
        "assert g.shape == (36,) and np.all(np.isfinite(g))\n"
        "assert 'torch' not in sys.modules, 'torch was imported'\n"
    )
    run_python(code)
