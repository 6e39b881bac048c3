"""The Python API for robot programs: plan from a depth image, no simulator, no files.

    planner = DepthPlanner.load()                      # the shipped model; or model=, gains=
    camera = read_camera("camera.yaml")
    plan = planner.plan(read_depth("depth.png", camera), camera, goal, start_q)

One depth image in, the robot masked out, perception (seen, free and unseen space), gains
(learned or given), PMAF trajectories with the voxel spheres as the only obstacles, each
checked for the whole arm and re-timed for the robot. `cfplan plan --depth` is this module
plus file reading and writing (stages/plan_depth.py)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from cfplan.baselines.rrt import check_guide_available, guide_policy, map_guide
from cfplan.config import BoxRegion, Config
from cfplan.constants import DEFAULT_CANDIDATES, MAX_CANDIDATES
from cfplan.core.validate import finite_vector, joint_configuration
from cfplan.errors import CfplanError
from cfplan.perception.depth import Perception, perceive
from cfplan.perception.robot_mask import robot_mask, see
from cfplan.perception.visibility import VisibilityMap
from cfplan.robot.arm import KinematicArm
from cfplan.robot.distance import (
    CHECK_STEP,
    FAR,
    PathCheck,
    UnseenExposure,
    VoxelGrid,
    check_path,
)
from cfplan.robot.kinematics import base_clearance
from cfplan.robot.panda import PLAN_Q_LOWER, PLAN_Q_UPPER
from cfplan.robot.timing import (
    JointLimits,
    Trajectory,
    limit_problem,
    output_rate,
    retime,
)
from cfplan.sim.rollout import Rollout
from cfplan.sim.verify import PICKS, verify_candidates
from cfplan.storage.camera import CameraFile, checked_depth
from cfplan.storage.gains import load_gains

MAX_SEED = 2**63 - 1
GainsFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
# The model trained on the committed mixed-family dataset (models/CARD.md): what plan
# --depth and DepthPlanner use when given neither a model nor gains.
ASSETS = Path(__file__).resolve().parent / "assets"
SHIPPED_MODEL = ASSETS / "cfplan_mixed.npz"
# Two depth images with their camera and task files (scripts/tools/make_examples.py).
EXAMPLES = ASSETS / "examples"


def check_goal(goal: np.ndarray, voxels: np.ndarray, ws: BoxRegion) -> None:
    """CfplanError if the goal lies outside what perception keeps (ws) or inside a voxel."""
    if np.any(goal < np.asarray(ws.lo)) or np.any(goal > np.asarray(ws.hi)):
        lo = ", ".join(f"{v:.2f}" for v in ws.lo)
        hi = ", ".join(f"{v:.2f}" for v in ws.hi)
        raise CfplanError(
            f"goal {goal.tolist()} lies outside the perceived workspace [{lo}]..[{hi}], where "
            "obstacles are not seen; if it is reachable, widen perception.workspace"
        )
    if base_clearance(goal) <= 0:
        raise CfplanError(
            f"goal {goal.tolist()} lies inside the robot's own base or first link, which no "
            "joint motion moves away"
        )
    if len(voxels):
        gap = np.linalg.norm(voxels[:, :3] - goal, axis=1) - voxels[:, 3]
        if gap.min() <= 0:
            raise CfplanError(f"goal {goal.tolist()} lies inside an obstacle voxel")


def check_choices(seed, candidates, pick) -> None:
    """CfplanError unless seed is in 0..2^63-1, candidates None or 1..MAX_CANDIDATES and
    pick one of PICKS (the CLI's option names, for the API's caller too)."""
    if not _integer_in(seed, 0, MAX_SEED):
        raise CfplanError(f"--seed must be an integer in 0..2^63-1, got {seed!r}")
    if candidates is not None and not _integer_in(candidates, 1, MAX_CANDIDATES):
        raise CfplanError(f"--candidates must be between 1 and {MAX_CANDIDATES}, got {candidates}")
    if pick not in PICKS:
        raise CfplanError(f"--pick must be one of {', '.join(PICKS)}, got {pick!r}")


def _integer_in(value, lo: int, hi: int) -> bool:
    integer = isinstance(value, int | np.integer) and not isinstance(value, bool)
    return integer and lo <= value <= hi


def check_coverage(n_seen: int, n_pixels: int, min_share: float) -> None:
    """CfplanError if too few pixels show the workspace: planning would treat what the
    camera failed to measure as an empty world."""
    if n_seen < min_share * n_pixels:
        raise CfplanError(
            f"the depth image shows the workspace in {n_seen} of {n_pixels} pixels "
            f"({n_seen / n_pixels:.1%}), fewer than perception.min_valid_share = "
            f"{min_share:.1%}: a camera that measured almost nothing is no empty world"
        )


def check_start(start_q: np.ndarray, grid: VoxelGrid, fine: bool = True) -> None:
    """CfplanError if the arm's sphere model at start_q overlaps the perceived voxels (the
    final check's test: fine, as verify.fine_arm_check)."""
    start = check_path(start_q[None], grid, fine=fine)
    if start.contact:
        depth_cm = -start.clearance_min * 100
        raise CfplanError(
            f"--start-q puts the arm in collision with the perceived scene "
            f"({start.first_contact_body} overlaps a voxel by {depth_cm:.1f} cm; the sphere "
            "model is conservative); give the robot's joint angles at the time of the image"
        )


