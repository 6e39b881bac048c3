"""The labelling objective: one PyBullet rollout of a stored scene -> (J, success)."""

from __future__ import annotations

import numpy as np

from cfplan.config import Config
from cfplan.sim.rollout import run_rollout
from cfplan.sim.world import SimWorld
from cfplan.storage.scenes import SceneRecord


class RolloutObjective:
    """J and success of the PMAF rollout with given gains on one scene (world reused)."""

    def __init__(self, world: SimWorld, rec: SceneRecord, cfg: Config, seed: int = 0):
        self.world, self.rec, self.cfg, self.seed = world, rec, cfg, seed
        world.set_obstacles(rec.primitives)

    def __call__(self, gains: np.ndarray) -> tuple[float, bool]:
        r = self.rec
        out = run_rollout(
            self.world, r.primitives, r.voxels, r.start_q, r.goal, gains, self.cfg, self.seed
        )
        return out.cost.J, out.cost.success
