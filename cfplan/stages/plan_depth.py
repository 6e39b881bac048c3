"""`plan --depth`: read the depth image, camera and gains, plan with cfplan.api, write
trajectory.csv, summary.json and the picture."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from cfplan.api import (
    DepthPlan,
    PlanRequest,
    check_choices,
    default_model,
    gains_source,
    plan_from_depth,
)
from cfplan.config import Config
from cfplan.core.validate import finite_vector, joint_configuration
from cfplan.errors import CfplanError
from cfplan.robot.panda import PLAN_Q_LOWER, PLAN_Q_UPPER
from cfplan.robot.timing import ee_path, output_rate
from cfplan.storage.camera import read_camera, read_depth
from cfplan.storage.guard import FOLDER, check_output
from cfplan.storage.run_outputs import RUN_FILES, prepare_out, provenance, write_run


@dataclass(frozen=True, kw_only=True)
class PlanDepthRequest:
    """The `plan --depth` command: the files (depth image, camera YAML, output folder), the
    gains (model: a model file; gains: 'default' or a gains YAML; neither: the shipped
    model), what to plan (plan) and whether to draw trajectory.png."""

    depth: Path
    camera: Path
    out: Path
    plan: PlanRequest
    model: Path | None = None
    gains: str | None = None
    picture: bool = True


def run(request: PlanDepthRequest, cfg: Config) -> DepthPlan:
    """Read and check the inputs, plan, write trajectory.csv, summary.json and (with
    picture) trajectory.png into the folder request.out."""
    r, ask = request, request.plan
    goal = finite_vector(ask.goal, 3, "--goal")
    check_choices(ask.seed, ask.candidates, ask.pick)
    output_rate(ask.rate, cfg.rollout.control_dt)
    if (
        ask.candidates is not None
        and ask.candidates > 1
        and r.model is None
        and r.gains is not None
    ):
        raise CfplanError("--candidates needs a model (fixed gains propose one vector)")
    q0 = cfg.robot.home_q if ask.start_q is None else ask.start_q
    joint_configuration(q0, PLAN_Q_LOWER, PLAN_Q_UPPER)
    inputs = {"--depth": r.depth, "--camera": r.camera, "--model": r.model}
    inputs["--gains"] = None if r.gains in (None, "default") else Path(r.gains)
    check_output(r.out, FOLDER, inputs, RUN_FILES)
    cam = read_camera(r.camera)
    image = read_depth(r.depth, cam)
    model = default_model(r.model, r.gains)
    plan = plan_from_depth(image, cam, ask, gains_source(model, r.gains, cfg), cfg)
    out = prepare_out(r.out)
    summary = plan.summary() | provenance(plan.gains, cfg)
    summary.update({"source": "depth image", "depth": str(r.depth), "seed": ask.seed})
    summary["gains_source"] = str(model) if model is not None else (r.gains or "default")
    write_run(out, plan.trajectory, ee_path(plan.trajectory.q), summary)
    if r.picture:
        from cfplan.viz.raster import write_trajectory_picture

        title = f"from depth: {plan.verdict()}"
        write_trajectory_picture(out / "trajectory.png", plan.rollout, plan.voxels, goal, title)
    return plan
