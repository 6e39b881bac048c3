"""Pictures a person can read (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cfplan.storage.atomic import atomic_write  # noqa: E402


def plot_scene(
    out: str | Path,
    rgb: np.ndarray,
    depth: np.ndarray,
    voxels: np.ndarray,
    start_ee: np.ndarray,
    goal: np.ndarray,
    title: str,
) -> None:
    """RGB view, metric depth and a 3D plot of voxels with start and goal, side by side."""
    fig = plt.figure(figsize=(16, 5))
    ax = fig.add_subplot(1, 3, 1)
    ax.imshow(rgb)
    ax.set_title("rendered view")
    ax.axis("off")
    ax = fig.add_subplot(1, 3, 2)
    shown = np.where(depth > 0, depth, np.nan)
    im = ax.imshow(shown, cmap="viridis")
    fig.colorbar(im, ax=ax, fraction=0.035, label="depth [m]")
    ax.set_title("depth (robot included)")
    ax.axis("off")
    ax = fig.add_subplot(1, 3, 3, projection="3d")
    _scatter_voxels(ax, voxels)
    ax.scatter(*start_ee, c="tab:green", s=80, marker="o", label="start (end effector)")
    ax.scatter(*goal, c="tab:red", s=120, marker="*", label="goal")
    ax.scatter(0, 0, 0, c="k", s=40, marker="^", label="robot base")
    _set_equal(ax, np.vstack([voxels[:, :3], start_ee, goal, np.zeros(3)]))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title(f"{len(voxels)} voxel spheres (base frame)")
    ax.legend(loc="upper left", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    _save(fig, out, 90)
    plt.close(fig)


def _scatter_voxels(ax, voxels: np.ndarray) -> None:
    if len(voxels):
        ax.scatter(
            voxels[:, 0], voxels[:, 1], voxels[:, 2], c=voxels[:, 2], cmap="copper", s=4, alpha=0.5
        )


def _set_equal(ax, pts: np.ndarray) -> None:
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    centre, half = (lo + hi) / 2, (hi - lo).max() / 2 + 0.05
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(max(centre[2] - half, -0.1), centre[2] + half)


def plot_evaluation(out, arrays: dict, family: np.ndarray, examples: list) -> None:
    """success.png (success and contact rate per method), cost.png (J distributions), both
    over all scenes and per family, and examples.png (end-effector paths of every method on
    a few scenes, one of each family among them). arrays: method -> metric -> values (S,);
    family: (S,) each scene's family."""
    out = Path(out)
    names = list(arrays)
    groups = {"all": np.ones(len(family), bool)}
    if len(set(family.tolist())) > 1:
        groups.update({f: family == f for f in sorted(set(family.tolist()))})
    fig, axes = plt.subplots(1, 2, figsize=(2 * (1.2 * len(groups) + 2), 4), sharey=True)
    x = np.arange(len(groups))
    width = 0.8 / len(names)
    for ax, metric in zip(axes, ("success", "contact"), strict=True):
        for i, n in enumerate(names):
            rates = [arrays[n][metric][m].mean() for m in groups.values()]
            ax.bar(x - 0.4 + (i + 0.5) * width, rates, width, label=n)
        ax.set_xticks(x, [f"{g}\n({int(m.sum())})" for g, m in groups.items()])
        ax.set_ylim(0, 1)
        ax.set_title(f"{metric} rate")
    axes[0].set_ylabel("rate over scenes")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    _save(fig, out / "success.png", 90)
    plt.close(fig)
    fig, axes = plt.subplots(
        1, len(groups), figsize=(len(groups) * (0.9 * len(names) + 1.5), 4), squeeze=False
    )
    for ax, (group, mask) in zip(axes[0], groups.items(), strict=True):
        ax.boxplot([arrays[n]["J"][mask] for n in names])
        ax.set_xticks(np.arange(1, len(names) + 1), names, rotation=60, fontsize=7)
        ax.set_yscale("log")
        ax.set_title(f"{group} ({int(mask.sum())})")
    axes[0][0].set_ylabel("trajectory cost J (log)")
    fig.tight_layout()
    _save(fig, out / "cost.png", 90)
    plt.close(fig)
    if not examples:
        return
    fig = plt.figure(figsize=(5 * len(examples), 5))
    for i, (rec, paths) in enumerate(examples):
        ax = fig.add_subplot(1, len(examples), i + 1, projection="3d")
        for name, ee in paths.items():
            ax.plot(*ee.T, lw=1.5, label=name)
        v = rec.voxels
        if len(v):
            d = np.min(np.linalg.norm(v[:, None, :3] - rec.goal[None, None], axis=2), axis=1)
            near = d < 0.6
            ax.scatter(*v[near, :3].T, s=3, c="grey", alpha=0.3)
        ax.scatter(*rec.goal, c="red", marker="*", s=100)
        ax.set_title(f"scene {rec.index} ({rec.family})")
        if i == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    _save(fig, out / "examples.png", 80)
    plt.close(fig)


PICTURE_SOFTWARE = "cfplan"  # the PNG tag storage.guard reads: a picture cfplan may replace


def _save(fig, path, dpi: int) -> None:
    """Write the figure as PNG beside `path` and rename it there (never a half picture)."""
    meta = {"Software": PICTURE_SOFTWARE}
    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png", metadata=meta))