@dataclass(frozen=True)
class DepthPlan:
    """A trajectory planned from one depth image, with its safety check.

    rollout: the trajectory (t, q, ee); voxels (V, 4): the perceived obstacles; check: the
    arm's sphere model along the whole path (every control step and between them, no
    sphere moving more than 1 cm between checks) against those voxels; exposure: how far
    the arm passes through space the camera did not see; success: the goal was reached,
    no arm sphere touched a voxel and (verify.unseen refuse) the arm kept to seen space
    within verify.unseen_tolerance."""

    rollout: Rollout
    gains: np.ndarray
    voxels: np.ndarray
    check: PathCheck
    timings: dict
    success_distance: float  # m, cost.success_distance of the config planned with
    # Every candidate verified (the returned one among them): J, reached, arm contact.
    candidates: tuple[dict, ...] = ()
    exposure: UnseenExposure | None = None
    unseen_tolerance: float | None = None  # None: unseen space counts as free (verify.unseen)
    unseen_share: float = 0.0  # of the workspace's cells, no ray reached
    # what the robot is sent: the path re-timed (robot.timing), checked again as re-timed
    trajectory: Trajectory | None = None
    retimed_check: PathCheck | None = None
    not_executable: str = ""  # why the robot could not run it ('' if it can)
    guide: str = "never"  # verify.guide as it ran: never, fallback or always

    @property
    def success(self) -> bool:
        return self.reached and not self.arm_contact and not self.unverified and self.executable

    @property
    def executable(self) -> bool:
        return self.trajectory is not None and not self.not_executable

    @property
    def unverified(self) -> bool:
        """Clear of what the camera saw, but through more unseen space than is allowed."""
        e, tol = self.exposure, self.unseen_tolerance
        return e is not None and tol is not None and e.exceeds(tol)

    @property
    def reached(self) -> bool:
        """The goal counts as reached as everywhere in cfplan: final distance within
        cost.success_distance (the rollout stops earlier, at rollout.stop_distance)."""
        return self.rollout.cost.goal_distance <= self.success_distance

    @property
    def arm_contact(self) -> bool:
        again = self.retimed_check is not None and self.retimed_check.contact
        return self.check.contact or self.rollout.contact or again

    def first_contact_time(self) -> float | None:
        c = self.check
        if not c.contact:
            return None
        t = self.rollout.t
        step = c.first_contact_step
        after = t[min(step + 1, len(t) - 1)]
        return float(t[step] + c.first_contact_fraction * (after - t[step]))

    def summary(self) -> dict:
        """summary.json: the rollout's figures, then the whole-arm check."""
        out = self.rollout.summary()
        out.update(
            {
                "success": self.success,
                "reached": self.reached,
                "contact": self.arm_contact,
                "arm_contact": self.arm_contact,
                "arm_clearance_min": self.check.clearance_min,
                "arm_clearance_note": (
                    "sphere model of every link, hand and finger against the perceived voxel "
                    f"spheres, checked densely (<= {CHECK_STEP * 100:.0f} cm of sphere motion "
                    "between checks); where a link's coarse spheres touch, its fine ones "
                    "decide (verify.fine_arm_check); clearances beyond "
                    f"{FAR} m are reported as {FAR}"
                ),
                "first_contact_time_s": self.first_contact_time(),
                "first_contact_link": self.check.first_contact_body or None,
                "executable": self.executable,
                "not_executable": self.not_executable or None,
                "trajectory": None if self.trajectory is None else self.trajectory.summary(),
                "trajectory_note": (
                    "trajectory.csv: the verified path re-timed rest to rest within the "
                    "datasheet's velocity, acceleration and jerk limits x robot.limit_scale "
                    "(robot.timing); limit ratios from finite differences at 1 kHz against "
                    "the datasheet's limits (the robot stops above 1)"
                ),
                "unverified": self.unverified,
                "unseen_depth_max": None if self.exposure is None else self.exposure.depth_max,
                "unseen_time": None if self.exposure is None else self.exposure.time,
                "unseen_deepest_link": None
                if self.exposure is None
                else (self.exposure.body_at_max or None),
                "unseen_tolerance": self.unseen_tolerance,
                "unseen_share": self.unseen_share,
                "candidates": list(self.candidates),
                "guide": self.guide,
                "timings": self.timings,
            }
        )
        return out

    def verdict(self) -> str:
        if self.arm_contact:
            when = self.first_contact_time()
            where = self.check.first_contact_body or "an arm link"
            at = f" at t = {when:.2f} s" if when is not None else ""
            return f"unsafe: {where} touches the perceived scene{at}"
        if not self.reached:
            return "goal not reached"
        if not self.executable:
            return f"not executable: {self.not_executable}"
        if self.unverified:
            e = self.exposure
            return (
                f"unverified: {e.body_at_max} passes {e.depth_max:.2f} m through space the "
                f"camera did not see at t = {e.t_at_max:.1f} s"
            )
        if self.exposure is not None and self.exposure.depth_max > 0:
            return (
                "reached the goal, no arm contact with what the camera saw (the arm passes "
                f"at most {self.exposure.depth_max:.2f} m into unseen space)"
            )
        return "reached the goal, no arm contact"


