"""label-bank: a bank's outcomes per scene, as evaluate judges gains; the choice target
trains on them and chooses among that bank."""

import numpy as np
import pytest

from cfplan.config import load_config
from cfplan.errors import CfplanError
from cfplan.evaluation.judge import run_gains
from cfplan.learn.critic import load_outcomes
from cfplan.learn.models import load_model
from cfplan.learn.train import train_model
from cfplan.sim.world import SimWorld
from cfplan.stages import label_bank, train
from cfplan.storage.outcomes import OutcomesFile
from cfplan.storage.scenes import ScenesFile
from tests.conftest import ROOT, SMOKE
from tests.learn.test_critic import SMALL

pytestmark = pytest.mark.slow  # 32 rollouts in the fixture alone

SHIPPED = ROOT / "cfplan" / "assets" / "cfplan_mixed.npz"


@pytest.fixture(scope="module")
def measured(smoke_scenes, tmp_path_factory):
    cfg = load_config(SMOKE)
    out = tmp_path_factory.mktemp("bank") / "outcomes.h5"
    summary = label_bank.run(
        label_bank.LabelBankRequest(scenes=smoke_scenes, model=SHIPPED, out=out), cfg
    )
    return cfg, out, summary


def test_outcomes_are_the_banks_rollouts_judged_as_evaluate_judges(measured, smoke_scenes):
    cfg, out, summary = measured
    bank = load_model(SHIPPED).bank
    with OutcomesFile(out) as f:
        got = f.read_all()
    assert got.success.shape == got.cost.shape == (4, len(bank))
    np.testing.assert_array_equal(got.bank, bank)
    assert summary.measured == 4 and summary.already == 0
    with ScenesFile(smoke_scenes) as sf, SimWorld() as world:
        rec = sf.read(int(got.indices[1])).with_voxel_radius(cfg.perception.voxel_radius)
        world.set_obstacles(rec.primitives)
        metrics = run_gains(world, rec, bank[2], cfg).metrics
    assert bool(metrics["success"]) == got.success[1, 2]
    assert metrics["J"] == pytest.approx(got.cost[1, 2])


def test_a_rerun_measures_nothing_again_and_other_settings_are_refused(measured, smoke_scenes):
    cfg, out, _ = measured
    before = out.read_bytes()
    again = label_bank.run(
        label_bank.LabelBankRequest(scenes=smoke_scenes, model=SHIPPED, out=out), cfg
    )
    assert (again.measured, again.already) == (0, 4)
    assert out.read_bytes() == before
    other = load_config(SMOKE, ["rollout.time_limit=3"])
    with pytest.raises(CfplanError, match="different"):
        label_bank.run(
            label_bank.LabelBankRequest(scenes=smoke_scenes, model=SHIPPED, out=out), other
        )
    assert out.read_bytes() == before


def test_two_workers_measure_the_same(measured, smoke_scenes, tmp_path):
    cfg, out, _ = measured
    label_bank.run(
        label_bank.LabelBankRequest(
            scenes=smoke_scenes, model=SHIPPED, out=tmp_path / "two.h5", workers=2
        ),
        cfg,
    )
    with OutcomesFile(out) as a, OutcomesFile(tmp_path / "two.h5") as b:
        one, two = a.read_all(), b.read_all()
    np.testing.assert_array_equal(one.success, two.success)
    np.testing.assert_array_equal(one.cost, two.cost)


def test_the_choice_target_chooses_among_the_measured_bank(measured, smoke_scenes, tmp_path):
    _, out, _ = measured
    cfg = load_config(SMOKE, [*SMALL, "train.target=choice", "train.epochs=2", "train.batch=2"])
    data, bank = load_outcomes(smoke_scenes, out)
    assert data.gains.shape == (4, len(bank), 36)
    train_model(smoke_scenes, out, tmp_path / "choice.pt", cfg, device="cpu")
    model = load_model(tmp_path / "choice.pt")
    np.testing.assert_array_equal(model.pool, bank)
    np.testing.assert_array_equal(model.bank, bank)  # bank + verify tries it in its order
    chosen = model.predict(data.points[0], data.task[0])
    assert any(np.array_equal(chosen, b) for b in bank)
    order = model.candidates(data.points[0], data.task[0], len(bank))
    assert sorted(map(tuple, order)) == sorted(map(tuple, bank))


def test_train_refuses_the_wrong_kind_of_labels(measured, smoke_scenes, tmp_path):
    _, out, _ = measured
    robust = load_config(SMOKE)
    with pytest.raises(CfplanError, match="outcomes file"):
        train.run(
            train.TrainRequest(
                scenes=smoke_scenes, labels=out, out=tmp_path / "m.pt", device="cpu"
            ),
            robust,
        )
    choice = load_config(SMOKE, ["train.target=choice"])
    with pytest.raises(CfplanError, match="label-bank"):
        train.run(
            train.TrainRequest(
                scenes=smoke_scenes, labels=smoke_scenes, out=tmp_path / "m.pt", device="cpu"
            ),
            choice,
        )
    assert not (tmp_path / "m.pt").exists()
