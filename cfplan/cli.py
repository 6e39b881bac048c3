"""The command line: thin wrappers that parse, load the config, call a stage, report errors.

Every error a user can cause ends as one line on stderr and exit code 2.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Annotated

import numpy as np
import typer

from cfplan.errors import CfplanError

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


def _budget(set_: list[str] | None, evals: int | None, batch: int | None) -> list[str]:
    """--set overrides plus the --evals/--batch search budget options."""
    overrides = list(set_ or [])
    if evals is not None:
        overrides.append(f"label.evals={evals}")
    if batch is not None:
        overrides.append(f"label.batch={batch}")
    return overrides


def _fail(message: str) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


@app.command("gen-scenes")
def gen_scenes(
    n: Annotated[int, typer.Option("--n", help="Number of scenes (indices 0..n-1).")],
    out: Annotated[Path, typer.Option("--out", help="Scenes file to write (resumed if present).")],
    seed: Annotated[
        int, typer.Option("--seed", help="Root seed; scene k depends on it and k only.")
    ] = 0,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Generate randomized cluttered scenes with depth images, point clouds and voxels."""
    from cfplan.config import load_config
    from cfplan.generate import generate_scenes

    cfg = load_config(config, set_ or [])
    if n < 1:
        _fail(f"--n must be at least 1, got {n}")
    made, present = generate_scenes(cfg, n, seed, out, progress=True)
    typer.echo(f"wrote {made} scenes to {out} ({present} were already there)")


@app.command("show-scene")
def show_scene(
    scenes: Annotated[Path, typer.Argument(help="Scenes file.")],
    index: Annotated[int, typer.Option("--index", help="Scene index.")] = 0,
    out: Annotated[Path, typer.Option("--out", help="PNG to write.")] = Path("scene.png"),
) -> None:
    """Draw one scene: rendered view, depth image, voxels, start and goal."""
    from cfplan.show import show_scene as draw

    draw(scenes, index, out)
    typer.echo(f"wrote {out}")


@app.command("label")
def label(
    scenes: Annotated[Path, typer.Option("--scenes", help="Scenes file to label.")],
    out: Annotated[Path, typer.Option("--out", help="Labels file (resumed if present).")],
    evals: Annotated[int | None, typer.Option("--evals", help="Rollouts per scene.")] = None,
    batch: Annotated[int | None, typer.Option("--batch", help="Candidates per round.")] = None,
    workers: Annotated[int, typer.Option("--workers", help="Parallel workers.")] = 1,
    backend: Annotated[str, typer.Option("--backend", help="local or dask.")] = "local",
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Dask scheduler, tcp://HOST:PORT.")
    ] = None,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Find per-scene gains with HEBO over PyBullet rollouts (the training labels)."""
    from cfplan.config import load_config
    from cfplan.label.run import label_scenes

    cfg = load_config(config, _budget(set_, evals, batch))
    s = label_scenes(scenes, out, cfg, workers, backend, scheduler, progress=True)
    total = s.labelled
    rate = (
        f"{s.success}/{total} best-gain successes vs {s.default_success}/{total} with default gains"
    )
    typer.echo(
        f"labelled {total} scenes ({s.already} already in {out}); {rate}; {s.wall_seconds:.1f} s"
    )


@app.command("train")
def train(
    scenes: Annotated[Path, typer.Option("--scenes", help="Scenes file.")],
    labels: Annotated[Path, typer.Option("--labels", help="Labels file of those scenes.")],
    out: Annotated[Path, typer.Option("--out", help="Best checkpoint (the last: OUT.last.pt).")],
    epochs: Annotated[int | None, typer.Option("--epochs", help="Maximum epochs.")] = None,
    batch: Annotated[int | None, typer.Option("--batch", help="Batch size.")] = None,
    device: Annotated[str, typer.Option("--device", help="cpu, cuda or auto.")] = "auto",
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Train PointNet++ to predict the 36 gains from a scene's points and task."""
    from cfplan.config import load_config
    from cfplan.learn.report import format_metrics
    from cfplan.learn.train import train_model

    overrides = list(set_ or [])
    if epochs is not None:
        overrides.append(f"train.epochs={epochs}")
    if batch is not None:
        overrides.append(f"train.batch={batch}")
    cfg = load_config(config, overrides)
    if cfg.train.epochs < 1 or cfg.train.batch < 2:
        _fail("--epochs must be >= 1 and --batch >= 2")
    report = train_model(scenes, labels, out, cfg, device=device, progress=True)
    if int(os.environ.get("RANK", "0")) != 0:  # under torchrun, rank 0 reports
        return
    typer.echo(format_metrics(report.metrics))
    typer.echo(
        f"best epoch {report.best_epoch + 1} of {report.epochs_run} (val loss "
        f"{report.best_val:.4f}), {report.seconds_per_epoch:.1f} s/epoch; wrote {out}"
    )


