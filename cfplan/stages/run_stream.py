"""`cfplan run --stream DIR`: the closed loop on a recorded stream, frame by frame, as a
robot program would call it; writes the commands (per frame, and every 1 kHz sample sent,
which `cfplan check-trajectory` checks), the per-tick timings and statuses."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfplan.config import Config
from cfplan.control.limiter import sent_trajectory
from cfplan.control.reactive import ReactivePlanner
from cfplan.control.replanning import lockstep
from cfplan.errors import CfplanError
from cfplan.robot.kinematics import arm_spheres, ee_position
from cfplan.robot.timing import ee_path, limit_problem
from cfplan.storage.atomic import atomic_write_text
from cfplan.storage.guard import FOLDER, check_output
from cfplan.storage.run_outputs import prepare_out, write_trajectory_csv
from cfplan.storage.stream import read_stream
from cfplan.viz.stream import Snapshot, write_stream_gif

STREAM_FILES = ("commands.csv", "trajectory.csv", "summary.json", "map.gif")
COMMAND_COLUMNS = (
    ["t", "status", "clearance", "map_ms", "plan_ms", "check_ms", "step_ms"]
    + [f"q{i}" for i in range(1, 8)]
    + [f"dq{i}" for i in range(1, 8)]
)


@dataclass(frozen=True, kw_only=True)
class RunStreamRequest:
    """The stream folder, the output folder, the goal (None: the stream's task.yaml), the
    gains (model or gains; neither: the shipped model)."""

    stream: Path
    out: Path
    goal: tuple[float, float, float] | None = None  # None: the stream's task.yaml
    model: Path | None = None
    gains: str | None = None
    gif: bool = False  # also map.gif: the map, the arm and the path, a frame per tick


@dataclass(frozen=True)
class StreamRun:
    """Per frame its status and planner time (ms); limit_problem: why a robot would refuse
    the commands sent ('' if it would not)."""

    statuses: list[str]
    step_ms: np.ndarray
    limit_problem: str = ""

    def step_percentiles(self) -> tuple[float, float]:
        """(p50, p99) of the ticks' planner time (ms) after the first, which loads the
        compiled kernels."""
        warm = self.step_ms[1:] if len(self.step_ms) > 1 else self.step_ms
        return float(np.median(warm)), float(np.percentile(warm, 99))

    @property
    def reached(self) -> bool:
        return bool(self.statuses) and self.statuses[-1] == "reached"


def run(request: RunStreamRequest, cfg: Config) -> StreamRun:
    inputs = {"--stream": request.stream, "--model": request.model}
    check_output(request.out, FOLDER, inputs, STREAM_FILES)
    stream = read_stream(request.stream)
    goal = request.goal if request.goal is not None else stream.goal
    if goal is None:
        raise CfplanError(f"--stream {request.stream} holds no task.yaml: give --goal X Y Z")
    # the recorded frames come faster than real time: the worker's answers in lockstep
    loop = ReactivePlanner.load(request.model, request.gains, lockstep(cfg))
    loop.reset(goal, stream.q[0])
    rows, statuses, steps = [",".join(COMMAND_COLUMNS)], [], []
    sent = [loop.limiter.stopping()]  # the state it starts from, at rest
    snapshots: list[Snapshot] = []
    for t, depth, q in stream.frames():
        c = loop.step(depth, stream.camera, q, t)
        sent.append(c.trajectory)
        if request.gif:
            snapshots.append(
                Snapshot(t, c.status, loop.obstacles(), arm_spheres(c.q), ee_position(c.q))
            )
        ms = {k: 1e3 * c.timings.get(f"{k}_s", 0.0) for k in ("map", "plan", "check")}
        steps.append(sum(ms.values()))
        statuses.append(c.status)
        values = [f"{t:.6f}", c.status, f"{c.clearance:.4f}", *(f"{v:.2f}" for v in ms.values())]
        rows.append(",".join([*values, f"{steps[-1]:.2f}", *(f"{v:.9f}" for v in (*c.q, *c.dq))]))
        if c.status == "reached":
            break
    if not statuses or statuses[-1] != "reached":  # the stream ended: the arm brakes to rest
        sent.append(loop.brake().trajectory)
    out = prepare_out(request.out)
    atomic_write_text(out / "commands.csv", "\n".join(rows) + "\n")
    sent_motion = sent_trajectory(sent, float(stream.t[0]))
    write_trajectory_csv(out / "trajectory.csv", sent_motion, ee_path(sent_motion.q))
    if request.gif:
        write_stream_gif(out / "map.gif", snapshots, np.asarray(goal, float), cfg.planner.tick)
    problem = limit_problem(sent_motion)
    if problem and loop.resyncs:
        problem += f" (the stream's joint states were off the commands at {loop.resyncs} frames)"
    result = StreamRun(statuses, np.array(steps), problem)
    p50, p99 = result.step_percentiles()
    summary = {
        "frames": len(statuses),
        "final_status": statuses[-1],
        "statuses": {s: statuses.count(s) for s in dict.fromkeys(statuses)},
        "first_step_ms": steps[0],
        "step_ms_p50_after_first": p50,
        "step_ms_p99_after_first": p99,
        "goal": [float(v) for v in goal],
        "sent_samples": len(sent_motion.t),
        "worst_limit_ratio": sent_motion.worst_ratio,
        "resyncs": loop.resyncs,
        "first_plan": loop.commitment,  # followed, blocked, none safe ('' if never planned)
        "whole_way_plans": loop.whole_way_plans,
        "retreats": loop.retreats,
        "stream": str(request.stream),
    }
    if loop.guide is not None:  # verify.loop_guide: how the guides went
        g = loop.guide
        summary["guides"] = {"asked": g.asked, "found": g.found, "waited_s": g.waited_s}
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=2))
    return result
