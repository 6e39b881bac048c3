"""The command line: parse, load the config, call stages.X.run, map outcomes to exit codes.

Exit codes: 0 success; 1 ran but did not succeed (goal missed, unsafe plan); 2 user error
(one line on stderr, never a traceback).
"""

from __future__ import annotations

import atexit
import contextlib
import functools
import os
import shlex
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from cfplan.core import first_compile
from cfplan.errors import CfplanError

if TYPE_CHECKING:  # the config loads numpy: imported by the commands that use it
    from cfplan.config import Config
    from cfplan.stages.plan_depth import PlanDepthRequest

EXIT_OK, EXIT_FAILED, EXIT_USER_ERROR = 0, 1, 2
MAX_SEED = 2**63 - 1  # seeds live in int64 (numpy generators, HDF5 attributes)

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Learning-based collision-free motion planning with circular fields (Franka Panda).",
    pretty_exceptions_enable=False,
)

ConfigOpt = Annotated[
    Path | None, typer.Option("--config", "-c", help="YAML config (default: built-in defaults).")
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option("--set", help="Override one config key: section.key=value (repeatable)."),
]
WorkersOpt = Annotated[int, typer.Option("--workers", help="Parallel worker processes.", min=1)]


def _config(path: Path | None, overrides: list[str] | None, **options):
    """The typed config: defaults, then the YAML file, then --set, then named options."""
    from cfplan.config import load_config

    extra = [f"{key}={value}" for key, value in options.items() if value is not None]
    return load_config(path, [*(overrides or []), *extra])