@dataclass(frozen=True, kw_only=True)
class PlanRequest:
    """What one plan from a depth image asks for, as the CLI and the Python API build it:
    goal (3,) m and start_q (7,) rad in the base frame (start_q None: robot.home_q); seed of
    the random agents; candidates: gain vectors to verify (None: DEFAULT_CANDIDATES with a
    model, 1 with fixed gains); pick: which safe one ("first" in the model's order, or the
    "cheapest"); rate: samples per second of the returned trajectory (None: the planner's
    own, 1 / rollout.control_dt; 1000 for libfranka)."""

    goal: Sequence[float] | np.ndarray
    start_q: Sequence[float] | np.ndarray | None = None
    seed: int = 0
    candidates: int | None = None
    pick: str = "first"
    rate: float | None = None


@dataclass(frozen=True)
class KnownScene:
    """What a caller already knows of the scene (a closed loop's living map, fused over
    many frames): voxels (V, 4) and the seen/free/unseen map, planned and checked against
    in place of one image's own (that image still gives the model its points)."""

    voxels: np.ndarray
    visibility: VisibilityMap


@dataclass(frozen=True)
class _Scene:
    """What perception made of one image: the seen map, the voxel grid, the arm's start."""

    seen: Perception
    visibility: VisibilityMap
    grid: VoxelGrid
    start_ee: np.ndarray


def plan_from_depth(
    depth: np.ndarray,
    camera: CameraFile,
    request: PlanRequest,
    gains_fn: GainsFn,
    cfg: Config,
    known: KnownScene | None = None,
) -> DepthPlan:
    """Plan from one depth image (H, W) metres as `request` asks; the chosen path is re-timed
    within the datasheet limits x robot.limit_scale and checked again as re-timed.
    gains_fn(points (2500, 3), task (6,)) -> gains (36,); with candidates K > 1 and a source
    that proposes several (`candidates_of`), up to K gain vectors are planned and checked,
    and the chosen one (see sim.verify) is returned, else the cheapest plan. No simulator:
    the arm is the numba model (robot.arm.KinematicArm), the voxels the only geometry.
    known: obstacles and a seen/unseen map to plan and check against instead of the
    image's (KnownScene). Writes nothing."""
    goal = finite_vector(request.goal, 3, "--goal")
    q0 = cfg.robot.home_q if request.start_q is None else request.start_q
    start_q = joint_configuration(q0, PLAN_Q_LOWER, PLAN_Q_UPPER)
    depth = checked_depth(depth, camera)
    check_choices(request.seed, request.candidates, request.pick)
    check_guide_available(cfg)
    rate = output_rate(request.rate, cfg.rollout.control_dt)
    timings: dict[str, float] = {}
    scene = _perceived(depth, camera, start_q, goal, cfg, request.seed, timings, known)
    t0 = time.perf_counter()
    k = resolve_candidates(request.candidates, gains_fn)
    task = np.concatenate([scene.start_ee, goal])
    options = candidates_of(gains_fn, scene.seen.points, task, k)
    timings["gains_s"] = time.perf_counter() - t0
    best, tried = verify_candidates(
        options, scene.seen.voxels, start_q, goal, cfg, request.seed, scene.grid,
        request.pick, scene.visibility,
        map_guide(scene.grid, scene.visibility, start_q, goal, cfg, timings),
    )  # fmt: skip
    timings["planning_s"] = sum(v.rollout.wall_time for v in tried)
    timings["check_s"] = sum(v.check_seconds for v in tried)
    chosen = tried[best]
    return DepthPlan(
        chosen.rollout,
        chosen.gains,
        scene.seen.voxels,
        chosen.check,
        timings,
        cfg.cost.success_distance,
        _candidate_table(tried) if len(options) > 1 or any(v.guided for v in tried) else (),
        chosen.exposure,
        cfg.verify.unseen_tolerance if cfg.verify.unseen == "refuse" else None,
        scene.visibility.unseen_share(),
        *retimed_for_robot(chosen.rollout, scene.grid, cfg, rate, timings),
        guide_policy(cfg),
    )


