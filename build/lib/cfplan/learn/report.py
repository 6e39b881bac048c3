"""Text tables of the validation metrics (no torch needed)."""

from __future__ import annotations

from dataclasses import dataclass, field

from cfplan.constants import GAIN_GROUPS

GROUP_ORDER = ("all", *GAIN_GROUPS, "r_d")


def format_metrics(metrics: dict) -> str:
    """Normalised MSE and R^2 per gain group, methods as rows; for a critic, how often its
    pick among each validation scene's evaluated gains succeeded."""
    if "pick_success" in metrics:
        return (
            f"validation ({metrics['n_val']} scenes), choosing among each scene's evaluated "
            f"gains: critic's pick succeeds {metrics['pick_success']:.0%}, the default gains "
            f"{metrics['default_success']:.0%}, a random pick {metrics['random_success']:.0%}, "
            f"the best of the search {metrics['best_success']:.0%}"
            + (
                f", the bank vector best on the training scenes {metrics['fixed_success']:.0%}"
                if "fixed_success" in metrics
                else ""
            )
        )
    methods = [m for m in ("model", "mean label", "default gains") if m in metrics]
    if not methods:
        return "no validation metrics"
    head = f"{'validation (' + str(metrics.get('n_val', '?')) + ' scenes)':<24}" + "".join(
        f"{g + ' mse':>11}{g + ' R2':>10}" for g in GROUP_ORDER[:3]
    )
    lines = [head, "-" * len(head)]
    for m in methods:
        row = f"{m:<24}"
        for g in GROUP_ORDER[:3]:
            row += f"{metrics[m][g]['mse']:>11.3f}{metrics[m][g]['r2']:>10.3f}"
        lines.append(row)
    lines.append(
        "per group (model mse / mean-label mse): "
        + ", ".join(
            f"{g} {metrics['model'][g]['mse']:.3f}/{metrics['mean label'][g]['mse']:.3f}"
            for g in GROUP_ORDER[1:]
            if "model" in metrics
        )
    )
    return "\n".join(lines)


@dataclass
class TrainReport:
    epochs_run: int
    best_epoch: int
    best_val: float
    train_loss: list[float] = field(default_factory=list)
    val_loss: list[float] = field(default_factory=list)
    metrics: dict = field(default_factory=dict)
    seconds_per_epoch: float = 0.0
    is_main: bool = True  # rank 0 (the only rank that writes and reports under torchrun)
