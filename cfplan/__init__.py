"""cfplan: learning-based collision-free motion planning with circular fields (PMAF).

The public Python API; scripts and robot programs use these names, not the modules behind
them. They load on first use, so `import cfplan` stays light.

    import cfplan
    planner = cfplan.DepthPlanner.load(model="model.pt")   # once; or gains="g.yaml"
    camera = cfplan.read_camera("camera.yaml")
    plan = planner.plan(cfplan.read_depth("depth.png", camera), camera, goal, start_q)
    plan.success, plan.rollout.q, plan.check.clearance_min, plan.timings

(examples/plan_from_depth.py runs this on the shipped example.)
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_EXPORTS = {
    "CfplanError": "cfplan.errors",
    "Config": "cfplan.config",
    "load_config": "cfplan.config",
    "replace_section": "cfplan.config",
    "default_gains": "cfplan.planner.gains",
    "perceive": "cfplan.perception.depth",
    "read_camera": "cfplan.storage.camera",
    "read_depth": "cfplan.storage.camera",
    "write_camera": "cfplan.storage.camera",
    "write_depth_png": "cfplan.storage.camera",
    "load_gains": "cfplan.storage.gains",
    "ScenesFile": "cfplan.storage.scenes",
    "LabelsFile": "cfplan.storage.labels",
    "load_model": "cfplan.learn.models",
    "DepthPlanner": "cfplan.api",
    "DepthPlan": "cfplan.api",
    "PlanRequest": "cfplan.api",
    "ReactivePlanner": "cfplan.control.reactive",
    "plan_from_depth": "cfplan.api",
    "fixed_gains": "cfplan.api",
    "run_rollout": "cfplan.sim.rollout",
    "SimWorld": "cfplan.sim.world",
    "Camera": "cfplan.sim.camera",
}
_STAGES = {
    "generate_scenes": "cfplan.stages.gen_scenes",
    "label_scenes": "cfplan.stages.label",
    "train_model": "cfplan.stages.train",
    "tune_fixed": "cfplan.stages.tune_fixed",
    "evaluate": "cfplan.stages.evaluate",
    "plan_scene": "cfplan.stages.plan_scene",
}
__all__ = sorted([*_EXPORTS, *_STAGES, "__version__"])


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    if name in _STAGES:  # each stage's entry point is its module's run()
        return importlib.import_module(_STAGES[name]).run
    raise AttributeError(f"module 'cfplan' has no attribute '{name}'")
