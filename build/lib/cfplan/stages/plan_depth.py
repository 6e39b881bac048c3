"""`plan --depth`: read the depth image, camera and gains, plan with cfplan.api, write
trajectory.csv, summary.json and the picture."""

from __future__ import annotations

from pathlib import Path

from cfplan.api import DepthPlan, check_choices, default_model, gains_source, plan_from_depth
from cfplan.config import Config
from cfplan.core.validate import finite_vector, joint_configuration
from cfplan.errors import CfplanError
from cfplan.robot.panda import PLAN_Q_LOWER, PLAN_Q_UPPER
from cfplan.robot.timing import ee_path, output_rate
from cfplan.storage.camera import read_camera, read_depth
from cfplan.storage.guard import FOLDER, check_output
from cfplan.storage.run_outputs import RUN_FILES, prepare_out, provenance, write_run


def run(
    depth_path: Path,
    camera_path: Path,
    goal,
    start_q,
    cfg: Config,
    out: Path,
    model: Path | None = None,
    gains: str | None = None,
    seed: int = 0,
    picture: bool = True,
    candidates: int | None = None,
    pick: str = "first",
    rate: float | None = None,
) -> DepthPlan:
    """The `plan --depth` command: read and check the inputs, plan, write trajectory.csv,
    summary.json and (with picture) trajectory.png into the folder `out`. Without model
    and gains, the shipped model plans (SHIPPED_MODEL)."""
    goal = finite_vector(goal, 3, "--goal")
    check_choices(seed, candidates, pick)
    output_rate(rate, cfg.rollout.control_dt)
    if candidates is not None and candidates > 1 and model is None and gains is not None:
        raise CfplanError("--candidates needs a model (fixed gains propose one vector)")
    q0 = cfg.robot.home_q if start_q is None else start_q
    q0 = joint_configuration(q0, PLAN_Q_LOWER, PLAN_Q_UPPER)
    inputs = {"--depth": depth_path, "--camera": camera_path, "--model": model}
    inputs["--gains"] = None if gains in (None, "default") else Path(gains)
    check_output(out, FOLDER, inputs, RUN_FILES)
    cam = read_camera(camera_path)
    image = read_depth(depth_path, cam)
    model = default_model(model, gains)
    gains_fn = gains_source(model, gains, cfg)
    plan = plan_from_depth(image, cam, goal, q0, gains_fn, cfg, seed, candidates, pick, rate)
    out = prepare_out(out)
    summary = plan.summary() | provenance(plan.gains, cfg)
    summary.update({"source": "depth image", "depth": str(depth_path), "seed": seed})
    summary["gains_source"] = str(model) if model is not None else (gains or "default")
    write_run(out, plan.trajectory, ee_path(plan.trajectory.q), summary)
    if picture:
        from cfplan.viz.raster import write_trajectory_picture

        title = f"from depth: {plan.verdict()}"
        write_trajectory_picture(out / "trajectory.png", plan.rollout, plan.voxels, goal, title)
    return plan
