"""report.md of an evaluation: per-method tables (all scenes and per family), success with
paired bootstrap intervals, the learned model's differences to its rivals."""

from __future__ import annotations

import numpy as np

from cfplan.core.stats import paired_bootstrap


def family_groups(family: np.ndarray) -> dict[str, np.ndarray]:
    """'all' and, when the scenes hold more than one family, each family: name -> mask (S,)."""
    groups = {"all": np.ones(len(family), bool)}
    names = sorted(set(family.tolist()))
    if len(names) > 1:
        groups.update({name: family == name for name in names})
    return groups


LEARNED_RIVALS = ("default", "best fixed", "fixed per family", "mean label")


ORACLE = "oracle (per-scene HEBO)"


# What every report's columns mean (written once, above the tables).
DEFINITIONS = (
    "Success intervals: the percentile bootstrap of the scenes (2,000 resamples, seed 0). "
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
    "time rest to rest."
)
# Added where a scene has a moving obstacle.
MOVING_DEFINITIONS = (
    "With a moving obstacle: what stands still is re-checked densely without it, the "
    "mover where it is at each instant as the robot runs the path (between samples too: "
    "neither the hand nor the mover moves over 1 cm from one check to the next); arm "
    "clearance: to what stands still along the path and to the mover where it is at "
    "each sample."
)


def report_markdown(
    arrays: dict[str, dict[str, np.ndarray]],
    family: np.ndarray,
    command: str,
    motion: np.ndarray | None = None,
) -> str:
    """The report: one table over all scenes, then success by family and one table per
    family. family: (S,) the family of each scene."""
    n_scenes = len(family)
    names, counts = np.unique(family, return_counts=True)
    kinds = ", ".join(f"{n} {name}" for name, n in zip(names, counts, strict=True))
    made = f" Made by: `{command}`" if command else ""
    lines = ["# cfplan evaluation", "", f"{n_scenes} held-out scenes ({kinds}).{made}", ""]
    moves = motion is not None and bool(np.any(np.asarray(motion) != "none"))
    lines += [DEFINITIONS + (" " + MOVING_DEFINITIONS if moves else ""), ""]
    groups = family_groups(family)
    if len(groups) > 1:
        lines += ["## Success by family", "", _success_matrix(arrays, groups), ""]
    if moves:
        moving = family_groups(np.asarray(motion))
        lines += ["## Success by moving obstacle", "", _success_matrix(arrays, moving), ""]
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
    lines += _loop_section(arrays)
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


def _loop_section(arrays: dict) -> list[str]:
    """The closed-loop methods' ticks: stops, planner time per tick, time to the goal."""
    loops = {n: a for n, a in arrays.items() if not np.all(np.isnan(a["tick_p50"]))}
    if not loops:
        return []
    lines = [
        "## Closed loop: ticks",
        "",
        "Stops: ticks whose command stopped the arm (unsafe or unseen), per scene. Tick: the "
        "planner's time per tick after the first (perception, map, plan, check; rendering "
        "excluded), the median over scenes of each scene's median and the largest scene's 99th "
        "percentile. First tick: "
        "where the loop plans the whole way on its first frame (verify.loop_commit), the arm at "
        "rest; the median and largest over scenes. Re-plan late: how much longer than the "
        "0.3 s it is given the slowest whole-way re-plan took, the largest over scenes; the "
        "simulated loop waits for it (frames come faster than real time; the wait is not in "
        "the tick figures), a loop at 10 Hz in real time goes on at rest meanwhile. Time to "
        "goal: the commanded motion's duration where it succeeded.",
        "",
        "| method | stops p50 | stops max | tick p50 [ms] | tick p99 [ms] | first tick p50 / max "
        "[ms] | re-plan late max [s] | time to goal p50 [s] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, a in loops.items():
        done = a["duration"][a["success"] > 0]
        to_goal = f"{np.median(done):.2f}" if len(done) else "-"
        lines.append(
            f"| {name} | {np.median(a['stops']):.0f} | {a['stops'].max():.0f} "
            f"| {1e3 * np.median(a['tick_p50']):.1f} | {1e3 * a['tick_p99'].max():.1f} "
            f"| {_first_tick(a['tick_first'])} | {_late(a['replan_late'])} | {to_goal} |"
        )
    return [*lines, ""]


def _late(seconds: np.ndarray) -> str:
    """The largest in s; '-' where the results predate the metric."""
    return "-" if np.all(np.isnan(seconds)) else f"{np.nanmax(seconds):.2f}"


def _first_tick(seconds: np.ndarray) -> str:
    """'p50 / max' in ms; '-' where the results predate the metric."""
    if np.all(np.isnan(seconds)):
        return "-"
    return f"{1e3 * np.nanmedian(seconds):.1f} / {1e3 * np.nanmax(seconds):.1f}"


def _false_successes(values: np.ndarray) -> str:
    """'n (share)' of the paths the method called safe that touch the true scene; '-' for a
    method that makes no such claim."""
    if np.all(np.isnan(values)):
        return "-"
    n = int(np.nansum(values))
    return f"{n} ({n / len(values):.0%})"


def _method_table(arrays: dict, mask: np.ndarray) -> str:
    lines = [
        "| method | success [95 % interval] | refused | unseen refused | contact | false successes "
        "| final dist [m] | path length [m] | min clearance [m] "
        "| arm clearance p50 [m] | arm clearance min [m] | smoothness | J "
        "| wall time p50 [s] | wall time p90 [s] | within limits | duration p50 [s] |",
        "| --- " * 17 + "|",
    ]
    for name, full in arrays.items():
        a = {k: v[mask] for k, v in full.items()}
        med = {k: float(np.median(v)) for k, v in a.items()}
        share, lo, hi = paired_bootstrap(a["success"], np.zeros_like(a["success"]))
        lines.append(
            f"| {name} | {share:.0%} [{lo:.0%}, {hi:.0%}] | {a['refused'].mean():.0%} "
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
