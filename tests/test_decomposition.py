"""Recursive coordinate bisection: balanced boxes that tile space, owners found down the tree."""

from __future__ import annotations

import numpy as np
import pytest

from csph.parallel.decomposition import Decomposition, bisect


@pytest.mark.parametrize("ranks", [1, 2, 3, 5, 8, 13])
def test_boxes_share_the_weight_and_the_tree_finds_the_box_of_every_point(ranks):
    rng = np.random.default_rng(ranks)
    points = rng.random((4000, 3)) * [3.0, 1.0, 2.0]
    weights = np.where(points[:, 0] < 1.0, 1.0, 0.05)  # heavy fluid on one side, light walls elsewhere
    d = bisect(points, weights, ranks, [0, 0, 0], [3.0, 1.0, 2.0], [True, False, False])
    owner = d.owner(points)
    loads = np.bincount(owner, weights=weights, minlength=ranks)
    assert loads.max() < 1.05 * loads.mean() + weights.max()  # each cut sits at the weighted quantile
    # the tree's answer is the box that holds the point, also for points outside the region on open axes
    probes = rng.random((20000, 3)) * [3.0, 1.6, 2.6] - [0.0, 0.3, 0.3]
    brute = Decomposition(d.lower, d.upper)
    assert np.array_equal(d.owner(probes), brute.owner(probes))
    inside = np.all((probes >= d.lower[d.owner(probes)]) & (probes < d.upper[d.owner(probes)]), axis=1)
    assert inside.all()


def test_neighbour_ranks_are_symmetric_and_include_periodic_images():
    rng = np.random.default_rng(0)
    points = rng.random((4000, 2)) * [4.0, 1.0]
    d = bisect(points, np.ones(len(points)), 4, [0, 0], [4.0, 1.0], [True, False])
    period = np.array([4.0, 0.0])
    near = {r: set(d.neighbours_of(r, 0.1, period)) for r in range(4)}
    assert all(q in near[p] for p in near for q in near[p])  # symmetric
    # the four boxes are slabs along x: each touches two others, the ends through the periodic image
    first, last = int(np.argmin(d.lower[:, 0])), int(np.argmax(d.upper[:, 0]))
    assert last in near[first] and len(near[first]) == 2
