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
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cfplan.baselines.rrt import plan_rrt_connect
from cfplan.config import Config, config_to_yaml
from cfplan.core.geometry import clearance
from cfplan.core.stats import paired_bootstrap
from cfplan.errors import CfplanError
from cfplan.planner.gains import default_gains
from cfplan.robot.camera_view import robot_mask, see
from cfplan.robot.panda import COMMAND_RATE
from cfplan.robot.timing import JointLimits, limit_problem, retime
from cfplan.sim.check import arm_clearance_along, judged_rollout, recheck_contact
from cfplan.sim.rollout import Rollout, path_cost, run_rollout
from cfplan.sim.verify import PICKS, verify_candidates
from cfplan.sim.world import SimWorld
from cfplan.storage.atomic import atomic_write_text
from cfplan.storage.camera import CameraFile
from cfplan.storage.gains import load_gains
from cfplan.storage.guard import FOLDER, check_output
from cfplan.storage.labels import LabelsFile
from cfplan.storage.results import METRICS, ResultsWriter
from cfplan.storage.run_outputs import output_folder
from cfplan.storage.scenes import SceneRecord, ScenesFile

REPORT_FILES = ("report.md", "results.h5", "success.png", "cost.png", "examples.png")

GainSource = Callable[[SceneRecord], np.ndarray]
METHOD_NAMES = (
    "default",
    "learned",
    "learned+verify",
    "bank+verify",
    "mean label",
    "best fixed",
    "fixed per family",
    "oracle",
    "rrt",
)


@dataclass(frozen=True)
class MethodRun:
    metrics: dict[str, float]  # one value per name in METRICS
    ee: np.ndarray  # (T, 3) end-effector path


def parse_methods(
    text: str | None,
    have_model: bool,
    have_fixed: bool,
    have_labels: bool,
    have_family_fixed: bool = False,
):
    """The methods to run, from --methods (comma-separated METHOD_NAMES) or, when it is
    not given, every method whose input was given (plus default and rrt)."""
    if text is None:
        wanted = ["default"]
        wanted += ["learned", "mean label"] if have_model else []
        wanted += ["best fixed"] if have_fixed else []
        wanted += ["fixed per family"] if have_family_fixed else []
        wanted += ["oracle"] if have_labels else []
        return [*wanted, "rrt"]
    wanted = [m.strip() for m in text.split(",") if m.strip()]
    unknown = [m for m in wanted if m not in METHOD_NAMES]
    if unknown or not wanted:
        raise CfplanError(
            f"--methods: unknown method '{unknown[0] if unknown else text}' "
            f"(known: {', '.join(METHOD_NAMES)})"
        )
    needs = {
        "learned": (have_model, "--model"),
        "learned+verify": (have_model, "--model"),
        "bank+verify": (have_model, "--model"),
        "mean label": (have_model, "--model"),
        "best fixed": (have_fixed, "--fixed"),
        "fixed per family": (have_family_fixed, "--fixed-family"),
        "oracle": (have_labels, "--labels"),
    }
    for m in wanted:
        if m in needs and not needs[m][0]:
            raise CfplanError(f"--methods {m} needs {needs[m][1]}")
    return list(dict.fromkeys(wanted))


