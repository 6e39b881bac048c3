"""evaluate and tune-fixed on smoke scenes, through the CLI, with every method a real row."""

import numpy as np
import pytest

from cfplan.config import replace_section
from cfplan.evaluation.methods import Verified
from cfplan.planner.gains import default_gains, group_slice
from cfplan.sim.verify import verify_candidates
from cfplan.stages.evaluate import evaluate
from cfplan.storage.results import read_results
from cfplan.storage.scenes import ScenesFile
from tests.conftest import SMOKE, run_cli

FAST = ["--config", str(SMOKE), "--set", "label.optimizer=random"]


def test_a_verified_method_without_a_safe_candidate_refuses(tmp_path, smoke_scenes, smoke_cfg):
    """Gains without a pull to the goal are never safe (they never reach it): the method
    hands no path on, the robot stays, and that is a failure without contact; a safe
    candidate behind it is taken instead."""
    good = default_gains(smoke_cfg.planner)
    still = good.copy()
    still[group_slice("k_p")] = 0.0  # no pull towards the goal
    unguided = replace_section(smoke_cfg, "verify", guide="never")  # no sampler's path either
    methods = {
        "default": good,
        "never safe": Verified(lambda rec: [still], unguided, "first"),
        "safe second": Verified(lambda rec: [still, good], unguided, "first"),
    }
    arrays = evaluate(smoke_scenes, methods, smoke_cfg, tmp_path / "out", rrt_iterations=None)
    never, second, default = arrays["never safe"], arrays["safe second"], arrays["default"]
    assert np.all(never["refused"] == 1) and not never["success"].any()
    assert not never["contact"].any() and np.all(never["path_length"] == 0)
    assert np.all(never["wall_time"] > 0)  # the candidates were planned and checked
    safe = default["success"] == 1
    assert safe.any() and np.all(second["refused"][safe] == 0)
    np.testing.assert_array_equal(second["success"][safe], default["success"][safe])
    report = (tmp_path / "out" / "report.md").read_text()
    assert "| refused |" in report and "| false successes |" in report
    # a claim of safety is judged: a verified path that touches the true scene is a false
    # success; the default gains, rolled out on the true scene, claim nothing
    assert np.isnan(default["false_success"]).all()
    claimed = second["refused"] == 0
    np.testing.assert_array_equal(second["false_success"][claimed], second["contact"][claimed])
    assert not never["false_success"].any()
    # every path handed on is re-timed within the limits; one that stays has no duration
    assert np.all(default["within_limits"] == 1) and np.all(default["duration"] > 0)
    assert np.all(never["duration"] == 0)


def test_a_verified_method_is_judged_on_the_path_it_verified(tmp_path, smoke_scenes, smoke_cfg):
    """What plan --depth hands a robot is the verified joint path: evaluate judges that
    path on the true scene, not a new rollout there."""
    good = default_gains(smoke_cfg.planner)
    methods = {"verified": Verified(lambda rec: [good], smoke_cfg, "first")}
    arrays = evaluate(smoke_scenes, methods, smoke_cfg, tmp_path / "out", rrt_iterations=None)
    judged = 0
    with ScenesFile(smoke_scenes) as sf:
        for i, k in enumerate(sf.indices):
            rec = sf.read(k).with_voxel_radius(smoke_cfg.perception.voxel_radius)
            _, tried = verify_candidates([good], rec.voxels, rec.start_q, rec.goal, smoke_cfg)
            if tried[0].safe_success:
                cost = tried[0].rollout.cost
                assert arrays["verified"]["path_length"][i] == cost.path_length
                assert arrays["verified"]["final_distance"][i] == cost.goal_distance
                judged += 1
    assert judged >= 1


