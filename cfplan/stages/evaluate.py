"""evaluate: gain methods (default, learned, mean label, best fixed, per-scene oracle) and
OMPL's RRT-Connect on held-out scenes.

Every method's joint path is re-checked for contact at <= 1 cm of end-effector travel per
check with the same PyBullet checker, so a planner that steps over an obstacle between two
samples is caught. A method may refuse (an unsolved RRT-Connect; a verified method none of
whose candidates is safe against the perceived voxels): the robot then stays at the start,
a failure without contact (`plan --depth` exits 1 there: the path is not to be run). The report
(results.h5, report.md, plots) is built whole under temporary names and replaces an earlier
report only once it is complete."""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cfplan.config import Config, config_to_yaml
from cfplan.constants import DEFAULT_CANDIDATES, MAX_CANDIDATES
from cfplan.errors import CfplanError
from cfplan.evaluation.judge import (
    refused,
    run_closed_loop,
    run_gains,
    run_planned,
    run_rrt,
    run_rrt_perceived,
    warm_up,
)
from cfplan.evaluation.methods import (
    ClosedLoop,
    GainSource,
    PerceivedRRT,
    Verified,
    gain_sources,
    parse_methods,
)
from cfplan.evaluation.report import report_markdown
from cfplan.scenes.generate import mover_box
from cfplan.sim.verify import PICKS
from cfplan.sim.world import SimWorld
from cfplan.storage.atomic import atomic_write_text
from cfplan.storage.guard import FOLDER, check_output
from cfplan.storage.results import METRICS, ResultsWriter
from cfplan.storage.run_outputs import output_folder
from cfplan.storage.scenes import SceneRecord, ScenesFile

REPORT_FILES = ("report.md", "results.h5", "success.png", "cost.png", "examples.png")





















@dataclass(frozen=True, kw_only=True)
class EvaluateRequest:
    """What `evaluate` is asked: the held-out scenes, the report folder (out), the methods
    (comma-separated METHOD_NAMES; None: every method whose input is given), their inputs
    (model, fixed gains, labels, family_fixed: a folder of per-family tuned vectors),
    RRT-Connect's time limit, K and the pick of the verified methods, and the command line
    the report names."""

    scenes: Path
    out: Path
    methods: str | None = None
    model: Path | None = None
    fixed: Path | None = None
    labels: Path | None = None
    family_fixed: Path | None = None
    # None: verify.guide_iterations (the guide's budget), for rrt-replan
    # verify.loop_guide_iterations
    rrt_iterations: int | None = None
    candidates: int = DEFAULT_CANDIDATES
    pick: str = "cheapest"
    command: str = ""
    progress: bool = False


def run(request: EvaluateRequest, cfg: Config) -> dict[str, dict[str, np.ndarray]]:
    """The evaluate command: resolve the methods, evaluate, write the report into out."""
    r = request
    inputs = {"--scenes": r.scenes, "--model": r.model, "--fixed": r.fixed, "--labels": r.labels}
    inputs["--fixed-family"] = r.family_fixed
    check_output(Path(r.out), FOLDER, inputs, REPORT_FILES)
    given = (r.model is not None, r.fixed is not None, r.labels is not None, bool(r.family_fixed))
    names = parse_methods(r.methods, *given)
    if not 1 <= r.candidates <= MAX_CANDIDATES:
        limit = f"between 1 and {MAX_CANDIDATES}"
        raise CfplanError(f"--candidates must be {limit}, got {r.candidates}")
    if r.pick not in PICKS:
        raise CfplanError(f"--pick must be one of {', '.join(PICKS)}, got {r.pick!r}")
    rrt_budget = cfg.verify.guide_iterations if r.rrt_iterations is None else r.rrt_iterations
    with contextlib.ExitStack() as stack:
        sources = gain_sources(
            names, cfg, Path(r.scenes), r.model, r.fixed, r.labels, stack, r.candidates, r.pick,
            r.family_fixed, r.rrt_iterations,
        )  # fmt: skip
        rrt = rrt_budget if "rrt" in names else None
        return evaluate(Path(r.scenes), sources, cfg, r.out, rrt, r.command, r.progress)