def gain_sources(
    names: list[str],
    cfg: Config,
    scenes: Path,
    model: Path | None,
    fixed: Path | None,
    labels: Path | None,
    stack: contextlib.ExitStack,
    candidates: int = 8,
    pick: str = "cheapest",
    family_fixed: Path | None = None,
) -> dict[str, np.ndarray | GainSource | Verified]:
    """The gain methods among `names`: name -> a gain vector (36,), a function of the scene
    or a Verified choice.
    Files opened here are closed by `stack`."""
    sources: dict[str, np.ndarray | GainSource | Verified] = {}
    predictor = None
    if {"learned", "mean label", "learned+verify", "bank+verify"} & set(names):
        from cfplan.learn.predictor import load_model

        predictor = load_model(model)
    for name in names:
        if name == "default":
            sources[name] = default_gains(cfg.planner)
        elif name == "learned":
            sources[name] = _learned(predictor)
        elif name in ("learned+verify", "bank+verify"):
            propose = _proposals(predictor, candidates, with_prediction=name == "learned+verify")
            label = f"K={candidates}" + (", first safe" if pick == "first" else "")
            sources[f"{name} ({label})"] = Verified(propose, cfg, pick)
        elif name == "mean label":
            sources[name] = predictor.mean_label()
        elif name == "best fixed":
            sources[name] = load_gains(str(fixed), cfg.planner)
        elif name == "fixed per family":
            sources[name] = _per_family(family_fixed, scenes, cfg)
        elif name == "oracle":
            lf = stack.enter_context(LabelsFile(labels))
            with ScenesFile(scenes) as sf:
                lf.check_scenes(sf.fingerprint, scenes)
            sources[ORACLE] = _labelled(lf)
    return sources


def _labelled(labels: LabelsFile) -> GainSource:
    def read(rec: SceneRecord) -> np.ndarray:
        return labels.read(rec.index).gains

    return read


def _proposals(predictor, k: int, with_prediction: bool):
    """The k candidates of a scene: the model's (its prediction, then its bank), or the
    bank's k most typical labels alone (the mean label where a bank runs short)."""

    def propose(rec: SceneRecord) -> list[np.ndarray]:
        task = np.concatenate([rec.start_ee, rec.goal])
        if with_prediction:
            return predictor.candidates(rec.points, task, k)
        bank = list(predictor.bank[:k])
        return bank if bank else [predictor.mean_label()]

    return propose


def _per_family(folder: Path, scenes: Path, cfg: Config) -> GainSource:
    """Each scene's family's tuned vector, FOLDER/<family>.yaml (`cfplan tune-fixed
    --family`); every family of the scenes must have one (checked before any rollout)."""
    with ScenesFile(scenes) as sf:
        families = sorted({sf.read(k).family for k in sf.indices})
    gains = {}
    for family in families:
        path = Path(folder) / f"{family}.yaml"
        if not path.exists():
            raise CfplanError(
                f"--fixed-family: {path} is missing (cfplan tune-fixed --family {family})"
            )
        gains[family] = load_gains(str(path), cfg.planner)

    def read(rec: SceneRecord) -> np.ndarray:
        return gains[rec.family]

    return read


class Verified:
    """The plan a robot would run: each candidate is planned and checked against the
    scene's perceived voxels only (sim.verify, as `plan --depth --candidates`); the true
    scene judges the chosen plan's joint path afterwards (run_planned). None where no
    candidate is safe: the method refuses."""

    def __init__(self, propose, cfg: Config, pick: str = "cheapest"):
        self.propose, self.cfg, self.pick = propose, cfg, pick

    def __call__(self, rec: SceneRecord) -> tuple[Rollout | None, float, bool]:
        """(the plan or None, seconds, refused for unseen space)."""
        t0 = time.perf_counter()
        visibility = scene_visibility(rec, self.cfg)
        best, tried = verify_candidates(
            self.propose(rec),
            rec.voxels,
            rec.start_q,
            rec.goal,
            self.cfg,
            pick=self.pick,
            visibility=visibility,
        )
        seconds = time.perf_counter() - t0
        chosen = tried[best]
        return (chosen.rollout if chosen.safe_success else None), seconds, chosen.unverified


def scene_visibility(rec: SceneRecord, cfg: Config):
    """What the scene's camera saw (core.visibility), the robot masked as plan --depth
    masks it: the verified methods judge unseen space as plan --depth does."""
    height, width = rec.depth.shape
    camera = CameraFile(width, height, rec.intrinsics, 0.001, rec.base_T_camera)
    depth = np.asarray(rec.depth, np.float32)
    return see(depth, robot_mask(camera, rec.start_q, depth), camera, rec.start_q, cfg)


