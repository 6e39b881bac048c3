"""plan --scenes: one rollout on a stored scene, re-timed for the robot, written whole."""

import json

from cfplan.stages import check_trajectory, plan_scene


def test_a_stored_scene_is_planned_re_timed_and_written(smoke_scenes, smoke_cfg, tmp_path):
    out = tmp_path / "run"
    ask = plan_scene.PlanSceneRequest(scenes=smoke_scenes, out=out, rate=1000.0)
    plan = plan_scene.run(ask, smoke_cfg)
    assert sorted(p.name for p in out.iterdir()) == [
        "summary.json",
        "trajectory.csv",
        "trajectory.png",
    ]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] == plan.success
    checked = check_trajectory.run(out / "trajectory.csv")
    assert checked.ok and checked.rate == 1000.0 and not plan.not_executable
