"""evaluate's methods: which gain sources a run compares (default, learned, learned+verify,
bank+verify, mean label, best fixed, fixed per family, oracle, rrt) and how each is built
from the files given (a model, fixed gains, labels, per-family tuned vectors)."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np

from cfplan.baselines.rrt import check_guide_available, map_guide
from cfplan.config import Config
from cfplan.constants import DEFAULT_CANDIDATES
from cfplan.errors import CfplanError
from cfplan.evaluation.report import ORACLE
from cfplan.perception.robot_mask import robot_mask, see
from cfplan.planner.gains import default_gains
from cfplan.robot.distance import VoxelGrid
from cfplan.sim.rollout import Rollout
from cfplan.sim.verify import verify_candidates
from cfplan.storage.camera import CameraFile
from cfplan.storage.gains import load_gains
from cfplan.storage.labels import LabelsFile
from cfplan.storage.scenes import SceneRecord, ScenesFile

GainSource = Callable[[SceneRecord], np.ndarray]


METHOD_NAMES = (
    "default",
    "learned",
    "learned+verify",
    "learned+verify+guide",
    "bank+verify",
    "mean label",
    "best fixed",
    "fixed per family",
    "oracle",
    "rrt",
    "closed-loop",
    "rrt-perceived",
    "rrt-replan",
)
# the methods that need --model
MODEL_METHODS = (
    "learned", "learned+verify", "learned+verify+guide", "bank+verify", "mean label",
    "closed-loop",
)  # fmt: skip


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
        "learned+verify+guide": (have_model, "--model"),
        "bank+verify": (have_model, "--model"),
        "mean label": (have_model, "--model"),
        "best fixed": (have_fixed, "--fixed"),
        "fixed per family": (have_family_fixed, "--fixed-family"),
        "oracle": (have_labels, "--labels"),
        "closed-loop": (have_model, "--model"),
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
    candidates: int = DEFAULT_CANDIDATES,
    pick: str = "cheapest",
    family_fixed: Path | None = None,
    rrt_iterations: int | None = None,
) -> dict[str, np.ndarray | GainSource | Verified | ClosedLoop]:
    """The gain methods among `names`: name -> a gain vector (36,), a function of the scene
    or a Verified choice. rrt_iterations: RRT-Connect's budget (None:
    verify.guide_iterations for the perceived row, the guide's budget;
    verify.loop_guide_iterations for the replanning loop, whose ticks wait on it). Files
    opened here are closed by `stack`."""
    sources: dict[str, np.ndarray | GainSource | Verified | ClosedLoop] = {}
    predictor = None
    if set(MODEL_METHODS) & set(names):
        from cfplan.learn.models import load_model

        predictor = load_model(model)
    for name in names:
        if name == "default":
            sources[name] = default_gains(cfg.planner)
        elif name == "learned":
            sources[name] = _learned(predictor)
        elif name in ("learned+verify", "bank+verify"):
            propose = _proposals(predictor, candidates, with_prediction=name == "learned+verify")
            label = f"K={candidates}" + (", first safe" if pick == "first" else "")
            sources[f"{name} ({label})"] = Verified(propose, with_guide(cfg, "never"), pick)
        elif name == "learned+verify+guide":
            propose = _proposals(predictor, candidates, with_prediction=True)
            label = f"K={candidates}" + (", first safe" if pick == "first" else "")
            guided = with_guide(cfg, "fallback")
            sources[f"learned+verify ({label}) + guide"] = Verified(propose, guided, pick)
        elif name == "mean label":
            sources[name] = predictor.mean_label()
        elif name == "best fixed":
            sources[name] = load_gains(str(fixed), cfg.planner)
        elif name == "fixed per family":
            sources[name] = _per_family(family_fixed, scenes, cfg)
        elif name == "closed-loop":
            sources[name] = ClosedLoop(predictor, cfg)
        elif name == "rrt-perceived":
            budget = cfg.verify.guide_iterations if rrt_iterations is None else rrt_iterations
            sources["rrt-connect (perceived)"] = PerceivedRRT(budget)
        elif name == "rrt-replan":
            budget = cfg.verify.loop_guide_iterations if rrt_iterations is None else rrt_iterations
            sources["rrt-connect (re-planned on the map)"] = _replanning(cfg, budget)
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
        check_guide_available(cfg)
        self.propose, self.cfg, self.pick = propose, cfg, pick

    def __call__(self, rec: SceneRecord) -> tuple[Rollout | None, float, bool]:
        """(the plan or None, seconds, refused for unseen space)."""
        t0 = time.perf_counter()
        visibility = scene_visibility(rec, self.cfg)
        grid = VoxelGrid.build(rec.voxels)
        best, tried = verify_candidates(
            self.propose(rec),
            rec.voxels,
            rec.start_q,
            rec.goal,
            self.cfg,
            grid=grid,
            pick=self.pick,
            visibility=visibility,
            guide=map_guide(grid, visibility, rec.start_q, rec.goal, self.cfg),
        )
        seconds = time.perf_counter() - t0
        chosen = tried[best]
        return (chosen.rollout if chosen.safe_success else None), seconds, chosen.unverified


class ClosedLoop:
    """A closed loop (control.reactive's interface) driven in the simulator as a robot
    program drives it: every planning period a depth frame rendered from the scene's camera
    with the arm where it is, one step, the commanded targets executed (evaluation.judge).
    The reactive planner with gains_fn, or make_loop's loop (baselines.replan)."""

    def __init__(self, gains_fn, cfg: Config, make_loop=None):
        self.gains_fn, self.cfg = gains_fn, cfg
        self._make_loop = make_loop

    def make_loop(self):
        if self._make_loop is not None:
            return self._make_loop()
        from cfplan.control.reactive import ReactivePlanner
        from cfplan.control.replanning import lockstep

        return ReactivePlanner(self.gains_fn, lockstep(self.cfg))  # frames faster than real


class PerceivedRRT:
    """RRT-Connect planned against what the scene's camera saw (baselines.rrt: the arm's
    sphere model against the perceived voxels and the unseen space, the goal pose by IK on
    that model), judged on the true scene like the verified methods."""

    def __init__(self, iterations: int):
        self.iterations = iterations


def with_guide(cfg: Config, policy: str) -> Config:
    """cfg with verify.guide `policy` (never or fallback), or always where so configured: the
    rows with and without the guide do not depend on the config's default."""
    if policy != "never" and cfg.verify.guide == "always":
        return cfg
    return replace(cfg, verify=replace(cfg.verify, guide=policy))


def _replanning(cfg: Config, iterations: int) -> ClosedLoop:
    from cfplan.baselines.replan import ReplanningRRT

    return ClosedLoop(None, cfg, lambda: ReplanningRRT(cfg, iterations))


def scene_visibility(rec: SceneRecord, cfg: Config):
    """What the scene's camera saw (perception.visibility), the robot masked as plan --depth
    masks it: the verified methods judge unseen space as plan --depth does."""
    height, width = rec.depth.shape
    camera = CameraFile(width, height, rec.intrinsics, 0.001, rec.base_T_camera)
    depth = np.asarray(rec.depth, np.float32)
    return see(depth, robot_mask(camera, rec.start_q, depth), camera, rec.start_q, cfg)


def _learned(predictor) -> GainSource:
    def predict(rec: SceneRecord) -> np.ndarray:
        return predictor.predict(rec.points, np.concatenate([rec.start_ee, rec.goal]))

    return predict
