"""plan --depth never calls safe what the camera did not see: a path through unseen space
is 'unverified' (exit 1) unless verify.unseen=free says unseen space is free."""

import numpy as np
import yaml

import cfplan
from cfplan.api import PlanRequest, fixed_gains, plan_from_depth
from cfplan.config import load_config
from tests.conftest import ROOT, run_cli

EXAMPLES = ROOT / "cfplan" / "assets" / "examples"


def _blinded():
    """Example 0 with the pixels round the goal's returns dropped: the camera saw nothing
    there (perception.no_return=unseen)."""
    camera = cfplan.read_camera(EXAMPLES / "camera_0.yaml")
    depth = cfplan.read_depth(EXAMPLES / "depth_0.png", camera)
    task = yaml.safe_load((EXAMPLES / "task_0.yaml").read_text())
    goal = np.asarray(task["goal"], float)
    p = np.linalg.inv(camera.base_T_camera) @ np.r_[goal, 1.0]
    u, v = (
        camera.K[0, 0] * p[0] / p[2] + camera.K[0, 2],
        camera.K[1, 1] * p[1] / p[2] + camera.K[1, 2],
    )
    vv, uu = np.mgrid[: depth.shape[0], : depth.shape[1]]
    blind = depth.copy()
    blind[(uu - u) ** 2 + (vv - v) ** 2 < 70**2] = 0.0
    return camera, blind, task


def test_a_path_into_space_no_ray_reached_is_unverified_and_free_says_otherwise():
    camera, depth, task = _blinded()
    gains = fixed_gains(cfplan.default_gains(load_config().planner))
    strict = load_config(None, ["perception.no_return=unseen"])
    ask = PlanRequest(goal=task["goal"], start_q=task["start_q"])
    plan = plan_from_depth(depth, camera, ask, gains, strict)
    assert plan.reached and not plan.arm_contact  # clear of everything that was seen
    assert plan.unverified and not plan.success
    assert plan.verdict().startswith("unverified: ") and "did not see" in plan.verdict()
    assert plan.summary()["unseen_depth_max"] > strict.verify.unseen_tolerance
    trusting = load_config(None, ["perception.no_return=unseen", "verify.unseen=free"])
    again = plan_from_depth(depth, camera, ask, gains, trusting)
    assert again.success and not again.unverified
    assert again.exposure.depth_max == plan.exposure.depth_max  # measured, not judged


def test_the_cli_exits_1_with_the_reason_on_the_first_line(tmp_path):
    camera, depth, task = _blinded()
    np.save(tmp_path / "blind.npy", depth)
    r = run_cli(
        "plan", "--depth", str(tmp_path / "blind.npy"), "--camera", str(EXAMPLES / "camera_0.yaml"),
        "--goal", *map(str, task["goal"]), "--start-q", *map(str, task["start_q"]),
        "--gains", "default", "--out", str(tmp_path / "out"),
        "--set", "perception.no_return=unseen",
    )  # fmt: skip
    assert r.returncode == 1, r.stderr
    assert r.stdout.splitlines()[0].startswith("unverified: ")