def _learned(predictor) -> GainSource:
    def predict(rec: SceneRecord) -> np.ndarray:
        return predictor.predict(rec.points, np.concatenate([rec.start_ee, rec.goal]))

    return predict


def run(
    scenes: str | Path,
    cfg: Config,
    out: str | Path,
    methods: str | None = None,
    model: Path | None = None,
    fixed: Path | None = None,
    labels: Path | None = None,
    rrt_time_limit: float = 2.0,
    command: str = "",
    progress: bool = False,
    candidates: int = 8,
    pick: str = "cheapest",
    family_fixed: Path | None = None,
) -> dict[str, dict[str, np.ndarray]]:
    """The evaluate command: resolve the methods, evaluate, write the report into `out`.
    candidates, pick: K of the verified methods and which safe one they keep; family_fixed:
    the folder of per-family tuned vectors."""
    scenes = Path(scenes)
    inputs = {"--scenes": scenes, "--model": model, "--fixed": fixed, "--labels": labels}
    inputs["--fixed-family"] = family_fixed
    check_output(Path(out), FOLDER, inputs, REPORT_FILES)
    names = parse_methods(
        methods, model is not None, fixed is not None, labels is not None, bool(family_fixed)
    )
    with contextlib.ExitStack() as stack:
        if not 1 <= candidates <= 64:
            raise CfplanError(f"--candidates must be between 1 and 64, got {candidates}")
        if pick not in PICKS:
            raise CfplanError(f"--pick must be one of {', '.join(PICKS)}, got {pick!r}")
        sources = gain_sources(
            names, cfg, scenes, model, fixed, labels, stack, candidates, pick, family_fixed
        )
        return evaluate(
            scenes,
            sources,
            cfg,
            out,
            rrt_time_limit if "rrt" in names else None,
            command,
            progress,
        )


def _metrics(
    ee,
    clear,
    arm,
    goal,
    contact,
    cfg: Config,
    wall: float,
    solved: bool = True,
    claimed: bool | None = None,
    unseen_refused: bool = False,
):
    """claimed: whether the method's own check called the path safe (None: no such check)."""
    cost = path_cost(ee, clear, goal, contact, cfg)
    values = (
        cost.success and solved,
        not solved,
        cost.contact,
        cost.goal_distance,
        cost.path_length,
        float(np.min(clear)),
        arm,
        cost.smoothness,
        cost.J,
        wall,
        math.nan if claimed is None else claimed and cost.contact,
        unseen_refused,
    )
    return dict(zip(METRICS[: len(values)], (float(v) for v in values), strict=True))


def run_gains(world: SimWorld, rec: SceneRecord, gains: np.ndarray, cfg: Config) -> MethodRun:
    """The rollout of gains on the true scene (the planner on the robot, stopped by a
    contact), densely re-checked."""
    r = judged_rollout(world, rec, gains, cfg)
    arm = arm_clearance_along(world, r.q)
    metrics = _metrics(r.ee, r.clearance, arm, rec.goal, r.contact, cfg, r.wall_time)
    return MethodRun(metrics | _timed(r.q, r.t, cfg), r.ee)


def run_planned(
    world: SimWorld, rec: SceneRecord, r: Rollout, cfg: Config, wall: float
) -> MethodRun:
    """A plan made against the perceived voxels (a verified method's), judged as a robot
    would run what `plan --depth` hands it: its own joint path, re-checked densely on the
    true scene (not a new rollout there, which could part from the verified path)."""
    contact, _, _ = recheck_contact(world, r.q)
    return _judged(world, rec, r.q, r.ee, contact, cfg, wall, True, claimed=True)


def refused(
    world: SimWorld, rec: SceneRecord, cfg: Config, wall: float, unseen: bool = False
) -> MethodRun:
    """No path handed on: the robot stays at the start (a failure, with no contact).
    unseen: refused for space the camera did not see (a path clear of what it saw)."""
    start = np.asarray(rec.start_q, float)[None]
    contact, _, ee = recheck_contact(world, start)
    return _judged(world, rec, start, ee, contact, cfg, wall, False, False, unseen)