@app.command("tune-fixed")
def tune_fixed_cmd(
    scenes: Annotated[Path, typer.Option("--scenes", help="Training scenes.")],
    out: Annotated[Path, typer.Option("--out", help="Gains YAML (reused if up to date).")],
    evals: Annotated[int | None, typer.Option("--evals", help="Evaluations.")] = None,
    batch: Annotated[int | None, typer.Option("--batch", help="Candidates per round.")] = None,
    workers: Annotated[int, typer.Option("--workers", help="Parallel workers.")] = 1,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Tune one gain vector for all scenes (HEBO on mean J): the best fixed baseline."""
    from cfplan.config import load_config
    from cfplan.label.fixed import tune_fixed

    cfg = load_config(config, _budget(set_, evals, batch))
    if cfg.label.batch < 1 or cfg.label.evals < cfg.label.batch:
        _fail(f"--evals ({cfg.label.evals}) must be at least --batch ({cfg.label.batch})")
    if workers < 1:
        _fail(f"--workers must be at least 1, got {workers}")
    _, reused = tune_fixed(scenes, out, cfg, workers)
    typer.echo(f"{'reused' if reused else 'wrote'} {out}")


@app.command("evaluate")
def evaluate_cmd(
    scenes: Annotated[Path, typer.Option("--scenes", help="Held-out test scenes.")],
    model: Annotated[Path, typer.Option("--model", help="Trained checkpoint.")],
    out: Annotated[Path, typer.Option("--out", help="Report folder.")],
    fixed: Annotated[
        Path | None, typer.Option("--fixed", help="Best fixed gains (cfplan tune-fixed).")
    ] = None,
    labels: Annotated[
        Path | None, typer.Option("--labels", help="Labels of the test scenes: oracle row.")
    ] = None,
    rrt_time: Annotated[float, typer.Option("--rrt-time", help="RRT-Connect limit [s].")] = 2.0,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Compare learned gains with default, mean-label, best-fixed, oracle and RRT-Connect."""
    import shlex

    from cfplan.config import load_config
    from cfplan.evaluate import evaluate, mean_label_gains
    from cfplan.gains_io import load_gains
    from cfplan.learn.checkpoint import load_model
    from cfplan.planner.pmaf import default_gains

    cfg = load_config(config, set_ or [])
    predictor = load_model(model)
    methods: dict = {
        "default": default_gains(cfg.planner),
        "learned": lambda rec: predictor.predict(
            rec.points, np.concatenate([rec.start_ee, rec.goal])
        ),
        "mean label": mean_label_gains(predictor),
    }
    if fixed is not None:
        methods["best fixed"] = load_gains(str(fixed), cfg.planner)
    if labels is not None:
        from cfplan.store_labels import LabelsFile
        from cfplan.store_scenes import ScenesFile

        lf = LabelsFile(labels)
        with ScenesFile(scenes) as sf:
            lf.check_scenes(sf.fingerprint, scenes)
        methods["oracle (per-scene HEBO)"] = lambda rec: lf.read(rec.index).gains
    command = "cfplan " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    evaluate(scenes, methods, cfg, out, rrt_time, command, progress=True)
    typer.echo(f"wrote {out}/report.md, {out}/results.h5, success.png, cost.png, examples.png")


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
        typer.Option("--start-q", help="Start joint angles (7) [rad]."),
    ] = None,
    model: Annotated[Path | None, typer.Option("--model", help="Trained checkpoint.")] = None,
    gains: Annotated[
        str, typer.Option("--gains", help="'default', a gains YAML, or a labels .h5 file.")
    ] = "default",
    seed: Annotated[int, typer.Option("--seed", help="Seed of the random agents.")] = 0,
    gif: Annotated[bool, typer.Option("--gif", help="Also write an animation.")] = False,
    config: ConfigOpt = None,
    set_: SetOpt = None,
) -> None:
    """Plan one trajectory: on a stored scene (--scenes) or from one depth image (--depth)."""
    from cfplan.config import load_config
    from cfplan.gains_io import load_gains

    cfg = load_config(config, set_ or [])
    if (scenes is None) == (depth is None):
        _fail("give either --scenes FILE or --depth IMAGE (with --camera and --goal)")
    if depth is not None:
        _plan_depth(out, depth, camera, goal, start_q, model, gains, seed, cfg)
        return
    from cfplan.plan import plan_stored_scene

    p = load_gains(gains, cfg.planner, index)
    r = plan_stored_scene(scenes, index, p, cfg, out, seed=seed, gif=gif)
    verdict = "success" if r.cost.success else ("contact" if r.contact else "goal not reached")
    typer.echo(
        f"{verdict}: final distance {r.cost.goal_distance:.3f} m, J = {r.cost.J:.3f}, "
        f"{r.t[-1]:.2f} s simulated in {r.wall_time:.2f} s; wrote {out}/trajectory.csv, "
        "summary.json, trajectory.png"
    )


