import numpy as np
import pytest

from model.errors import InputError
from model.evaluation.diversity import map_disagreement, tip_spread


def test_map_disagreement():
    a = np.array([0, 1, 1, 2, 0, 0])
    assert map_disagreement(np.stack([a, a])) == 0.0
    b = np.array([0, 1, 3, 0, 0, 5])  # touched by either: points 1, 2, 3, 5; differ at 2, 3, 5
    assert map_disagreement(np.stack([a, b])) == pytest.approx(3 / 4)
    c = np.array([4, 0, 0, 0, 4, 0])  # disjoint from a
    assert map_disagreement(np.stack([a, c])) == 1.0
    assert map_disagreement(np.stack([a, b, c])) == pytest.approx((3 / 4 + 1 + 1) / 3)
    with pytest.raises(InputError):
        map_disagreement(a[None])


def test_tip_spread():
    t = np.zeros((2, 5, 3))
    t[1, :, 0] = 0.02
    assert tip_spread(t) == pytest.approx(0.02)
    t3 = np.concatenate([t, t[1:] * 2])
    assert tip_spread(t3) == pytest.approx((0.02 + 0.04 + 0.02) / 3)
    with pytest.raises(InputError):
        tip_spread(np.zeros((1, 5, 3)))


def test_cluster_diversity_counts_distinct_grasp_kinds():
    from model.evaluation.diversity import cluster_diversity

    rng = np.random.default_rng(0)
    kinds = rng.normal(0, 0.05, (20, 21, 3))  # 20 distinct grasps, 10 near-copies of each
    spread = np.repeat(kinds, 10, axis=0) + rng.normal(0, 1e-4, (200, 21, 3))
    entropy, size = cluster_diversity(spread, k=20)
    assert entropy == pytest.approx(np.log(20), abs=0.15) and size < 0.05
    # One kind of grasp, copied: the histogram piles up whatever k-means does with the noise.
    one = np.repeat(kinds[:1], 200, axis=0) + rng.normal(0, 1e-4, (200, 21, 3))
    e1, s1 = cluster_diversity(one, k=20)
    assert s1 > size  # in whitened units the copies' noise is all there is to cluster
    uneven = np.concatenate([np.repeat(kinds[:1], 181, axis=0), np.repeat(kinds[1:], 1, axis=0)])
    e2, _ = cluster_diversity(uneven + rng.normal(0, 1e-4, uneven.shape), k=20)
    assert e2 < entropy - 1.0  # most grasps alike: low entropy
    with pytest.raises(InputError, match="keypoints"):
        cluster_diversity(kinds[:5], k=20)
