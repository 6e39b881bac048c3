"""The results file of `evaluate`: per scene and method, one number per metric."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cfplan.storage.records import RecordReader, RecordWriter

# 3: each scene's family; 4: refused; 5: false successes and unseen refusals; 6: the
# closed loop's ticks
RESULTS_KIND, RESULTS_SCHEMA = "cfplan.results", 6
METRICS = (
    "success",
    "refused",  # 1: the method handed the robot no path (it stays at the start)
    "contact",
    "final_distance",
    "path_length",
    "min_clearance",
    "arm_clearance",
    "smoothness",
    "J",
    "wall_time",
    # 1: the method's own check called the path safe and it touches the true scene; NaN for
    # methods that make no such claim (rolled out on the true scene itself)
    "false_success",
    "unseen_refused",  # 1: refused because every path it found passes through unseen space
    # the path re-timed for the robot (robot.timing, robot.limit_scale): 1 if within every
    # datasheet limit at 1 kHz, and its duration (s); a refused method's stays at rest
    "within_limits",
    "duration",
    # a closed loop's: its ticks that stopped the arm (unsafe or unseen), the median and
    # 99th percentile of its ticks' planner time after the first (s), and its first tick's
    # (where the loop plans the whole way first: verify.loop_commit); NaN for a method
    # planned once
    "stops",
    "tick_p50",
    "tick_p99",
    "tick_first",
    # a closed loop's: how much longer than the REPLAN_DUE periods it is given its slowest
    # whole-way re-plan took (s; 0: none late), what a loop in real time would have held
    # the arm at rest beyond them (the ticks' times leave out the lockstep wait for it)
    "replan_late",
)
NO_TICKS = {
    k: float("nan") for k in ("stops", "tick_p50", "tick_p99", "tick_first", "replan_late")
}


def method_key(name: str) -> str:
    """A method's name as an HDF5 group name ('best fixed' -> 'best_fixed')."""
    return name.replace(" ", "_").replace("/", "_")


class ResultsWriter:
    """Writes results.h5: a group per scene, in it a group per method with one scalar
    dataset per metric (named, never positional)."""

    def __init__(self, path: Path, methods: list[str], header: dict):
        header = {**header, "methods": json.dumps(methods), "metrics": json.dumps(METRICS)}
        self._writer = RecordWriter(path, RESULTS_KIND, RESULTS_SCHEMA, header, resumable=False)

    def write(self, index: int, runs: dict[str, dict[str, float]], attrs: dict) -> None:
        datasets = {
            f"{method_key(name)}/{metric}": np.float64(values[metric])
            for name, values in runs.items()
            for metric in METRICS
        }
        self._writer.write(index, datasets, attrs)

    def close(self, completed: bool = True) -> None:
        self._writer.close(completed)

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, exc_type, *exc) -> None:
        self.close(exc_type is None)


def read_results(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """method -> metric -> values (S,) over the scenes in file order."""
    with RecordReader(path, RESULTS_KIND, RESULTS_SCHEMA) as reader:
        methods = json.loads(reader.attrs["methods"])
        out = {m: {k: [] for k in METRICS} for m in methods}
        for index in reader.indices:
            g = reader.group(index)
            for m in methods:
                for k in METRICS:  # NaN: a metric the file's version did not have
                    value = g.get(f"{method_key(m)}/{k}")
                    out[m][k].append(float("nan") if value is None else float(value[()]))
    return {m: {k: np.array(v) for k, v in d.items()} for m, d in out.items()}


def read_motions(path: str | Path) -> np.ndarray:
    """The moving obstacle's kind of each scene (S,), in file order ('none': static)."""
    with RecordReader(path, RESULTS_KIND, RESULTS_SCHEMA) as reader:
        return np.array([str(reader.group(i).attrs.get("motion", "none")) for i in reader.indices])


def read_families(path: str | Path) -> np.ndarray:
    """The family of each scene (S,), in file order."""
    with RecordReader(path, RESULTS_KIND, RESULTS_SCHEMA) as reader:
        return np.array([str(reader.group(i).attrs["family"]) for i in reader.indices])