def _plan_depth(out, depth, camera, goal, start_q, model, gains, seed, cfg) -> None:
    from cfplan.camera_io import read_camera, read_depth
    from cfplan.depth_plan import plan_from_depth
    from cfplan.gains_io import load_gains

    if camera is None or goal is None:
        _fail("--depth needs --camera FILE and --goal X Y Z")
    cam = read_camera(camera)
    image = read_depth(depth, cam)
    q0 = np.asarray(start_q if start_q is not None else cfg.scenes.start_q_nominal, float)
    if model is not None:
        from cfplan.learn.checkpoint import load_model

        predictor = load_model(model)
        gains_fn = predictor.predict
    else:
        fixed = load_gains(gains, cfg.planner)

        def gains_fn(points, task):
            return fixed

    r, timings = plan_from_depth(image, cam, np.asarray(goal, float), q0, gains_fn, cfg, out, seed)
    verdict = "reached the goal" if r.reached else "goal not reached"
    typer.echo(
        f"{verdict}: final distance {r.cost.goal_distance:.3f} m; perception "
        f"{timings['perception_s']:.2f} s, gains {timings['gains_s']:.3f} s, planning "
        f"{timings['planning_s']:.2f} s; wrote {out}/trajectory.csv, summary.json, trajectory.png"
    )


def main() -> None:
    """Console entry point: usage errors and CfplanError become one line and exit code 2."""
    from typer.exceptions import TyperException

    try:
        code = app(standalone_mode=False)
    except TyperException as exc:  # usage errors: missing or malformed options
        message = exc.format_message() if hasattr(exc, "format_message") else str(exc)
        if message:  # empty when the help text was shown instead
            typer.echo(f"error: {message} (see --help)", err=True)
        sys.exit(2)
    except CfplanError as exc:
        typer.echo(f"error: {exc}", err=True)
        sys.exit(2)
    except (KeyboardInterrupt, typer.Abort):
        typer.echo("interrupted; rerun the same command to resume", err=True)
        sys.exit(130)
    sys.exit(code if isinstance(code, int) else 0)


if __name__ == "__main__":
    main()