def run_rrt(world: SimWorld, rec: SceneRecord, cfg: Config, time_limit: float) -> MethodRun:
    res = plan_rrt_connect(world, rec.start_q, rec.goal_q, time_limit=time_limit)
    return run_joint_path(world, rec, res.q, cfg, res.wall_time, res.solved)


def run_joint_path(
    world: SimWorld, rec: SceneRecord, q: np.ndarray, cfg: Config, wall: float, solved: bool
) -> MethodRun:
    """A joint path (T, 7) judged on the true scene: densely re-checked for contact."""
    contact, _, ee = recheck_contact(world, q)
    return _judged(world, rec, q, ee, contact, cfg, wall, solved)


def _judged(
    world, rec, q, ee, contact: bool, cfg, wall: float, solved: bool, claimed=None, unseen=False
):
    """The metrics of a joint path q (T, 7) with its end-effector path ee (N, 3)."""
    arm = arm_clearance_along(world, q)
    clear = clearance(ee, rec.primitives)
    metrics = _metrics(ee, clear, arm, rec.goal, contact, cfg, wall, solved, claimed, unseen)
    return MethodRun(metrics | _timed(q, None, cfg), ee)


RRT_STEP = 0.02  # rad: a sampled path's straight segments, densified before the spline


def _timed(q: np.ndarray, t: np.ndarray | None, cfg: Config) -> dict[str, float]:
    """within_limits and duration of the joint path q (T, 7) re-timed as plan --depth
    re-times it; t None: a path of straight segments (RRT-Connect's), densified so that
    the spline through it keeps to them."""
    if t is None:
        q = _densified(np.asarray(q, float), RRT_STEP)
        t = np.arange(len(q), dtype=float)
    trajectory = retime(q, t, JointLimits.datasheet(cfg.robot.limit_scale), COMMAND_RATE)
    return {"within_limits": float(not limit_problem(trajectory)), "duration": trajectory.duration}


def _densified(q: np.ndarray, step: float) -> np.ndarray:
    out = [q[:1]]
    for a, b in zip(q[:-1], q[1:], strict=True):
        n = max(1, int(np.ceil(np.abs(b - a).max() / step)))
        out.append(a + np.linspace(0, 1, n + 1)[1:, None] * (b - a))
    return np.vstack(out)


def evaluate(
    scenes: str | Path,
    gain_methods: dict[str, np.ndarray | GainSource | Verified],
    cfg: Config,
    out: str | Path,
    rrt_time_limit: float | None = 2.0,
    command: str = "",
    progress: bool = False,
) -> dict[str, dict[str, np.ndarray]]:
    """Evaluate every method on every scene (RRT-Connect too unless rrt_time_limit is None).
    Returns method -> metric -> values (S,); writes results.h5, report.md and plots."""
    names = [*gain_methods] + (["rrt-connect"] if rrt_time_limit is not None else [])
    table: dict[str, list[dict[str, float]]] = {m: [] for m in names}
    families: list[str] = []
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
            _warm_up(world, sf.read(sf.indices[0]).with_voxel_radius(radius), cfg)
            for k in tqdm(sf.indices, desc="evaluating", unit="scene", disable=not progress):
                rec = sf.read(k).with_voxel_radius(radius)
                world.set_obstacles(rec.primitives)
                runs = {}
                for name, spec in gain_methods.items():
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
                if rrt_time_limit is not None:
                    runs["rrt-connect"] = run_rrt(world, rec, cfg, rrt_time_limit)
                for name, r in runs.items():
                    table[name].append(r.metrics)
                families.append(rec.family)
                attrs = {
                    "index": k,
                    "family": rec.family,
                    "straight_blocked": rec.straight_blocked,
                    "goal_clearance": rec.goal_clearance,
                }
                writer.write(k, {name: r.metrics for name, r in runs.items()}, attrs)
                shown = {e[0].family for e in examples}
                if len(examples) < 3 or (rec.family not in shown and len(examples) < 6):
                    examples.append((rec, {name: r.ee for name, r in runs.items()}))
    arrays = {
        m: {k: np.array([row[k] for row in rows]) for k in METRICS} for m, rows in table.items()
    }
    family = np.array(families)
    atomic_write_text(out / "report.md", report_markdown(arrays, family, command))
    from cfplan.viz.plots import plot_evaluation

    plot_evaluation(out, arrays, family, examples)
    return arrays