@app.command("gen-scenes")
def gen_scenes(
    n: Annotated[int, typer.Option("--n", help="Number of scenes (indices 0..n-1).")],
    out: Annotated[Path, typer.Option("--out", help="Scenes file to write (resumed if present).")],
    seed: Annotated[
        int,
        typer.Option(
            "--seed", help="Root seed; scene k depends on it and k only.", min=0, max=MAX_SEED
        ),
    ] = 0,
    family: Annotated[
        str | None,
        typer.Option(
            "--family",
            help="paper (default), shelf, cubby, cage, bin, table, boards, crate or mixed "
            "(weights in scenes.mixed); sets scenes.family.",
        ),
    ] = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Generate randomized scenes (the paper's clutter or workcells) with depth images,
    point clouds and voxels."""
    from cfplan.stages import gen_scenes as stage

    cfg = _config(config, set_, **{"scenes.family": family})
    made, present = stage.run(cfg, n, seed, out, progress=True)
    typer.echo(f"wrote {made} scenes to {out} ({present} were already there)")


@app.command("show-scene")
def show_scene(
    scenes: Annotated[Path, typer.Argument(help="Scenes file.")],
    index: Annotated[int, typer.Option("--index", help="Scene index.")] = 0,
    out: Annotated[Path, typer.Option("--out", help="PNG to write.")] = Path("scene.png"),
) -> None:
    """Draw one scene: rendered view, depth image, voxels, start and goal."""
    from cfplan.stages import show_scene as stage

    typer.echo(f"wrote {stage.run(scenes, index, out)}")


@app.command("label")
def label(
    scenes: Annotated[Path, typer.Option("--scenes", help="Scenes file to label.")],
    out: Annotated[Path, typer.Option("--out", help="Labels file (resumed if present).")],
    evals: Annotated[int | None, typer.Option("--evals", help="Rollouts per scene.")] = None,
    batch: Annotated[int | None, typer.Option("--batch", help="Candidates per round.")] = None,
    workers: WorkersOpt = 1,
    backend: Annotated[str, typer.Option("--backend", help="local or dask.")] = "local",
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler, tcp://HOST:PORT.")
    ] = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Find per-scene gains with HEBO over PyBullet rollouts (the training labels)."""
    from cfplan.stages import label as stage

    cfg = _config(config, set_, **{"label.evals": evals, "label.batch": batch})
    from cfplan.label.run import LabelRequest

    ask = LabelRequest(
        scenes=scenes, out=out, workers=workers, backend=backend, scheduler=scheduler, progress=True
    )
    s = stage.run(ask, cfg)
    n = s.labelled
    typer.echo(
        f"labelled {n} scenes ({s.already} already in {out}); {s.success}/{n} best-gain "
        f"successes vs {s.default_success}/{n} with default gains; {s.wall_seconds:.1f} s"
    )


@app.command("label-bank")
def label_bank(
    scenes: Annotated[Path, typer.Option("--scenes", help="Scenes file.")],
    model: Annotated[Path, typer.Option("--model", help="Model whose bank is measured.")],
    out: Annotated[Path, typer.Option("--out", help="Outcomes file (resumed if present).")],
    workers: WorkersOpt = 1,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Roll every bank vector of a model out on every scene: the choice target's labels."""
    from cfplan.stages import label_bank as stage

    cfg = _config(config, set_)
    ask = stage.LabelBankRequest(
        scenes=scenes, model=model, out=out, workers=workers, progress=True
    )
    s = stage.run(ask, cfg)
    shares = ", ".join(f"{x:.0%}" for x in s.success)
    typer.echo(
        f"measured {s.measured} scenes ({s.already} already in {out}); success per bank "
        f"vector {shares}; any vector {s.any_success:.0%}; {s.wall_seconds:.1f} s"
    )


@app.command("train")
def train(
    scenes: Annotated[Path, typer.Option("--scenes", help="Scenes file.")],
    labels: Annotated[
        Path,
        typer.Option(
            "--labels",
            help="Labels file of those scenes (train.target=choice: their outcomes file, "
            "cfplan label-bank).",
        ),
    ],
    out: Annotated[
        Path, typer.Option("--out", help="Best checkpoint (the last: STEM.last.SUFFIX).")
    ],
    epochs: Annotated[int | None, typer.Option("--epochs", help="Maximum epochs.")] = None,
    batch: Annotated[int | None, typer.Option("--batch", help="Batch size.")] = None,
    device: Annotated[str, typer.Option("--device", help="cpu, cuda or auto.")] = "auto",
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Train PointNet++ to predict the 36 gains from a scene's points and task."""
    from cfplan.learn.report import format_metrics
    from cfplan.stages import train as stage

    cfg = _config(config, set_, **{"train.epochs": epochs, "train.batch": batch})
    ask = stage.TrainRequest(scenes=scenes, labels=labels, out=out, device=device, progress=True)
    report = stage.run(ask, cfg)
    if report.is_main:  # under torchrun, rank 0 reports
        typer.echo(format_metrics(report.metrics))
        typer.echo(
            f"best epoch {report.best_epoch + 1} of {report.epochs_run} (val loss "
            f"{report.best_val:.4f}), {report.seconds_per_epoch:.1f} s/epoch; wrote {out}"
        )


@app.command("export-model")
def export_model(
    model: Annotated[Path, typer.Option("--model", help="Trained checkpoint (cfplan train).")],
    out: Annotated[Path, typer.Option("--out", help="Portable model to write (.npz).")],
) -> None:
    """Export a checkpoint to a portable model: plan --depth and DepthPlanner load it
    without torch, and it predicts the same gains (checked before it is written)."""
    from cfplan.stages import export_model as stage

    gap = stage.run(model, out)
    typer.echo(f"wrote {out} (largest log-gain difference to {model}: {gap:.1e})")


@app.command("tune-fixed")
def tune_fixed_cmd(
    scenes: Annotated[Path, typer.Option("--scenes", help="Training scenes.")],
    out: Annotated[Path, typer.Option("--out", help="Gains YAML (reused if up to date).")],
    evals: Annotated[int | None, typer.Option("--evals", help="Evaluations.")] = None,
    batch: Annotated[int | None, typer.Option("--batch", help="Candidates per round.")] = None,
    workers: WorkersOpt = 1,
    family: Annotated[
        str | None, typer.Option("--family", help="Tune on this family's scenes only.")
    ] = None,
    max_scenes: Annotated[
        int | None, typer.Option("--max-scenes", help="Tune on the first N (of the family).")
    ] = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Tune one gain vector for all scenes (HEBO on mean J): the best fixed baseline."""
    from cfplan.stages import tune_fixed as stage

    cfg = _config(config, set_, **{"label.evals": evals, "label.batch": batch})
    ask = stage.TuneFixedRequest(
        scenes=scenes, out=out, workers=workers, family=family, max_scenes=max_scenes
    )
    _, reused = stage.run(ask, cfg)
    typer.echo(f"{'reused' if reused else 'wrote'} {out}")


@app.command("evaluate")
def evaluate_cmd(
    scenes: Annotated[Path, typer.Option("--scenes", help="Held-out test scenes.")],
    out: Annotated[Path, typer.Option("--out", help="Report folder.")],
    model: Annotated[
        Path | None, typer.Option("--model", help="Trained checkpoint: learned, mean label.")
    ] = None,
    fixed: Annotated[
        Path | None, typer.Option("--fixed", help="Best fixed gains (cfplan tune-fixed).")
    ] = None,
    labels: Annotated[
        Path | None, typer.Option("--labels", help="Labels of the test scenes: oracle row.")
    ] = None,
    methods: Annotated[
        str | None,
        typer.Option(
            "--methods",
            help="Comma-separated: default, learned, learned+verify, learned+verify+guide, "
            "bank+verify, mean label, best fixed, fixed per family, oracle, rrt, closed-loop, "
            "rrt-perceived, rrt-replan (default: every method whose input is given; the "
            "verified ones only when named).",
        ),
    ] = None,
    rrt_iterations: Annotated[
        int | None,
        typer.Option(
            "--rrt-iterations",
            help="RRT-Connect's budget in iterations (default: verify.guide_iterations, the "
            "guide's; rrt-replan: verify.loop_guide_iterations).",
            min=1,
        ),
    ] = None,
    candidates: Annotated[
        int, typer.Option("--candidates", help="K of learned+verify and bank+verify.")
    ] = 8,
    pick: Annotated[
        str,
        typer.Option("--pick", help="Verified methods: keep the 'cheapest' or 'first' safe."),
    ] = "cheapest",
    fixed_family: Annotated[
        Path | None,
        typer.Option(
            "--fixed-family",
            help="Folder of FAMILY.yaml tuned per family (tune-fixed --family): that row.",
        ),
    ] = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Compare gain methods (default, learned, mean label, best fixed, oracle) and
    RRT-Connect on held-out scenes."""
    from cfplan.stages import evaluate as stage

    command = "cfplan " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    request = stage.EvaluateRequest(
        scenes=scenes, out=out, methods=methods, model=model, fixed=fixed, labels=labels,
        family_fixed=fixed_family, rrt_iterations=rrt_iterations, candidates=candidates, pick=pick,
        command=command, progress=True,
    )  # fmt: skip
    stage.run(request, _config(config, set_))
    typer.echo(f"wrote {out}/report.md, {out}/results.h5, success.png, cost.png, examples.png")


@app.command("report")
def report(
    folder: Annotated[Path, typer.Argument(help="An evaluate --out folder (with results.h5).")],
) -> None:
    """Write an evaluate folder's report.md again from its results.h5 with this version's
    tables, keeping the command that made the results."""
    from cfplan.stages import report as stage

    typer.echo(f"wrote {stage.run(folder)}")


@app.command("bank-fixed")
def bank_fixed(
    scenes: Annotated[Path, typer.Option(help="Training scenes file.")],
    outcomes: Annotated[Path, typer.Option(help="label-bank outcomes of those scenes.")],
    out: Annotated[Path, typer.Option(help="Output folder: best_bank.yaml, family/F.yaml.")],
) -> None:
    """The fixed baselines of a bank: its vector that succeeded on the most training scenes
    (for evaluate --fixed) and the best per family (for --fixed-family)."""
    from cfplan.stages import bank_fixed as stage

    choice = stage.run(scenes, outcomes, out)
    v, share = choice.overall
    typer.echo(f"{choice.n_scenes} scenes; best overall: vector {v} ({share:.0%})")
    for name, (k, fam_share) in choice.per_family.items():
        typer.echo(f"{name}: vector {k} ({fam_share:.0%})")
    typer.echo(f"wrote {out}/best_bank.yaml and {out}/family/")


@app.command("run")
def run_stream(
    stream: Annotated[
        Path, typer.Option("--stream", help="A recorded stream folder, or a ROS 2 bag folder.")
    ],
    out: Annotated[Path, typer.Option("--out", help="Output folder.")],
    goal: Annotated[
        tuple[float, float, float] | None,
        typer.Option("--goal", help="Goal X Y Z [m] (default: the stream's task.yaml)."),
    ] = None,
    model: Annotated[Path | None, typer.Option("--model", help="Trained checkpoint.")] = None,
    gains: Annotated[str | None, typer.Option("--gains", help="'default' or a gains YAML.")] = None,
    gif: Annotated[bool, typer.Option("--gif", help="Also map.gif: map, arm, path.")] = False,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """The closed loop on a recorded depth stream (camera.yaml, frames.csv with times,
    depth images and joint angles; or a ROS 2 bag with a depth image topic, its camera
    info, joint states and /tf_static, with --goal): commands.csv, trajectory.csv (every
    1 kHz sample sent) and summary.json (and map.gif with --gif); exit 1 unless the goal is
    reached by commands within the limits."""
    from cfplan.stages import run_stream as stage

    ask = stage.RunStreamRequest(
        stream=stream, out=out, goal=goal, model=model, gains=gains, gif=gif
    )
    result = stage.run(ask, _config(config, set_))
    p50, p99 = result.step_percentiles()
    typer.echo(
        f"{result.statuses[-1]} after {len(result.statuses)} frames; step p50 "
        f"{p50:.1f} ms, p99 {p99:.1f} ms; wrote "
        f"{out}/commands.csv, trajectory.csv, summary.json{', map.gif' if gif else ''}"
    )
    if result.limit_problem:
        typer.echo(f"not executable: {result.limit_problem}", err=True)
    if not result.reached or result.limit_problem:
        raise typer.Exit(EXIT_FAILED)


@app.command("check-trajectory")
def check_trajectory(
    trajectory: Annotated[Path, typer.Argument(help="A trajectory.csv (plan writes one).")],
) -> None:
    """Check a trajectory as a Panda would: datasheet position, velocity, acceleration and
    jerk limits by finite differences of its positions, at rest before and after; exit 1
    with the joint and the ratio when it breaks one."""
    from cfplan.stages import check_trajectory as stage

    c = stage.run(trajectory)
    worst = ", ".join(f"{k} {c.ratios[i].max():.2f}" for i, k in enumerate(stage.KINDS))
    if not c.ok:
        typer.echo(f"not executable: {c.problem}")
        raise typer.Exit(EXIT_FAILED)
    typer.echo(
        f"within the datasheet limits: {c.duration:.3f} s at {c.rate:g} Hz; worst ratio {worst}"
    )


RateOpt = Annotated[
    float | None,
    typer.Option(
        "--rate",
        help="Samples per second of trajectory.csv (1000 for libfranka) [default: the "
        "planner's own, 1 / rollout.control_dt].",
    ),
]
DepthCandidatesOpt = Annotated[
    int | None,
    typer.Option(
        "--candidates",
        help="--depth with a model: plan with up to K gain vectors (the prediction, "
        "then the model's bank) and check each [default: 8 with a model, 1 with --gains].",
    ),
]
DepthPickOpt = Annotated[
    str | None,
    typer.Option(
        "--pick",
        help="With --candidates: the 'first' safe one in the model's order (stops there), "
        "or the 'cheapest' safe plan of all K [default: first].",
    ),
]


@app.command("plan")
def plan(
    out: Annotated[Path, typer.Option("--out", help="Output folder.")],
    scenes: Annotated[Path | None, typer.Option("--scenes", help="Scenes file.")] = None,
    index: Annotated[int, typer.Option("--index", help="Scene index in --scenes.")] = 0,
    depth: Annotated[
        Path | None, typer.Option("--depth", help="Depth image: 16-bit PNG or float .npy.")
    ] = None,
    camera: Annotated[Path | None, typer.Option("--camera", help="Camera YAML.")] = None,
    goal: Annotated[
        tuple[float, float, float] | None, typer.Option("--goal", help="Goal X Y Z [m].")
    ] = None,
    start_q: Annotated[
        tuple[float, float, float, float, float, float, float] | None,
        typer.Option("--start-q", help="Start joint angles (7) [rad] (default: robot.home_q)."),
    ] = None,
    model: Annotated[Path | None, typer.Option("--model", help="Trained checkpoint.")] = None,
    gains: Annotated[
        str | None,
        typer.Option(
            "--gains",
            help="'default', a gains YAML, or a labels .h5 file (--scenes). --depth without "
            "--model or --gains plans with the shipped model (models/CARD.md).",
        ),
    ] = None,
    seed: Annotated[
        int, typer.Option("--seed", help="Seed of the random agents.", min=0, max=MAX_SEED)
    ] = 0,
    gif: Annotated[bool, typer.Option("--gif", help="Also write an animation.")] = False,
    rate: RateOpt = None,
    picture: Annotated[
        bool, typer.Option("--picture/--no-picture", help="Write trajectory.png (--depth).")
    ] = True,
    candidates: DepthCandidatesOpt = None,
    pick: DepthPickOpt = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Plan one trajectory: on a stored scene (--scenes) or from one depth image (--depth)."""
    cfg = _config(config, set_)
    if (scenes is None) == (depth is None):
        raise CfplanError("give either --scenes FILE or --depth IMAGE (with --camera and --goal)")
    if depth is None and (candidates is not None or pick is not None):
        raise CfplanError("--candidates and --pick apply to --depth")
    if depth is None:
        if model is not None:
            raise CfplanError("plan --scenes takes --gains, not --model")
        _plan_scene(scenes, index, gains or "default", cfg, out, seed, gif, rate)
        return
    if camera is None or goal is None:
        raise CfplanError("--depth needs --camera FILE and --goal X Y Z")
    from cfplan.api import PlanRequest
    from cfplan.stages.plan_depth import PlanDepthRequest

    ask = PlanRequest(
        goal=goal, start_q=start_q, seed=seed, candidates=candidates,
        pick="first" if pick is None else pick, rate=rate,
    )  # fmt: skip
    request = PlanDepthRequest(
        depth=depth, camera=camera, out=out, plan=ask, model=model, gains=gains, picture=picture
    )
    _plan_depth(request, cfg)


def _plan_depth(request: PlanDepthRequest, cfg: Config) -> None:
    from cfplan.stages import plan_depth as stage

    p = stage.run(request, cfg)
    t = p.timings
    png = ", trajectory.png" if request.picture else ""
    typer.echo(
        f"{p.verdict()}: final distance {p.rollout.cost.goal_distance:.3f} m, arm clearance "
        f"{p.check.clearance_min:.3f} m; perception {t['perception_s']:.2f} s, gains "
        f"{t['gains_s']:.3f} s, planning {t['planning_s']:.2f} s, check {t['check_s']:.3f} s;"
        f" {p.trajectory.duration:.2f} s at {p.trajectory.rate:g} Hz within "
        f"{p.trajectory.worst_ratio:.2f} x the datasheet limits;"
        f" wrote {request.out}/trajectory.csv, summary.json{png}"
    )
    if not p.success:
        raise typer.Exit(EXIT_FAILED)


def _plan_scene(scenes, index, gains, cfg: Config, out, seed, gif, rate) -> None:
    from cfplan.stages import plan_scene as stage

    ask = stage.PlanSceneRequest(
        scenes=scenes, out=out, index=index, gains=gains, seed=seed, gif=gif, rate=rate
    )
    p = stage.run(ask, cfg)
    r = p.rollout
    verdict = "success" if p.success else ("contact" if r.contact else "goal not reached")
    if r.cost.success and p.retimed_contact:
        verdict = "contact: the re-timed path touches the scene"
    if r.cost.success and p.not_executable:
        verdict = f"not executable: {p.not_executable}"
    typer.echo(
        f"{verdict}: final distance {r.cost.goal_distance:.3f} m, J = {r.cost.J:.3f}, "
        f"{r.t[-1]:.2f} s simulated in {r.wall_time:.2f} s; re-timed {p.trajectory.duration:.2f}"
        f" s at {p.trajectory.rate:g} Hz; wrote {out}/trajectory.csv, summary.json, "
        "trajectory.png"
    )
    if not p.success:
        raise typer.Exit(EXIT_FAILED)


COMPILING = (
    "note: compiling cfplan's kernels for this machine; the first run after an install or "
    "an update takes about a minute longer, later runs load them"
)


def tell_of_compiling(stream) -> None:
    """One line at a command's first kernel compile, for a person at a terminal only: a
    pipe or a log gets the command's own output unchanged."""
    isatty = getattr(stream, "isatty", None)
    if isatty is not None and isatty():
        print(COMPILING, file=stream, flush=True)


def main() -> None:
    """Console entry point: usage errors and CfplanError become one line and exit code 2."""
    from typer.exceptions import TyperException

    if len(sys.argv) == 1:  # no command: the overview, as a request for help
        sys.argv.append("--help")
    first_compile.tell(functools.partial(tell_of_compiling, sys.stderr))
    try:
        code = app(standalone_mode=False)
    except TyperException as exc:  # usage errors: missing or malformed options
        message = exc.format_message() if hasattr(exc, "format_message") else str(exc)
        if message:  # empty when the help text was shown instead
            typer.echo(f"error: {' '.join(message.split())} (see --help)", err=True)
        sys.exit(EXIT_USER_ERROR)
    except CfplanError as exc:
        typer.echo(f"error: {' '.join(str(exc).split())}", err=True)
        sys.exit(EXIT_USER_ERROR)
    except OSError as exc:  # a place the system refuses: a name too long, no permission
        where = f"{exc.filename}: " if exc.filename else ""
        typer.echo(f"error: {where}{exc.strerror or exc}", err=True)
        sys.exit(EXIT_USER_ERROR)
    except (KeyboardInterrupt, typer.Abort):
        typer.echo("interrupted; rerun the same command to resume", err=True)
        sys.exit(130)
    sys.exit(code if isinstance(code, int) else EXIT_OK)


def console() -> None:
    """The installed `cfplan` command: main(), then an exit that skips the interpreter's
    teardown. Freeing numba's and LLVM's objects at exit took 0.25-0.3 s of a 1.6 s
    `plan --depth` (scripts/benchmarks/bench_plan.py); every output is written, closed and
    renamed before main returns. The atexit handlers (multiprocessing's, which ends child
    processes, logging's) still run; with other non-daemon threads alive the normal exit
    waits for them instead."""
    try:
        main()
        code: int | str | None = EXIT_OK
    except SystemExit as exc:
        code = exc.code
    if isinstance(code, str) or threading.active_count() > _daemon_threads() + 1:
        sys.exit(code)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):  # a closed pipe: nothing more can be said
            stream.flush()
    os._exit(EXIT_OK if code is None else code)


def _daemon_threads() -> int:
    return sum(t.daemon for t in threading.enumerate())


if __name__ == "__main__":
    console()
