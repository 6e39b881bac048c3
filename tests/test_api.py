"""The public Python API: a planner loaded once plans like plan --depth, and writes nothing."""

import numpy as np
import yaml

import cfplan
from tests.conftest import ROOT

EXAMPLES = ROOT / "data" / "examples"


def test_the_facade_names_resolve():
    for name in cfplan.__all__:
        assert getattr(cfplan, name) is not None


def test_a_loaded_planner_plans_again_and_again_like_a_fresh_one(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    camera = cfplan.read_camera(EXAMPLES / "camera_0.yaml")
    depth = cfplan.read_depth(EXAMPLES / "depth_0.png", camera)
    task = yaml.safe_load((EXAMPLES / "task_0.yaml").read_text())
    cfg = cfplan.load_config()
    fresh = cfplan.plan_from_depth(
        depth,
        camera,
        task["goal"],
        task["start_q"],
        cfplan.fixed_gains(cfplan.default_gains(cfg.planner)),
        cfg,
    )
    with cfplan.DepthPlanner.load(gains="default") as planner:
        plans = [planner.plan(depth, camera, task["goal"], task["start_q"]) for _ in range(2)]
    for plan in plans:
        np.testing.assert_array_equal(plan.rollout.q, fresh.rollout.q)
        assert plan.success and not plan.arm_contact
        assert plan.check.clearance_min == fresh.check.clearance_min
    assert not list(tmp_path.iterdir())  # no file written


def test_planning_from_depth_loads_no_simulator_torch_or_matplotlib():
    """What plan --depth with fixed gains needs to import: none of the slow packages."""
    import subprocess
    import sys

    code = (
        "import sys; import cfplan.stages.plan_depth, cfplan.cli; "
        "print(sorted(m for m in ('pybullet', 'torch', 'matplotlib', 'scipy.ndimage') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