def _warm_up(world: SimWorld, rec: SceneRecord, cfg: Config) -> None:
    """One untimed rollout, so no method's wall time includes loading compiled kernels."""
    world.set_obstacles(rec.primitives)
    run_rollout(
        world, rec.primitives, rec.voxels, rec.start_q, rec.goal, default_gains(cfg.planner), cfg
    )


def family_groups(family: np.ndarray) -> dict[str, np.ndarray]:
    """'all' and, when the scenes hold more than one family, each family: name -> mask (S,)."""
    groups = {"all": np.ones(len(family), bool)}
    names = sorted(set(family.tolist()))
    if len(names) > 1:
        groups.update({name: family == name for name in names})
    return groups


LEARNED_RIVALS = ("default", "best fixed", "fixed per family", "mean label")
ORACLE = "oracle (per-scene HEBO)"


def report_markdown(
    arrays: dict[str, dict[str, np.ndarray]], family: np.ndarray, command: str
) -> str:
    """The report: one table over all scenes, then success by family and one table per
    family. family: (S,) the family of each scene."""
    n_scenes = len(family)
    names, counts = np.unique(family, return_counts=True)
    kinds = ", ".join(f"{n} {name}" for name, n in zip(names, counts, strict=True))
    made = f" Made by: `{command}`" if command else ""
    lines = [
        "# cfplan evaluation",
        "",
        f"{n_scenes} held-out scenes ({kinds}).{made}",
        "",
        "Success: no contact (re-checked every <= 1 cm of end-effector travel) and final "
        "distance <= 0.03 m. Refused: the method handed on no path (RRT-Connect unsolved; "
        "a verified method with no candidate safe against the perceived voxels), so the "
        "robot stays at the start: a failure without contact. Medians over scenes unless "
        "marked. Clearance: end effector to the true primitives; arm clearance: every link "
        "mesh to them (PyBullet), the smallest along each path. Wall time of a verified "
        "method: every candidate it planned and checked. False successes: paths the "
        "method's own check called safe (a verified method: against what the camera saw) "
        "that touch the true scene; '-' for methods rolled out on the true scene, which "
        "make no such claim. Unseen refused: refused because every path clear of what was "
        "seen passes through space the camera did not see (verify.unseen). Within limits: "
        "the method's joint path re-timed for the robot (robot.timing, the datasheet's "
        "limits x robot.limit_scale) passes the 1 kHz finite-difference test; duration: its "
        "time rest to rest.",
        "",
    ]
    groups = family_groups(family)
    if len(groups) > 1:
        lines += ["## Success by family", "", _success_matrix(arrays, groups), ""]
    if "default" in arrays and len(arrays) > 1:
        lines += [
            "## Success against the default gains",
            "",
            "Success of each method minus that of the default gains on the same scenes "
            "(percentage points), "
            "with a paired bootstrap 95 % interval (2,000 resamples of the scenes, seed 0).",
            "",
            _difference_table(arrays, groups),
            "",
        ]
    rivals = [b for b in LEARNED_RIVALS if b in arrays]
    if "learned" in arrays and rivals:
        lines += [
            "## Learned (K = 1) against the baselines",
            "",
            "Success of the learned gains minus that of each baseline on the same scenes "
            "(percentage points, paired bootstrap 95 % interval as above).",
            "",
            _difference_table(arrays, groups, "learned", rivals),
            "",
        ]
    if ORACLE in arrays and rivals:
        lines += [
            "## The oracle against the same baselines",
            "",
            "What one prediction could gain at best by predicting each scene's HEBO label: "
            "the oracle's success minus each baseline's, as above.",
            "",
            _difference_table(arrays, groups, ORACLE, rivals),
            "",
        ]
    verified = [name for name in arrays if "+verify" in name]
    fixed = [b for b in rivals if b != "default"]  # the default: in the table above
    if verified and fixed:
        lines += [
            "## Verified candidates against the fixed baselines",
            "",
            "Success of each verified method minus that of each fixed baseline, as above.",
            "",
            _difference_table(arrays, groups, verified, fixed),
            "",
        ]
    for group, mask in groups.items():
        title = "All scenes" if group == "all" else f"Family: {group}"
        lines += [f"## {title} ({int(mask.sum())})", "", _method_table(arrays, mask), ""]
    lines += ["Plots: `success.png`, `cost.png`, `examples.png`.", ""]
    return "\n".join(lines)


