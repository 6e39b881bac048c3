"""The public Python API: a planner loaded once plans like plan --depth, and writes nothing."""

import numpy as np
import yaml

import cfplan
from tests.conftest import ROOT

EXAMPLES = ROOT / "cfplan" / "assets" / "examples"


def test_the_facade_names_resolve():
    for name in cfplan.__all__:
        assert getattr(cfplan, name) is not None


def test_a_loaded_planner_plans_again_and_again_like_a_fresh_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    camera = cfplan.read_camera(EXAMPLES / "camera_0.yaml")
    depth = cfplan.read_depth(EXAMPLES / "depth_0.png", camera)
    task = yaml.safe_load((EXAMPLES / "task_0.yaml").read_text())
    cfg = cfplan.load_config()
    ask = cfplan.PlanRequest(goal=task["goal"], start_q=task["start_q"])
    fixed = cfplan.fixed_gains(cfplan.default_gains(cfg.planner))
    fresh = cfplan.plan_from_depth(depth, camera, ask, fixed, cfg)
    with cfplan.DepthPlanner.load(gains="default") as planner:
        plans = [planner.plan(depth, camera, task["goal"], task["start_q"]) for _ in range(2)]
    for plan in plans:
        np.testing.assert_array_equal(plan.rollout.q, fresh.rollout.q)
        assert plan.success and not plan.arm_contact
        assert plan.check.clearance_min == fresh.check.clearance_min
    assert not list(tmp_path.iterdir())  # no file written


def test_planning_from_depth_loads_no_simulator_torch_or_matplotlib():
    """What plan --depth with fixed gains or the portable model needs to import: none of the
    slow packages, and no h5py (it reads no HDF5 file)."""
    import subprocess
    import sys

    code = (
        "import sys; import cfplan.api, cfplan.cli, cfplan.stages.plan_depth, "
        "cfplan.learn.models; "
        "print(sorted(m for m in ('pybullet', 'torch', 'matplotlib', 'scipy.ndimage', 'h5py') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def _example():
    camera = cfplan.read_camera(EXAMPLES / "camera_0.yaml")
    depth = cfplan.read_depth(EXAMPLES / "depth_0.png", camera)
    task = yaml.safe_load((EXAMPLES / "task_0.yaml").read_text())
    return camera, depth, task


def test_the_api_refuses_wrong_types_and_shapes_with_the_packages_error():
    import pytest

    camera, depth, task = _example()
    planner = cfplan.DepthPlanner.load(gains="default")
    goal, q = task["goal"], task["start_q"]
    wrong = [
        ((depth, None, goal, q), {}, "CameraFile"),
        ((depth, {"width": 640}, goal, q), {}, "CameraFile"),
        ((None, camera, goal, q), {}, "real numbers"),
        ((depth[:10], camera, goal, q), {}, "but the camera says"),
        ((depth.astype(np.complex64), camera, goal, q), {}, "real numbers"),
        ((depth, camera, goal, q), {"candidates": 0}, "--candidates"),
        ((depth, camera, goal, q), {"candidates": -3}, "--candidates"),
        ((depth, camera, goal, q), {"seed": -1}, "--seed"),
        ((depth, camera, goal, q), {"pick": ""}, "--pick"),
        ((depth, camera, [0, 0, 0.15], q), {}, "robot's own base"),
    ]
    for args, kwargs, phrase in wrong:
        with pytest.raises(cfplan.CfplanError, match=phrase):
            planner.plan(*args, **kwargs)
    with pytest.raises(cfplan.CfplanError, match="cfplan.Config"):
        cfplan.DepthPlanner.load(gains="default", config="x")


def test_a_camera_built_in_code_is_checked_like_a_camera_file():
    import dataclasses

    import pytest

    camera, _, _ = _example()
    scaled = camera.base_T_camera.copy()
    scaled[:3, :3] *= 2
    for change, phrase in (
        ({"base_T_camera": scaled}, "orthonormal"),
        ({"width": 0}, "width"),
        ({"K": np.eye(2)}, "3x3"),
        ({"depth_scale": float("nan")}, "depth_scale"),
    ):
        with pytest.raises(cfplan.CfplanError, match=phrase):
            dataclasses.replace(camera, **change)