@pytest.mark.slow  # subprocesses, HEBO or Dask: make test-all
def test_evaluate_writes_every_method_row(tmp_path, smoke_scenes):
    labels, model, fixed = tmp_path / "l.h5", tmp_path / "m.pt", tmp_path / "fixed.yaml"
    steps = [
        [
            "label",
            "--scenes",
            str(smoke_scenes),
            "--out",
            str(labels),
            "--evals",
            "2",
            "--batch",
            "2",
            *FAST,
        ],
        [
            "train",
            "--scenes",
            str(smoke_scenes),
            "--labels",
            str(labels),
            "--out",
            str(model),
            "--epochs",
            "1",
            "--batch",
            "2",
            "--device",
            "cpu",
            *FAST,
            "--set",
            "train.successful_only=false",
        ],
        [
            "tune-fixed",
            "--scenes",
            str(smoke_scenes),
            "--out",
            str(fixed),
            "--evals",
            "2",
            "--batch",
            "2",
            *FAST,
        ],
    ]
    for args in steps:
        proc = run_cli(*args)
        assert proc.returncode == 0, (args[0], proc.stderr)
    again = run_cli(*steps[2])
    assert again.returncode == 0 and "reused" in again.stdout  # cached
    pooled = tmp_path / "fixed2.yaml"
    proc = run_cli(
        "tune-fixed",
        "--scenes",
        str(smoke_scenes),
        "--out",
        str(pooled),
        "--evals",
        "2",
        "--batch",
        "2",
        "--workers",
        "2",
        *FAST,
    )
    assert proc.returncode == 0, proc.stderr
    assert pooled.read_text().split("meta")[0] == fixed.read_text().split("meta")[0]
    report = tmp_path / "report"
    proc = run_cli(
        "evaluate",
        "--scenes",
        str(smoke_scenes),
        "--model",
        str(model),
        "--fixed",
        str(fixed),
        "--labels",
        str(labels),
        "--out",
        str(report),
        *FAST,
    )
    assert proc.returncode == 0, proc.stderr
    text = (report / "report.md").read_text()
    rows = {
        line.split("|")[1].strip(): line
        for line in text.splitlines()
        if line.startswith("| ") and not line.startswith("| method")
    }
    for method in (
        "default",
        "learned",
        "mean label",
        "best fixed",
        "oracle (per-scene HEBO)",
        "rrt-connect",
    ):
        assert method in rows, text
    assert "4 held-out scenes" in text and "cfplan evaluate" in text
    results = read_results(report / "results.h5")
    against = {r for r in rows if r.startswith("learned - ")}
    assert against == {"learned - default", "learned - best fixed", "learned - mean label"}
    ceiling = {r for r in rows if r.startswith("oracle (per-scene HEBO) - ")}
    assert ceiling == {
        f"oracle (per-scene HEBO) - {b}" for b in ("default", "best fixed", "mean label")
    }
    assert set(results) == set(rows) - {"---"} - against - ceiling
    rrt = results["rrt-connect"]
    assert len(rrt["success"]) == 4
    assert rrt["success"].sum() >= 1  # OMPL really ran: it solved at least one smoke scene
    for png in ("success.png", "cost.png", "examples.png"):
        assert (report / png).read_bytes()[:4] == b"\x89PNG"
    verified = tmp_path / "verified"
    proc = run_cli(
        "evaluate",
        "--scenes",
        str(smoke_scenes),
        "--model",
        str(model),
        "--methods",
        "learned+verify,bank+verify",
        "--candidates",
        "3",
        "--out",
        str(verified),
        *FAST,
    )
    assert proc.returncode == 0, proc.stderr
    rows = read_results(verified / "results.h5")
    assert set(rows) == {"learned+verify (K=3)", "bank+verify (K=3)"}
    assert all(len(r["success"]) == 4 for r in rows.values())
    # one vector per family (smoke scenes are all 'paper'), and the first safe candidate
    per_family = tmp_path / "per_family"
    per_family.mkdir()
    tune = ["tune-fixed", "--scenes", str(smoke_scenes), "--evals", "2", "--batch", "2", *FAST]
    proc = run_cli(
        *tune, "--family", "paper", "--max-scenes", "2", "--out", str(per_family / "paper.yaml")
    )
    assert proc.returncode == 0, proc.stderr
    assert "2 paper scenes" in (per_family / "paper.yaml").read_text()
    first = tmp_path / "first"
    proc = run_cli(
        "evaluate",
        "--scenes",
        str(smoke_scenes),
        "--model",
        str(model),
        "--methods",
        "learned+verify,fixed per family",
        "--candidates",
        "3",
        "--pick",
        "first",
        "--fixed-family",
        str(per_family),
        "--out",
        str(first),
        *FAST,
    )
    assert proc.returncode == 0, proc.stderr
    assert set(read_results(first / "results.h5")) == {
        "learned+verify (K=3, first safe)",
        "fixed per family",
    }
    empty = tmp_path / "empty"
    empty.mkdir()
    proc = run_cli(
        "evaluate",
        "--scenes",
        str(smoke_scenes),
        "--methods",
        "fixed per family",
        "--fixed-family",
        str(empty),
        "--out",
        str(tmp_path / "none"),
        *FAST,
    )
    assert proc.returncode == 2 and "paper.yaml is missing" in proc.stderr