def evaluate(
    scenes: str | Path,
    gain_methods: dict[str, np.ndarray | GainSource | Verified],
    cfg: Config,
    out: str | Path,
    rrt_iterations: int | None = None,
    command: str = "",
    progress: bool = False,
) -> dict[str, dict[str, np.ndarray]]:
    """Evaluate every method on every scene (RRT-Connect on the true scene too, with that
    budget, unless rrt_iterations is None).
    Returns method -> metric -> values (S,); writes results.h5, report.md and plots."""
    names = [*gain_methods] + (["rrt-connect"] if rrt_iterations is not None else [])
    table: dict[str, list[dict[str, float]]] = {m: [] for m in names}
    families: list[str] = []
    motions: list[str] = []
    examples: list[tuple[SceneRecord, dict[str, np.ndarray]]] = []
    with ScenesFile(scenes) as sf:
        if not sf.indices:
            raise CfplanError(f"{scenes} holds no scenes to evaluate")
        header = {"config": config_to_yaml(cfg), "scenes_file": str(scenes)}
        with (
            output_folder(out) as out,
            SimWorld() as world,
            ResultsWriter(out / "results.h5", names, header) as writer,
        ):
            radius = cfg.perception.voxel_radius  # as plan --depth would perceive the scene
            warm_up(world, sf.read(sf.indices[0]).with_voxel_radius(radius), cfg)
            for k in tqdm(sf.indices, desc="evaluating", unit="scene", disable=not progress):
                rec = sf.read(k).with_voxel_radius(radius)
                world.set_obstacles(rec.primitives)
                if rec.mover is not None:  # where it starts; judge moves it in time
                    world.add_mover(mover_box(rec.mover, 0.0))
                runs = {}
                for name, spec in gain_methods.items():
                    if isinstance(spec, ClosedLoop):
                        runs[name] = run_closed_loop(world, rec, spec, cfg)
                        continue
                    if isinstance(spec, PerceivedRRT):
                        runs[name] = run_rrt_perceived(world, rec, spec, cfg)
                        continue
                    if isinstance(spec, Verified):
                        planned, seconds, unseen = spec(rec)
                        runs[name] = (
                            refused(world, rec, cfg, seconds, unseen)
                            if planned is None
                            else run_planned(world, rec, planned, cfg, seconds)
                        )
                        continue
                    gains = spec(rec) if callable(spec) else spec
                    runs[name] = run_gains(world, rec, np.asarray(gains, float), cfg)
                if rrt_iterations is not None:
                    runs["rrt-connect"] = run_rrt(world, rec, cfg, rrt_iterations)
                for name, r in runs.items():
                    table[name].append(r.metrics)
                families.append(rec.family)
                attrs = {
                    "index": k,
                    "family": rec.family,
                    "straight_blocked": rec.straight_blocked,
                    "goal_clearance": rec.goal_clearance,
                    "motion": rec.mover.kind if rec.mover is not None else "none",
                }
                motions.append(attrs["motion"])
                writer.write(k, {name: r.metrics for name, r in runs.items()}, attrs)
                shown = {e[0].family for e in examples}
                if len(examples) < 3 or (rec.family not in shown and len(examples) < 6):
                    examples.append((rec, {name: r.ee for name, r in runs.items()}))
    arrays = {
        m: {k: np.array([row[k] for row in rows]) for k in METRICS} for m, rows in table.items()
    }
    family = np.array(families)
    report = report_markdown(arrays, family, command, np.array(motions))
    atomic_write_text(out / "report.md", report)
    from cfplan.viz.plots import plot_evaluation

    plot_evaluation(out, arrays, family, examples)
    return arrays
















