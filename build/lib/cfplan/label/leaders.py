"""Which agents acted: the leader share of each labelled rollout, for the `leader` target.

A label's rollout is deterministic in (scene, gains, seed 0, config), so rolling the label's
gains out again gives the rollout the search scored; its leader per control step says
whose gains steered the arm."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

from cfplan.config import Config
from cfplan.planner import gains as G  # noqa: N812
from cfplan.sim.rollout import run_rollout
from cfplan.sim.world import SimWorld
from cfplan.storage.labels import LabelsFile
from cfplan.storage.scenes import ScenesFile


def leader_shares(
    scenes: str | Path, labels: str | Path, indices: list[int], cfg: Config, progress: bool = False
) -> dict[int, np.ndarray]:
    """Scene index -> the fraction (7,) of control steps each agent led in the rollout of the
    scene's label gains (rows sum to 1)."""
    out: dict[int, np.ndarray] = {}
    with ScenesFile(scenes) as sf, LabelsFile(labels) as lf, SimWorld() as world:
        lf.check_scenes(sf.fingerprint, scenes)
        for k in tqdm(indices, desc="leader shares", unit="scene", disable=not progress):
            rec, gains = sf.read(k), lf.read(k).gains
            world.set_obstacles(rec.primitives)
            r = run_rollout(world, rec.primitives, rec.voxels, rec.start_q, rec.goal, gains, cfg)
            counts = np.bincount(r.leader, minlength=G.N_AGENTS).astype(float)
            out[k] = counts / counts.sum()
    return out
