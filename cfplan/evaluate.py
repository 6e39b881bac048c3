"""evaluate: learned gains against default gains, the mean training label, the best single
fixed gain vector, the per-scene HEBO oracle and OMPL's RRT-Connect, on held-out scenes.

Every method's joint path is re-checked for contact at <= 1 cm of end-effector travel per
check with the same PyBullet checker, so a planner that steps over an obstacle between two
samples is caught."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cfplan.config import Config, config_to_yaml
from cfplan.geometry import clearance
from cfplan.plan import prepare_out
from cfplan.planner.pmaf import default_gains
from cfplan.rrt import plan_rrt_connect
from cfplan.sim.rollout import path_cost, run_rollout
from cfplan.sim.world import SimWorld, arm_in_contact
from cfplan.store import RecordWriter
from cfplan.store_scenes import SceneRecord, ScenesFile

RESULTS_KIND, RESULTS_SCHEMA = "cfplan.results", 1
METRICS = (
    "success",
    "contact",
    "final_distance",
    "path_length",
    "min_clearance",
    "smoothness",
    "J",
    "wall_time",
)
RECHECK_STEP = 0.01  # m of end-effector travel between two contact checks


@dataclass(frozen=True)
class MethodRun:
    metrics: np.ndarray  # (len(METRICS),)
    ee: np.ndarray  # (T, 3) end-effector path


def recheck_contact(world: SimWorld, q_path: np.ndarray, step: float = RECHECK_STEP):
    """Densify a joint path (T, 7) so the end effector moves <= step between checks; return
    (contact anywhere, the dense joint path, its end-effector path)."""
    dense_q, dense_ee = [], []
    world.set_q(q_path[0])
    prev_ee = world.ee_position()
    dense_q.append(q_path[0])
    dense_ee.append(prev_ee)
    contact = arm_in_contact(world)
    for a, b in zip(q_path[:-1], q_path[1:], strict=True):
        world.set_q(b)
        travel = np.linalg.norm(world.ee_position() - prev_ee)
        n = max(1, int(np.ceil(travel / step)))
        for s in np.linspace(0, 1, n + 1)[1:]:
            q = a + s * (b - a)
            world.set_q(q)
            contact = contact or arm_in_contact(world)
            dense_q.append(q)
            dense_ee.append(world.ee_position())
        prev_ee = dense_ee[-1]
    return contact, np.array(dense_q), np.array(dense_ee)


def _metrics(ee, clear, goal, contact, cfg: Config, wall: float, solved: bool = True):
    cost = path_cost(ee, clear, goal, contact, cfg)
    success = cost.success and solved
    return np.array(
        [
            success,
            cost.contact,
            cost.goal_distance,
            cost.path_length,
            float(np.min(clear)),
            cost.smoothness,
            cost.J,
            wall,
        ],
        float,
    )


def run_gains(world: SimWorld, rec: SceneRecord, gains: np.ndarray, cfg: Config) -> MethodRun:
    r = run_rollout(world, rec.primitives, rec.voxels, rec.start_q, rec.goal, gains, cfg)
    fine_contact, _, ee = recheck_contact(world, r.q)
    return MethodRun(
        _metrics(r.ee, r.clearance, rec.goal, r.contact or fine_contact, cfg, r.wall_time), r.ee
    )


def run_rrt(world: SimWorld, rec: SceneRecord, cfg: Config, time_limit: float) -> MethodRun:
    q_goal = world.inverse_kinematics(rec.goal, rec.start_q)
    res = plan_rrt_connect(world, rec.start_q, q_goal, time_limit=time_limit)
    contact, _, ee = recheck_contact(world, res.q)
    return MethodRun(
        _metrics(
            ee, clearance(ee, rec.primitives), rec.goal, contact, cfg, res.wall_time, res.solved
        ),
        ee,
    )


def evaluate(
    scenes: str | Path,
    gain_methods: dict[str, object],
    cfg: Config,
    out: str | Path,
    rrt_time_limit: float = 2.0,
    command: str = "",
    progress: bool = False,
) -> dict[str, np.ndarray]:
    """Evaluate every method on every scene. gain_methods: name -> gains (36,) or a callable
    (SceneRecord) -> gains. Writes results.h5, report.md and plots into `out`."""
    out = prepare_out(out)
    names = [*gain_methods, "rrt-connect"]
    table = {m: [] for m in names}
    examples: list[tuple[SceneRecord, dict[str, np.ndarray]]] = []
    results_path = out / "results.h5"
    if results_path.exists():
        results_path.unlink()  # a report is rebuilt whole, never resumed
    header = {
        "config": config_to_yaml(cfg),
        "methods": json.dumps(names),
        "metrics": json.dumps(METRICS),
        "scenes_file": str(scenes),
    }
    with (
        ScenesFile(scenes) as sf,
        SimWorld() as world,
        RecordWriter(results_path, RESULTS_KIND, RESULTS_SCHEMA, header) as writer,
    ):
        _warm_up(world, sf.read(sf.indices[0]), cfg)
        for k in tqdm(sf.indices, desc="evaluating", unit="scene", disable=not progress):
            rec = sf.read(k)
            world.set_obstacles(rec.primitives)
            runs = {}
            for name, spec in gain_methods.items():
                gains = spec(rec) if callable(spec) else spec
                runs[name] = run_gains(world, rec, np.asarray(gains, float), cfg)
            runs["rrt-connect"] = run_rrt(world, rec, cfg, rrt_time_limit)
            for name, run in runs.items():
                table[name].append(run.metrics)
            writer.write(
                k, {name.replace(" ", "_"): run.metrics for name, run in runs.items()}, {"index": k}
            )
            if len(examples) < 3:
                examples.append((rec, {name: run.ee for name, run in runs.items()}))
    arrays = {m: np.array(v) for m, v in table.items()}
    (out / "report.md").write_text(report_markdown(arrays, len(sf.indices), command))
    from cfplan.plots import plot_evaluation

    plot_evaluation(out, arrays, METRICS, examples)
    return arrays


def _warm_up(world: SimWorld, rec: SceneRecord, cfg: Config) -> None:
    """One untimed rollout, so no method's wall time includes loading compiled kernels."""
    world.set_obstacles(rec.primitives)
    run_rollout(
        world, rec.primitives, rec.voxels, rec.start_q, rec.goal, default_gains(cfg.planner), cfg
    )