def _difference_table(
    arrays: dict,
    groups: dict[str, np.ndarray],
    method: str | list | None = None,
    bases=("default",),
) -> str:
    """Rows of success differences: every method against the first base (method None), or
    `method` (one name or a list) against each base."""
    head = "| method | " + " | ".join(f"{g} ({int(m.sum())})" for g, m in groups.items()) + " |"
    lines = [head, "| --- |" + " --- |" * len(groups)]
    if method is None:
        pairs = [(name, bases[0], name) for name in arrays if name != bases[0]]
    else:
        chosen = [method] if isinstance(method, str) else method
        pairs = [(m, base, f"{m} - {base}") for m in chosen for base in bases]
    for name, base, label in pairs:
        cells = []
        for mask in groups.values():
            mean, lo, hi = paired_bootstrap(
                arrays[name]["success"][mask], arrays[base]["success"][mask]
            )
            cells.append(f"{mean * 100:+.0f} [{lo * 100:+.0f}, {hi * 100:+.0f}]")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _success_matrix(arrays: dict, groups: dict[str, np.ndarray]) -> str:
    head = "| method | " + " | ".join(f"{g} ({int(m.sum())})" for g, m in groups.items()) + " |"
    lines = [head, "| --- |" + " --- |" * len(groups)]
    for name, a in arrays.items():
        cells = [f"{a['success'][m].mean():.0%}" for m in groups.values()]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _false_successes(values: np.ndarray) -> str:
    """'n (share)' of the paths the method called safe that touch the true scene; '-' for a
    method that makes no such claim."""
    if np.all(np.isnan(values)):
        return "-"
    n = int(np.nansum(values))
    return f"{n} ({n / len(values):.0%})"


def _method_table(arrays: dict, mask: np.ndarray) -> str:
    lines = [
        "| method | success | refused | unseen refused | contact | false successes "
        "| final dist [m] | path length [m] | min clearance [m] "
        "| arm clearance p50 [m] | arm clearance min [m] | smoothness | J "
        "| wall time p50 [s] | wall time p90 [s] | within limits | duration p50 [s] |",
        "| --- " * 17 + "|",
    ]
    for name, full in arrays.items():
        a = {k: v[mask] for k, v in full.items()}
        med = {k: float(np.median(v)) for k, v in a.items()}
        lines.append(
            f"| {name} | {a['success'].mean():.0%} | {a['refused'].mean():.0%} "
            f"| {a['unseen_refused'].mean():.0%} | {a['contact'].mean():.0%} "
            f"| {_false_successes(a['false_success'])} "
            f"| {med['final_distance']:.3f} | {med['path_length']:.3f} "
            f"| {med['min_clearance']:.3f} | {med['arm_clearance']:.3f} "
            f"| {a['arm_clearance'].min():.3f} | {med['smoothness']:.2e} "
            f"| {med['J']:.3f} | {med['wall_time']:.3f} "
            f"| {np.percentile(a['wall_time'], 90):.3f} "
            f"| {a['within_limits'].mean():.0%} | {med['duration']:.2f} |"
        )
    return "\n".join(lines)
