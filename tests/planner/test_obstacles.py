"""The planner's obstacle set: clusters, neighbours and the remembered topology."""

import numpy as np

from cfplan.planner import obstacles as O  # noqa: N812


def fresh_topology(centres, radii, agent_radius):
    labels = O.cluster_labels(centres, radii, 2.0 * agent_radius)
    return np.hstack([O.neighbour_vectors(centres, labels), O.cluster_centroids(centres, labels)])


def test_two_walls_are_two_clusters_and_each_sees_the_other():
    wall = np.stack(np.meshgrid([0.0], np.arange(10) * 0.04, np.arange(10) * 0.04), -1)
    wall = wall.reshape(-1, 3)
    centres = np.vstack([wall, wall + [0.3, 0.0, 0.0]])
    radii = np.full(len(centres), 0.02)
    labels = O.cluster_labels(centres, radii, 0.1)
    assert len(np.unique(labels)) == 2
    topology = O.sphere_topology(centres, radii, 0.05)
    assert np.allclose(topology[:100, 0], 0.3) and np.allclose(topology[100:, 0], -0.3)
    assert np.allclose(topology[:100, 3], 0.0) and np.allclose(topology[100:, 3], 0.3)


def test_remembered_topology_is_the_fresh_one_and_not_shared():
    rng = np.random.default_rng(0)
    sets = [(rng.uniform(-0.5, 0.5, (300, 3)), np.full(300, 0.02)) for _ in range(6)]
    for centres, radii in sets + sets[::-1]:  # more sets than remembered, then back again
        for agent_radius in (0.03, 0.06):
            got = O.sphere_topology(centres, radii, agent_radius)
            assert np.array_equal(got, fresh_topology(centres, radii, agent_radius))
            got[:] = np.nan  # a caller writing into its copy changes no later answer
    assert len(O._TOPOLOGY_CACHE) <= O._TOPOLOGY_CACHE_SIZE
