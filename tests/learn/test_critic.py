"""The critic target: it learns which gains succeed for a scene and chooses from its pool."""

import numpy as np
import pytest
import torch

from cfplan.config import load_config
from cfplan.learn.critic import CriticNet, critic_loss, load_evaluations
from cfplan.learn.models import load_model
from cfplan.learn.predictor import choice_score
from cfplan.learn.train import train_model
from cfplan.planner.gains import default_gains
from tests.conftest import SMOKE
from tests.learn.test_train import tiny  # noqa: F401  (the fixture)

SMALL = [
    "train.network.sa1_points=32",
    "train.network.sa2_points=8",
    "train.network.sa1_samples=8",
    "train.network.sa2_samples=8",
    "train.network.dropout=0.0",
]


@pytest.mark.slow  # a learning threshold: 14 s of training, held on every float path
def test_the_net_learns_which_gains_succeed_for_which_task():
    """Success iff gain 0 exceeds the task's first coordinate: the critic must read the
    gains against the context, and its score must choose succeeding gains.

    The margins hold on other floating-point paths: with the cosine-decayed rate below,
    over 21 runs (seeds 0-7 at 2 threads with ATEN_CPU_CAPABILITY avx2 and default, seeds
    0-4 at 1 thread with avx2) the accuracy lay in 0.955-0.983; without the decay, in
    0.785-0.968 over 32 such runs, and the former test (150 steps, task spread 1) in
    0.69-0.95 (a seeded run lands elsewhere on another CPU). The task spread (2) keeps any
    rule blind to the task at <= 0.65 (0.609-0.649 on these batches): passing needs the
    context."""
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    net = CriticNet(load_config(None, SMALL).train.network)
    steps = 200
    opt = torch.optim.Adam(net.parameters(), lr=1e-2)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=steps)

    def batch(n=16, e=16):
        task = np.zeros((n, 6))
        task[:, 0] = rng.normal(0, 2, n)
        gains = rng.normal(0, 1, (n, e, 36))
        ok = gains[..., 0] > task[:, :1]
        cost = np.where(ok, 0.5 + 0.1 * np.abs(gains[..., 1]), 5.0)
        pts = rng.normal(0, 0.1, (n, 32, 3))
        as_t = lambda a: torch.tensor(a, dtype=torch.float32)  # noqa: E731
        return as_t(pts), as_t(task), as_t(gains), as_t(ok), as_t(np.log(cost))

    for _ in range(steps):
        pts, task, gains, ok, cost = batch()
        loss = critic_loss(net(pts, task, gains), ok, cost)
        opt.zero_grad()
        loss.backward()
        opt.step()
        sched.step()
    net.eval()
    pts, task, gains, ok, _ = batch(64)
    with torch.no_grad():
        out = net(pts, task, gains)
    accuracy = ((out[..., 0] > 0) == (ok > 0.5)).float().mean().item()
    blind = ((gains[..., 0] > 0) == (ok > 0.5)).float().mean().item()  # the task-blind rule
    assert accuracy > 0.85 and accuracy > blind + 0.15, (accuracy, blind)
    # the chosen gains succeed wherever any of the scene's candidates does (nearly)
    best = torch.from_numpy(choice_score(out.numpy()).argmax(axis=1))
    reachable = ok.any(dim=1).float().mean().item()
    assert ok[torch.arange(64), best].mean().item() >= reachable - 0.05


@pytest.mark.slow
def test_a_trained_critic_chooses_from_its_pool_deterministically(tiny, tmp_path):  # noqa: F811
    scenes, labels = tiny
    cfg = load_config(SMOKE, [*SMALL, "train.target=critic", "train.epochs=3", "train.batch=4"])
    ev = load_evaluations(scenes, labels)
    assert ev.gains.shape[:2] == ev.success.shape == ev.cost.shape
    reports = [
        train_model(scenes, labels, tmp_path / f"c{i}.pt", cfg, device="cpu") for i in (0, 1)
    ]
    assert reports[0].val_loss == reports[1].val_loss
    assert {"pick_success", "default_success", "best_success"} <= set(reports[0].metrics)
    critic = load_model(tmp_path / "c0.pt")
    np.testing.assert_array_equal(critic.pool[0], default_gains(cfg.planner))
    chosen = critic.candidates(ev.points[0], ev.task[0], 3)
    assert len(chosen) == min(3, len(critic.pool))
    assert all(any(np.array_equal(c, p) for p in critic.pool) for c in chosen)
    np.testing.assert_array_equal(critic.predict(ev.points[0], ev.task[0]), chosen[0])
    scores = critic.scores(ev.points[0], ev.task[0], np.stack(chosen))
    assert np.all(np.diff(scores) <= 0)  # best first