def report_markdown(arrays: dict[str, np.ndarray], n_scenes: int, command: str) -> str:
    col = {m: i for i, m in enumerate(METRICS)}
    lines = [
        "# cfplan evaluation",
        "",
        f"{n_scenes} held-out scenes. Made by: `{command}`" if command else f"{n_scenes} scenes.",
        "",
        "Success: no contact (re-checked every <= 1 cm of end-effector travel) and final "
        "distance <= 0.03 m. Medians over scenes unless marked.",
        "",
        "| method | success | contact | final dist [m] | path length [m] | min clearance [m] "
        "| smoothness | J | wall time p50 [s] | wall time p90 [s] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, a in arrays.items():
        med = np.median(a, axis=0)
        lines.append(
            f"| {name} | {a[:, col['success']].mean():.0%} | {a[:, col['contact']].mean():.0%} "
            f"| {med[col['final_distance']]:.3f} | {med[col['path_length']]:.3f} "
            f"| {med[col['min_clearance']]:.3f} | {med[col['smoothness']]:.2e} "
            f"| {med[col['J']]:.3f} | {med[col['wall_time']]:.3f} "
            f"| {np.percentile(a[:, col['wall_time']], 90):.3f} |"
        )
    lines += ["", "Plots: `success.png`, `cost.png`, `examples.png`.", ""]
    return "\n".join(lines)


def mean_label_gains(predictor) -> np.ndarray:
    """The mean training label in the normalised (log) space: the geometric mean."""
    return predictor.normaliser.decode(np.zeros((1, 36)))[0]


def default_method(cfg: Config) -> np.ndarray:
    return default_gains(cfg.planner)
