"""tune-fixed on smoke scenes: a killed run resumes from its cache of finished batches."""

import numpy as np
import pytest

from cfplan.config import load_config
from cfplan.label import fixed
from cfplan.label.fixed import tune_fixed
from cfplan.label.pool import LocalPool
from tests.conftest import SMOKE

pytestmark = pytest.mark.slow  # subprocesses, HEBO or Dask: make test-all


def killed(*args, **kwargs):
    """Stands in for the last write of a run killed after its last rollout."""
    raise KeyboardInterrupt


CFG = load_config(SMOKE, ["label.optimizer=random", "label.evals=4", "label.batch=2"])


def killed_run(tmp_path, scenes, monkeypatch):
    """An uninterrupted run's gains, and a run killed before its final write: (reference
    gains, the killed run's output path, its cache path)."""
    reference, _ = tune_fixed(scenes, tmp_path / "ref.yaml", CFG, progress=False)
    out = tmp_path / "fixed.yaml"
    monkeypatch.setattr(fixed, "save_gains_yaml", killed)
    with pytest.raises(KeyboardInterrupt):
        tune_fixed(scenes, out, CFG, progress=False)
    monkeypatch.undo()
    return reference, out, tmp_path / "fixed.yaml.partial.npz"


def test_a_killed_tuning_run_resumes_without_rolling_out_again(tmp_path, smoke_scenes, monkeypatch):
    reference, out, partial = killed_run(tmp_path, smoke_scenes, monkeypatch)
    assert partial.exists() and not out.exists()

    class NoRollouts(LocalPool):
        def map(self, *args, **kwargs):
            raise AssertionError("a cached batch was rolled out again")

    monkeypatch.setattr(fixed, "LocalPool", NoRollouts)
    gains, reused = tune_fixed(smoke_scenes, out, CFG, progress=False)
    assert not reused
    np.testing.assert_array_equal(gains, reference)
    assert out.exists() and not partial.exists()


def test_a_cache_of_other_settings_is_ignored(tmp_path, smoke_scenes, monkeypatch):
    reference, out, partial = killed_run(tmp_path, smoke_scenes, monkeypatch)
    with np.load(partial) as data:
        gains = data["gains"]
    # The same candidates with doctored results under another key: one that is not the
    # real best would win if the cache were believed.
    other = next(i for i, g in enumerate(gains) if not np.array_equal(g, reference))
    cost = np.full(len(gains), 9.0)
    cost[other] = -1.0
    np.savez(partial, key="other settings", gains=gains, cost=cost, ok=np.ones(len(gains), bool))
    again, _ = tune_fixed(smoke_scenes, out, CFG, progress=False)
    np.testing.assert_array_equal(again, reference)


def test_tuning_one_family_uses_its_scenes_only(tmp_path):
    from cfplan.errors import CfplanError
    from cfplan.stages.gen_scenes import run as generate_scenes
    from cfplan.storage.scenes import ScenesFile

    scenes = tmp_path / "mixed.h5"
    generate_scenes(load_config(SMOKE, ["scenes.family=mixed"]), 6, 4, scenes)
    with ScenesFile(scenes) as sf:
        families = [sf.read(k).family for k in sf.indices]
    family = max(set(families), key=families.count)
    used = []

    class Counting(LocalPool):
        def map(self, fn, scene_files, indices, *rest):
            used.extend(indices)
            return super().map(fn, scene_files, indices, *rest)

    import cfplan.label.fixed as module

    original = module.LocalPool
    module.LocalPool = Counting
    try:
        tune_fixed(scenes, tmp_path / "f.yaml", CFG, progress=False, family=family)
        tune_fixed(scenes, tmp_path / "one.yaml", CFG, progress=False, family=family, max_scenes=1)
    finally:
        module.LocalPool = original
    mine = [k for k, f in enumerate(families) if f == family]
    assert sorted(set(used)) == mine and mine[0] in used
    assert "scenes of mixed.h5" in (tmp_path / "f.yaml").read_text()
    with pytest.raises(CfplanError, match="no scenes of family"):
        absent = next(
            f for f in ("paper", "shelf", "cubby", "cage", "bin", "table") if f not in families
        )
        tune_fixed(scenes, tmp_path / "x.yaml", CFG, progress=False, family=absent)
