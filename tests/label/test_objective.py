"""The labelling objective: J and success of one rollout, the same on every call."""

import numpy as np

from cfplan.label.objective import RolloutObjective
from cfplan.planner.gains import default_gains
from cfplan.sim.world import SimWorld
from cfplan.storage.scenes import ScenesFile


def test_the_objective_is_a_deterministic_rollout_cost(smoke_scenes, smoke_cfg):
    with ScenesFile(smoke_scenes) as sf:
        rec = sf.read(sf.indices[1])
    gains = default_gains(smoke_cfg.planner)
    with SimWorld() as world:
        objective = RolloutObjective(world, rec, smoke_cfg)
        first, again = objective(gains), objective(gains)
        slower = objective(gains * np.r_[np.full(35, 0.5), 1.0])
    assert first == again and np.isfinite(first[0]) and isinstance(first[1], bool)
    assert slower[0] != first[0]
