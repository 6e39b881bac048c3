"""The label, network and train sections."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from cfplan.config.checks import (
    Problems,
    Range,
    Vec3,
    _check,
    _non_negative,
    _ordered,
    _positive,
    _seed,
    _within,
)
from cfplan.constants import GAIN_GROUPS


@dataclass(frozen=True)
class LabelConfig:
    """HEBO labelling of the 36 gains per scene (bounds: docs/labelling.md)."""

    evals: int = 56  # rollouts per scene (paper: 56)
    batch: int = 8  # candidates per ask/tell round; the first round holds the default gains
    space: Literal["per_agent", "shared"] = "per_agent"  # 36-d (the paper's) or one per group
    optimizer: Literal["hebo", "random"] = "hebo"  # random: a baseline with the same budget
    seed: int = 0
    k_p: Range = (0.5, 20.0)  # log-scale bounds of each gain group
    k_v: Range = (0.5, 20.0)
    k_cf: Range = (0.3, 50.0)
    k_manip: Range = (0.01, 10.0)
    k_r: Range = (0.05, 20.0)
    r_d: Range = (0.15, 0.6)  # metres, linear
    gp_lr: float = 0.01
    gp_epochs: int = 100
    gp_noise_lb: float = 8e-4
    gp_optimizer: Literal["adam", "lbfgs", "psgld"] = "adam"  # HEBO's psgld diverges in 36-d
    # Generations of HEBO's evolutionary search of the acquisition (population 100; HEBO
    # 0.3.6 runs 100): why 30, docs/studies/settings.md.
    acq_generations: int = 30
    # How that search runs: "arrays" (pymoo's NSGA-II on arrays, the same operators) or
    # "dicts" (HEBO's own, on pymoo's mixed-variable individuals); docs/studies/settings.md.
    acq_search: Literal["arrays", "dicts"] = "arrays"
    # The searcher is told min(J, fit_cap): the contact penalty (+10) would otherwise swamp
    # the GP's view of the small differences between successes. 0 = tell the raw J.
    fit_cap: float = 0.0

    def problems(self) -> Problems:
        out: Problems = []
        _positive(self, out, "batch", "gp_lr", "gp_epochs", "gp_noise_lb", "acq_generations")
        _check(out, self.evals >= self.batch, "evals", f"must be at least batch ({self.batch})")
        _check(out, self.evals <= 100_000, "evals", "must be at most 100,000")
        _ordered(self, out, *GAIN_GROUPS, "r_d", low=1e-9)
        _non_negative(self, out, "fit_cap")
        _seed(self, out)
        _within(self, out, "batch", 1, 10_000)
        _within(self, out, "gp_epochs", 1, 100_000)
        _within(self, out, "acq_generations", 1, 10_000)
        return out


@dataclass(frozen=True)
class NetworkConfig:
    """PointNet++ architecture: the light single-scale variant by default (docs/training.md)."""

    sa1_points: int = 256
    sa1_radii: tuple[float, ...] = (0.1,)  # one radius: single scale; several: multi-scale
    sa1_samples: int = 32
    sa1_mlp: tuple[int, ...] = (32, 32, 64)
    sa2_points: int = 64
    sa2_radii: tuple[float, ...] = (0.25,)
    sa2_samples: int = 32
    sa2_mlp: tuple[int, ...] = (64, 64, 128)
    global_mlp: tuple[int, ...] = (128, 256, 512)
    head: tuple[int, ...] = (256, 128)
    dropout: float = 0.3
    task_dim: int = 6
    out_dim: int = 36

    def problems(self) -> Problems:
        out: Problems = []
        _positive(self, out, "sa1_points", "sa1_samples", "sa2_points", "sa2_samples")
        for name in ("sa1_radii", "sa2_radii", "sa1_mlp", "sa2_mlp", "global_mlp", "head"):
            values = getattr(self, name)
            _check(out, len(values) > 0 and min(values) > 0, name, "must be positive, not empty")
        _check(out, 0 <= self.dropout < 1, "dropout", "must lie in [0, 1)")
        _check(out, self.task_dim == 6, "task_dim", "must be 6 (start and goal positions)")
        _check(out, self.out_dim == 36, "out_dim", "must be 36 (the planner's gains)")
        return out


@dataclass(frozen=True)
class TrainConfig:
    """Training of the gain predictor."""

    epochs: int = 100
    batch: int = 16
    lr: float = 1e-3
    weight_decay: float = 1e-4
    patience: int = 15  # epochs without a better validation loss before stopping
    val_fraction: float = 0.2
    seed: int = 0
    successful_only: bool = True
    # What the network learns per scene: argmin (the label's best gains), robust (the
    # log-mean of the robust_k cheapest successful evaluations of its search) or leader (the
    # argmin, each agent's gains weighted in the loss by its share of the labelled rollout)
    # or critic (a network scoring gains for a scene, trained on every evaluation, choosing
    # from the training labels: learn/critic.py) or choice (the critic trained on a fixed
    # bank's outcomes on every training scene, `cfplan label-bank`, choosing among that
    # bank; --labels is then the outcomes file). robust by default: the four tie on
    # validation with 200 scenes, robust trains longest before stopping and scored best on
    # the test scenes (docs/studies/learning.md).
    target: Literal["argmin", "robust", "leader", "critic", "choice"] = "robust"
    robust_k: int = 5
    rotate_z: bool = True  # augmentation: rotate scene and task about the base z axis
    jitter: float = 0.005  # m, std. dev. of point jitter (augmentation)
    centre: Vec3 = (0.3, 0.0, 0.5)  # subtracted from points and task (base frame)
    network: NetworkConfig = field(default_factory=NetworkConfig)

    def problems(self) -> Problems:
        out: Problems = []
        _positive(self, out, "epochs", "lr", "patience", "robust_k")
        _check(out, self.batch >= 2, "batch", "must be at least 2 (batch norm)")
        _non_negative(self, out, "weight_decay", "jitter")
        _check(out, 0 < self.val_fraction < 1, "val_fraction", "must lie strictly in (0, 1)")
        _seed(self, out)
        _within(self, out, "epochs", 1, 100_000)
        _within(self, out, "batch", 2, 100_000)
        _within(self, out, "lr", 0.0, 10.0)
        return out