def _perceived(
    depth, camera, start_q, goal, cfg: Config, seed: int, timings: dict, known=None
) -> _Scene:
    """The robot masked at start_q, the voxels and the seen/free/unseen map of the image
    (known's where given); CfplanError where the image shows too little, or the goal or
    start sits in the scene."""
    world = KinematicArm()
    t0 = time.perf_counter()
    arm_pixels = robot_mask(camera, start_q, depth)
    world.set_q(start_q)
    start_ee = world.ee_position()
    rng = np.random.default_rng(seed)
    try:
        seen = perceive(
            depth, camera.K, camera.base_T_camera, cfg.perception, rng, ~arm_pixels, goal
        )
    except ValueError as exc:
        raise CfplanError(f"perception failed: {exc}") from None
    timings["perception_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if known is None:
        visibility = see(depth, arm_pixels, camera, start_q, cfg)
    else:
        seen, visibility = replace(seen, voxels=known.voxels), known.visibility
    timings["visibility_s"] = time.perf_counter() - t0
    check_coverage(seen.n_cloud, depth.size, cfg.perception.min_valid_share)
    check_goal(goal, seen.voxels, cfg.perception.workspace)
    # The voxels are the only geometry known here: the planner and the controller see
    # them, and the arm's sphere model is checked against them.
    grid = VoxelGrid.build(seen.voxels)
    check_start(start_q, grid, cfg.verify.fine_arm_check)
    return _Scene(seen, visibility, grid, start_ee)


def _candidate_table(tried) -> tuple[dict, ...]:
    return tuple(
        {
            "J": v.rollout.cost.J,
            "safe_success": v.safe_success,
            "arm_contact": v.check.contact,
            "gave_way": v.rollout.stalled,  # stalled with another candidate behind it
            "guided": v.guided,  # it followed the guide (verify.guide)
            "guide_path": v.guide_path,  # the guide's own path, where following it failed
        }
        for v in tried
    )


def retimed_for_robot(
    rollout: Rollout, grid: VoxelGrid, cfg: Config, rate: float, timings: dict
) -> tuple[Trajectory, PathCheck, str]:
    """The path re-timed for the robot (robot.timing), its whole-arm check as re-timed
    (the spline between the waypoints is checked too), and why the robot could not run it
    ('' if it can: within the datasheet's position, velocity, acceleration and jerk
    limits)."""
    t0 = time.perf_counter()
    trajectory = retime(rollout.q, rollout.t, JointLimits.datasheet(cfg.robot.limit_scale), rate)
    timings["timing_s"] = time.perf_counter() - t0
    step = max(1, int(trajectory.rate / 100))  # every 10 ms; check_path densifies between
    recheck = check_path(np.vstack([trajectory.q[::step], trajectory.q[-1:]]), grid)
    return trajectory, recheck, limit_problem(trajectory)


def resolve_candidates(candidates: int | None, gains_fn) -> int:
    """The K to plan with: as given, else DEFAULT_CANDIDATES for a source that proposes
    candidates (a model) and 1 for fixed gains."""
    if candidates is not None:
        return candidates
    return DEFAULT_CANDIDATES if hasattr(gains_fn, "candidates") else 1


def candidates_of(gains_fn, points: np.ndarray, task: np.ndarray, k: int) -> list[np.ndarray]:
    """k gain vectors (36,) from a source with a `candidates(points, task, k)` method (a
    trained model), or the one vector of a plain gains function."""
    if k > 1 and hasattr(gains_fn, "candidates"):
        return [np.asarray(g, float) for g in gains_fn.candidates(points, task, k)]
    return [np.asarray(gains_fn(points, task), float)]




def default_model(model: Path | None, gains: str | None) -> Path | None:
    """The model to plan with: the one given, else (no gains given either) the shipped
    model; None where fixed gains plan. A missing shipped model is a broken install."""
    if model is not None or gains is not None:
        return model
    if not SHIPPED_MODEL.exists():
        raise CfplanError(
            f"the shipped model {SHIPPED_MODEL} is missing (reinstall cfplan)"
            ", or give --model or --gains default"
        )
    return SHIPPED_MODEL


def gains_source(model: Path | None, gains: str | None, cfg: Config) -> GainsFn:
    gains = "default" if gains is None else gains
    if model is not None:
        if gains != "default":
            raise CfplanError("give either --model or --gains, not both")
        from cfplan.learn.models import load_model

        return load_model(model)  # callable, and proposes candidates
    if gains.endswith((".h5", ".hdf5")):
        raise CfplanError(
            "--gains: a labels file holds the gains of its own scenes, not of this image; "
            "give 'default', a gains YAML or --model"
        )
    return fixed_gains(load_gains(gains, cfg.planner))


class FixedGains:
    """A gains source that gives the same vector (36,) for every image and task (a class,
    not a closure: the closed loop hands its source to a worker process)."""

    def __init__(self, gains: np.ndarray):
        self.gains = np.asarray(gains, float)

    def __call__(self, points: np.ndarray, task: np.ndarray) -> np.ndarray:
        return self.gains


def fixed_gains(gains: np.ndarray) -> GainsFn:
    """A gains source that gives the same vector (36,) for every image and task."""
    return FixedGains(gains)


class DepthPlanner:
    """The Python API for robot programs: load once, then plan from depth images.

        planner = DepthPlanner.load(model="model.pt")        # or gains="g.yaml"
        camera = read_camera("camera.yaml")
        plan = planner.plan(read_depth("depth.png", camera), camera, goal, start_q)
        if plan.success:
            send(plan.rollout.t, plan.rollout.q)              # checked for the whole arm

    Keeps the model, the config and the compiled kernels between plans; starts no
    simulator and writes no file. plan() returns a DepthPlan (trajectory, whole-arm check,
    timings)."""

    def __init__(self, gains_fn: GainsFn, cfg: Config):
        self.gains_fn, self.cfg = gains_fn, cfg

    @staticmethod
    def load(
        model: str | Path | None = None, gains: str | None = None, config: Config | None = None
    ) -> DepthPlanner:
        """From a checkpoint (model), a gain vector (gains: 'default' or a gains YAML), or
        with neither the shipped model (models/CARD.md)."""
        from cfplan.config import Config, load_config

        if config is not None and not isinstance(config, Config):
            raise CfplanError(
                f"config must be a cfplan.Config (cfplan.load_config), got {type(config).__name__}"
            )
        cfg = config if config is not None else load_config()
        model = default_model(Path(model) if model else None, gains)
        return DepthPlanner(gains_source(model, gains, cfg), cfg)

    def plan(
        self,
        depth: np.ndarray,
        camera: CameraFile,
        goal,
        start_q=None,
        seed: int = 0,
        candidates: int | None = None,
        pick: str = "first",
        rate: float | None = None,
    ) -> DepthPlan:
        """Plan to goal (3,) from start_q (7,; robot.home_q if None) in the scene the depth
        image (H, W) metres shows; with a model and candidates K > 1, up to K verified gain
        vectors and the one `pick` chooses ("cheapest" safe, or "first" safe); candidates
        None: DEFAULT_CANDIDATES with a model, 1 with fixed gains (see PlanRequest)."""
        request = PlanRequest(
            goal=goal, start_q=start_q, seed=seed, candidates=candidates, pick=pick, rate=rate
        )
        return plan_from_depth(depth, camera, request, self.gains_fn, self.cfg)

    def close(self) -> None:
        """Nothing to release (kept so that `with DepthPlanner.load(...)` reads naturally)."""

    def __enter__(self) -> DepthPlanner:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
