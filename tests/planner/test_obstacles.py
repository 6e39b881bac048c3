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


def brute_force_topology(centres, radii, gap):
    """The same answers the slow way: all pairs, a flood fill, argmin (ties: the first)."""
    n = len(centres)
    dist = np.sqrt(((centres[:, None] - centres[None]) ** 2).sum(axis=2))  # the kernel's sum
    touching = np.triu(dist - radii[:, None] - radii[None] < gap, 1)  # pairs i < j, as listed
    touching |= touching.T
    labels = np.full(n, -1)
    for seed in range(n):
        if labels[seed] < 0:
            labels[seed] = labels.max() + 1
            todo = [seed]
            while todo:
                i = todo.pop()
                for j in np.flatnonzero(touching[i] & (labels < 0)):
                    labels[j] = labels[seed]
                    todo.append(j)
    vectors = np.zeros_like(centres)
    for i in range(n):
        squared = ((centres - centres[i]) ** 2).sum(axis=1)  # as the kernel compares them
        other = np.where(labels != labels[i], squared, np.inf)
        if np.isfinite(other).any():
            vectors[i] = centres[np.argmin(other)] - centres[i]
    return labels, vectors


def test_clusters_and_neighbours_equal_the_brute_force_answer_ties_included():
    rng = np.random.default_rng(3)
    lattice = np.stack(np.meshgrid(*[np.arange(6) * 0.04] * 3), -1).reshape(-1, 3)
    for trial in range(8):
        # lattice points (equal distances everywhere, as voxel centres have) and scattered ones
        keep = rng.random(len(lattice)) < 0.3
        centres = np.vstack([lattice[keep], rng.uniform(-0.3, 0.5, (40, 3))])
        radii = rng.choice([0.01, 0.02], len(centres))
        gap = (0.0, 0.01, 0.05, 0.1)[trial % 4]
        want_labels, want_vectors = brute_force_topology(centres, radii, gap)
        labels = O.cluster_labels(centres, radii, gap)
        assert np.array_equal(labels, want_labels)  # ids in order of each cluster's first sphere
        assert np.array_equal(O.neighbour_vectors(centres, labels), want_vectors)


def test_no_spheres_and_one_cluster_have_no_neighbours():
    assert O.cluster_labels(np.zeros((0, 3)), np.zeros(0), 0.1).shape == (0,)
    centres = np.array([[0.0, 0, 0], [0.03, 0, 0]])
    labels = O.cluster_labels(centres, np.full(2, 0.02), 0.1)
    assert np.array_equal(labels, [0, 0])
    assert np.array_equal(O.neighbour_vectors(centres, labels), np.zeros((2, 3)))
